/* Private to the OBJ reader (obj_reader.c, obj_lexer.c, obj_tags.c): the
 * parser's state, the character tests of the scanner (inline: they run per
 * byte), and the calls the three files share. */
#ifndef PB_MESH_OBJ_PARSER_H
#define PB_MESH_OBJ_PARSER_H

#include "paintbake/mesh.h"

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

/* Bytes of a token shown in a message, with its "..." when shortened. */
enum { TOKEN_SHOWN = 64 };

/* A growable array: `count` elements of the caller's type in `data`. */
typedef struct obj_array {
    void *data;
    size_t count;
    size_t capacity;
} obj_array;

typedef struct obj_parser {
    const char *name;
    const char *p; /* cursor into a NUL-terminated buffer */
    const char *text;
    long line;
    pb_error *err;
    pb_mesh_limits limits;
    pb_diagnostics diagnostics;
    size_t expect_vertex_count; /* pb_mesh_read_options' (0: any count) */
    const char *expect_name;

    obj_array positions;    /* double, 3 per vertex */
    obj_array face_sizes;   /* uint32_t */
    obj_array face_lines;   /* uint32_t */
    obj_array face_verts;   /* uint32_t, 0-based */
    obj_array crease_verts; /* uint32_t, 2 per crease */
    obj_array crease_sharp; /* float */
    obj_array crease_lines; /* uint32_t */
    obj_array corner_verts; /* uint32_t */
    obj_array corner_sharp; /* float */
    obj_array corner_lines; /* uint32_t */
    obj_array hole_faces;   /* uint32_t */
    obj_array hole_lines;   /* uint32_t */
    obj_array tag_ints;     /* long long, scratch for one tag */
    obj_array tag_floats;   /* float, scratch for one tag */
    size_t vertex_count;
    uint32_t max_index; /* largest 0-based vertex index a face used */
    bool any_index;
    pb_mesh_settings settings; /* the defaults until a tag sets one */
    uint32_t settings_stated;  /* PB_MESH_STATED_* */
} obj_parser;

/* Makes room for `extra` more elements of `size` bytes; false on overflow
 * or out of memory (the array is then unchanged). */
bool pb_obj_array_reserve(obj_array *a, size_t extra, size_t size);

/* ---- characters and tokens ---- */

static inline bool is_blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Length of a `\` line continuation at p (backslash, optional CR, LF), or 0. */
static inline size_t continuation_length(const char *p)
{
    if (p[0] != '\\')
        return 0;
    if (p[1] == '\n')
        return 2;
    if (p[1] == '\r' && p[2] == '\n')
        return 3;
    return 0;
}

static inline bool is_delimiter(const char *p)
{
    return *p == '\0' || *p == '\n' || is_blank(*p) || continuation_length(p) != 0;
}

static const char *token_end(const char *p)
{
    while (!is_delimiter(p))
        p++;
    return p;
}

/* Skips blanks and line continuations, counting lines. */
static inline void skip_blanks(obj_parser *ps)
{
    for (;;) {
        size_t n;
        if (is_blank(*ps->p)) {
            ps->p++;
        } else if ((n = continuation_length(ps->p)) != 0) {
            ps->p += n;
            ps->line++;
        } else {
            return;
        }
    }
}

/* After skip_blanks(): true at the end of the statement (newline, end of
 * text, or a comment). */
static inline bool at_statement_end(const obj_parser *ps)
{
    return *ps->p == '\0' || *ps->p == '\n' || *ps->p == '#';
}

static inline bool token_is(const char *token, size_t length, const char *word)
{
    return strlen(word) == length && memcmp(token, word, length) == 0;
}

static inline uint32_t line_u32(long line)
{
    return line > (long)UINT32_MAX ? UINT32_MAX : (uint32_t)line;
}

/* Moves to the start of the next line (a comment runs to the newline). */
void pb_obj_next_line(obj_parser *ps);

/* Copies the token at p into `out` for a message, shortened with "...". */
const char *pb_obj_show_token(const char *p, char out[TOKEN_SHOWN]);

/* The k-th (0-based) blank-separated token after `p`, for messages. */
const char *pb_obj_nth_token(const char *p, size_t k, char out[TOKEN_SHOWN]);

/* Fills the parser's pb_error at its current line and returns `code`. */
pb_result pb_obj_error(obj_parser *ps, pb_result code, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Reports a warning at `line` to the reader's diagnostics (if any). */
void pb_obj_warn(obj_parser *ps, long line, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* PB_ERR_NO_MEMORY at the current line. */
pb_result pb_obj_no_memory(obj_parser *ps);

/* ---- numbers ---- */

/* Parses the number token at the cursor (which is not at a statement end)
 * and moves past it. */
pb_result pb_obj_parse_double(obj_parser *ps, double *out);

/* An integer token: optional sign and decimal digits, saturated at +-2^62. */
bool pb_obj_scan_integer(const char *s, long long *out, const char **end);

/* ---- tags ---- */

/* Parses the rest of a `t` statement (the cursor after the `t`) into the
 * parser's creases, corners, holes and settings. */
pb_result pb_obj_parse_tag(obj_parser *ps);

#endif
