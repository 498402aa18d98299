/* Hostile-header writers (hostile.h).  Byte layouts: PNG per ISO/IEC 15948
 * (chunk = length, type, data, CRC-32 of type+data), TIFF 6.0 baseline
 * (8-byte header, one IFD of 12-byte entries sorted by tag), OpenEXR
 * (magic 20000630, version 2, attributes "name\0type\0size value", a NUL,
 * then the offset table), so the readers get past the magic and signature
 * checks and meet the size claims. */
#include "hostile.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static uint32_t crc32_png(const uint8_t *p, size_t n)
{
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

static void be32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static void le16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void le32(uint8_t *p, uint32_t v)
{
    le16(p, (uint16_t)v);
    le16(p + 2, (uint16_t)(v >> 16));
}

static int write_all(const char *path, const uint8_t *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    int bad = fwrite(data, 1, size, f) != size;
    bad |= fclose(f) != 0;
    return bad ? -1 : 0;
}

int pb_hostile_png(const char *path, uint32_t width, uint32_t height)
{
    uint8_t b[8 + 25 + 12];
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    memcpy(b, sig, 8);
    uint8_t *ihdr = b + 8;
    be32(ihdr, 13);
    memcpy(ihdr + 4, "IHDR", 4);
    be32(ihdr + 8, width);
    be32(ihdr + 12, height);
    ihdr[16] = 8; /* bit depth */
    ihdr[17] = 6; /* RGBA */
    ihdr[18] = ihdr[19] = ihdr[20] = 0;
    be32(ihdr + 21, crc32_png(ihdr + 4, 17));
    uint8_t *iend = ihdr + 25;
    be32(iend, 0);
    memcpy(iend + 4, "IEND", 4);
    be32(iend + 8, crc32_png(iend + 4, 4));
    return write_all(path, b, sizeof b);
}

int pb_hostile_png_text(const char *path, uint32_t text_length)
{
    uint8_t b[8 + 25 + 8 + 12];
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    memcpy(b, sig, 8);
    uint8_t *ihdr = b + 8;
    be32(ihdr, 13);
    memcpy(ihdr + 4, "IHDR", 4);
    be32(ihdr + 8, 1);
    be32(ihdr + 12, 1);
    ihdr[16] = 8; /* bit depth */
    ihdr[17] = 0; /* gray */
    ihdr[18] = ihdr[19] = ihdr[20] = 0;
    be32(ihdr + 21, crc32_png(ihdr + 4, 17));
    uint8_t *text = ihdr + 25;
    be32(text, text_length);
    memcpy(text + 4, "tEXt", 4);
    memcpy(text + 8, "Comment\0abcd", 12); /* and then the file ends */
    return write_all(path, b, sizeof b);
}

int pb_hostile_tiff(const char *path, uint32_t width, uint32_t height)
{
    enum { ENTRIES = 9, IFD = 8, DATA = IFD + 2 + ENTRIES * 12 + 4 };
    uint8_t b[DATA + 16];
    memset(b, 0, sizeof b);
    memcpy(b, "II*\0", 4);
    le32(b + 4, IFD);
    le16(b + IFD, ENTRIES);
    /* tag, type (3 SHORT, 4 LONG), value */
    static const uint16_t tags[ENTRIES] = {256, 257, 258, 259, 262, 273, 277, 278, 279};
    static const uint16_t types[ENTRIES] = {4, 4, 3, 3, 3, 4, 3, 4, 4};
    uint32_t values[ENTRIES] = {width, height, 8, 1, 1, DATA, 1, height, 16};
    for (int i = 0; i < ENTRIES; i++) {
        uint8_t *e = b + IFD + 2 + i * 12;
        le16(e, tags[i]);
        le16(e + 2, types[i]);
        le32(e + 4, 1);
        if (types[i] == 3)
            le16(e + 8, (uint16_t)values[i]);
        else
            le32(e + 8, values[i]);
    }
    return write_all(path, b, sizeof b);
}

static size_t attr(uint8_t *p, const char *name, const char *type, const void *value, uint32_t size)
{
    size_t n = 0;
    memcpy(p + n, name, strlen(name) + 1);
    n += strlen(name) + 1;
    memcpy(p + n, type, strlen(type) + 1);
    n += strlen(type) + 1;
    le32(p + n, size);
    n += 4;
    memcpy(p + n, value, size);
    return n + size;
}

int pb_hostile_exr(const char *path, int32_t xmin, int32_t ymin, int32_t xmax, int32_t ymax)
{
    uint8_t b[1024];
    size_t n = 0;
    le32(b, 20000630u);
    le32(b + 4, 2);
    n = 8;
    uint8_t chlist[18];
    memset(chlist, 0, sizeof chlist);
    chlist[0] = 'Y';      /* name "Y\0" */
    le32(chlist + 2, 1);  /* HALF */
    le32(chlist + 10, 1); /* x sampling (after pLinear + 3 reserved) */
    le32(chlist + 14, 1); /* y sampling */
    uint8_t chl[19];
    memcpy(chl, chlist, 18);
    chl[18] = 0; /* end of list */
    n += attr(b + n, "channels", "chlist", chl, sizeof chl);
    uint8_t none = 0;
    n += attr(b + n, "compression", "compression", &none, 1);
    uint8_t box[16];
    le32(box, (uint32_t)xmin);
    le32(box + 4, (uint32_t)ymin);
    le32(box + 8, (uint32_t)xmax);
    le32(box + 12, (uint32_t)ymax);
    n += attr(b + n, "dataWindow", "box2i", box, 16);
    uint8_t disp[16];
    memset(disp, 0, sizeof disp);
    n += attr(b + n, "displayWindow", "box2i", disp, 16);
    n += attr(b + n, "lineOrder", "lineOrder", &none, 1);
    uint8_t one[4];
    le32(one, 0x3f800000u); /* 1.0f */
    n += attr(b + n, "pixelAspectRatio", "float", one, 4);
    uint8_t center[8];
    memset(center, 0, sizeof center);
    n += attr(b + n, "screenWindowCenter", "v2f", center, 8);
    n += attr(b + n, "screenWindowWidth", "float", one, 4);
    b[n++] = 0;           /* end of header */
    memset(b + n, 0, 64); /* the start of an offset table, all zero */
    n += 64;
    return write_all(path, b, n);
}

int pb_hostile_png_idat(const char *path, uint32_t width, uint32_t height, uint32_t channels)
{
    uint8_t b[8 + 25 + 16 + 12];
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    memcpy(b, sig, 8);
    uint8_t *ihdr = b + 8;
    be32(ihdr, 13);
    memcpy(ihdr + 4, "IHDR", 4);
    be32(ihdr + 8, width);
    be32(ihdr + 12, height);
    ihdr[16] = 8;                     /* bit depth */
    ihdr[17] = channels == 4 ? 6 : 0; /* RGBA or gray */
    ihdr[18] = ihdr[19] = ihdr[20] = 0;
    be32(ihdr + 21, crc32_png(ihdr + 4, 17));
    uint8_t *idat = ihdr + 25;
    be32(idat, 4);
    memcpy(idat + 4, "IDAT", 4);
    memcpy(idat + 8, "\x78\x9c\x00\x00", 4); /* a zlib header and the start of a block */
    be32(idat + 12, crc32_png(idat + 4, 8));
    uint8_t *iend = idat + 16;
    be32(iend, 0);
    memcpy(iend + 4, "IEND", 4);
    be32(iend + 8, crc32_png(iend + 4, 4));
    return write_all(path, b, sizeof b);
}

int pb_hostile_tiff_aliased(const char *path, uint32_t width, uint32_t height, uint32_t tile)
{
    enum { ENTRIES = 11, IFD = 8, TABLES = IFD + 2 + ENTRIES * 12 + 4 };
    uint32_t across = (width + tile - 1) / tile, down = (height + tile - 1) / tile;
    size_t tiles = (size_t)across * down, tile_bytes = (size_t)tile * tile * 4;
    size_t offsets = TABLES, counts = offsets + 4 * tiles, data = counts + 4 * tiles;
    size_t size = data + tile_bytes;
    uint8_t *b = calloc(1, size);
    if (!b)
        return -1;
    memcpy(b, "II*\0", 4);
    le32(b + 4, IFD);
    le16(b + IFD, ENTRIES);
    /* tag, type (3 SHORT, 4 LONG), count, value; in ascending tag order */
    static const uint16_t tags[ENTRIES] = {256, 257, 258, 259, 262, 277, 322, 323, 324, 325, 338};
    static const uint16_t types[ENTRIES] = {4, 4, 3, 3, 3, 3, 4, 4, 4, 4, 3};
    uint32_t counts_of[ENTRIES] = {1, 1, 1, 1, 1, 1, 1, 1, (uint32_t)tiles, (uint32_t)tiles, 1};
    uint32_t values[ENTRIES] = {
        width, height, 8, 1, 2, 4, tile, tile, (uint32_t)offsets, (uint32_t)counts, 2};
    for (int i = 0; i < ENTRIES; i++) {
        uint8_t *e = b + IFD + 2 + i * 12;
        le16(e, tags[i]);
        le16(e + 2, types[i]);
        le32(e + 4, counts_of[i]);
        if (types[i] == 3 && counts_of[i] == 1)
            le16(e + 8, (uint16_t)values[i]);
        else
            le32(e + 8, values[i]);
    }
    /* BitsPerSample has one value for 4 samples: libtiff takes it for all. */
    for (size_t t = 0; t < tiles; t++) {
        le32(b + offsets + 4 * t, (uint32_t)data);
        le32(b + counts + 4 * t, (uint32_t)tile_bytes);
    }
    int r = write_all(path, b, size);
    free(b);
    return r;
}
