/* Integrity of texture files (texture_integrity.h).  Neither format
 * verifies what it decodes (deflate in TIFF has no checksum libtiff checks,
 * OpenEXR chunks carry none), so every tile's CRC-32 is stored in the file
 * and checked at each read (what the CRC covers is each back end's: see
 * texture_tiff.c and texture_exr.c).  And a file replaced by a rename after
 * the open must not be read through a descriptor opened later: the budget's
 * reopen and the TIFF handle pool compare the file's identity first.
 * Below the back ends: it calls nothing of the layer. */
#define _POSIX_C_SOURCE 200809L
#include "texture/texture_integrity.h"

#include "core/checked.h"
#include "core/open_beneath.h"
#include "core/names.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

bool pb_texture_crc_append(char **text, size_t *length, size_t *capacity, uint32_t crc)
{
    if (*length + 9 > *capacity) {
        size_t cap = *capacity ? *capacity * 2 : 256;
        char *grown = realloc(*text, cap);
        if (grown == NULL)
            return false;
        *text = grown;
        *capacity = cap;
    }
    snprintf(*text + *length, 9, "%08x", (unsigned)crc);
    *length += 8;
    return true;
}

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    return -1;
}

pb_result pb_texture_crc_decode(pb_texture *t, size_t level, const char *text, size_t count,
                                pb_error *err)
{
    size_t n = strlen(text);
    if (n != count * 8) {
        pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                     "tile checksums: %zu hex %s for %zu %s (8 per tile expected)", n,
                     pb_plural(n, "digit", "digits"), count, pb_plural(count, "tile", "tiles"));
        pb_error_set_where(err, "level %zu", level);
        return PB_ERR_CORRUPT;
    }
    uint32_t *crc = pb_calloc_array(count ? count : 1, sizeof *crc);
    if (crc == NULL)
        return pb_error_set(err, PB_ERR_NO_MEMORY, t->path, 0, "out of memory");
    for (size_t i = 0; i < count; i++) {
        uint32_t v = 0;
        for (size_t k = 0; k < 8; k++) {
            int d = hex_digit(text[i * 8 + k]);
            if (d < 0) {
                free(crc);
                pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                             "tile checksums: '%c' is not a lower-case hex digit", text[i * 8 + k]);
                pb_error_set_where(err, "level %zu", level);
                return PB_ERR_CORRUPT;
            }
            v = (v << 4) | (uint32_t)d;
        }
        crc[i] = v;
    }
    free(t->tile_crc[level]);
    t->tile_crc[level] = crc;
    return PB_OK;
}

pb_result pb_texture_crc_absent(const pb_texture *t, size_t level, pb_error *err)
{
    if (t->info.version < PB_TEXTURE_CHECKSUMS_REQUIRED_VERSION)
        return PB_OK;
    if (level == SIZE_MAX)
        return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                            "the file carries no tile checksums, which texture format version %u "
                            "requires",
                            (unsigned)t->info.version);
    return pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                        "%s %zu carries no tile checksums, which texture format version %u "
                        "requires",
                        t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "level" : "image", level,
                        (unsigned)t->info.version);
}

pb_result pb_texture_crc_check(const pb_texture *t, size_t level, uint32_t tile_x, uint32_t tile_y,
                               uint32_t crc, pb_error *err)
{
    if (t->tile_crc == NULL || t->tile_crc[level] == NULL)
        return PB_OK;
    uint32_t want = t->tile_crc[level][(size_t)tile_y * t->levels[level].tiles_x + tile_x];
    if (crc == want)
        return PB_OK;
    pb_error_set(err, PB_ERR_CORRUPT, t->path, 0,
                 "damaged tile: its CRC-32 is %08x, the file's checksum says %08x", (unsigned)crc,
                 (unsigned)want);
    pb_error_set_where(err, "tile (%u, %u), %s %zu", tile_x, tile_y,
                       t->info.layout == PB_TEXTURE_LAYOUT_MIPMAP ? "level" : "image", level);
    return PB_ERR_CORRUPT;
}

pb_result pb_texture_check_same_file(const pb_texture *t, int fd, pb_error *err)
{
    struct stat now;
    const struct stat *was = &t->identity;
    if (t->has_identity && fstat(fd, &now) == 0 && now.st_dev == was->st_dev &&
        now.st_ino == was->st_ino && now.st_size == was->st_size &&
        now.st_mtim.tv_sec == was->st_mtim.tv_sec && now.st_mtim.tv_nsec == was->st_mtim.tv_nsec)
        return PB_OK;
    return pb_error_set(err, PB_ERR_IO, t->path, 0,
                        "the file changed since it was opened (replaced or rewritten)");
}

pb_result pb_texture_open_again(const pb_texture *t, int *out_fd, pb_error *err)
{
    int fd = -1;
    pb_result r = pb_open_beneath(t->dir_fd, t->dir_path, t->rel_path, t->path, &fd, err);
    if (r == PB_OK)
        r = pb_texture_check_same_file(t, fd, err);
    if (r != PB_OK && fd >= 0)
        close(fd);
    *out_fd = r == PB_OK ? fd : -1;
    return r;
}
