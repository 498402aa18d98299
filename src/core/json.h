/* The JSON helpers of every reader (private): reading a whole text file
 * with a size cap, parsing it with cJSON, and typed getters that check a
 * value's type and range and, when it is wrong, fill the caller's pb_error
 * with the file and the JSON path of the value ("subdivs[0].quads[5][3]").
 *
 * A reader walks the tree with a pb_json cursor: push a key or an index
 * before looking at a member or element, pop after; errors are always at
 * the path pushed so far.  Objects are checked for unknown and duplicate
 * keys (cJSON keeps duplicates) in one place, pb_json_check_keys. */
#ifndef PB_CORE_JSON_H
#define PB_CORE_JSON_H

#include "paintbake/core.h"

#include <cjson/cJSON.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

/* The words of the type and range messages.  The scene file and the bake
 * manifest have their own, documented (docs/errors.md) and relied on by
 * users' scripts, so the helpers keep both:
 *   MUST_BE:  "must be a number, got a string", "required key is missing",
 *             "must be in [1,4], got 9"  (scene files)
 *   EXPECTED: "expected an integer", "missing integer",
 *             "9 is outside [1, 4]"      (bake manifests) */
typedef enum pb_json_wording { PB_JSON_MUST_BE, PB_JSON_EXPECTED } pb_json_wording;

typedef struct pb_json {
    const char *file; /* named in every error */
    pb_error *err;    /* may be NULL */
    pb_json_wording wording;
    size_t len;                     /* of path */
    char path[PB_ERROR_WHERE_SIZE]; /* the JSON path of the value being read */
} pb_json;

void pb_json_init(pb_json *j, const char *file, pb_json_wording wording, pb_error *err);

/* Reads the whole file at `path` (at most max_bytes) into *out_text,
 * NUL-terminated, *out_size bytes before the NUL; `noun` names it in the
 * messages ("the scene file": "cannot open the scene file: ..."). */
pb_result pb_json_read_file(const char *path, const char *noun, size_t max_bytes, char **out_text,
                            size_t *out_size, pb_error *err);

/* Parses text_size bytes of `text` (followed by a NUL).  `strict`: the
 * document must end the text, a NUL byte inside is a syntax error and a
 * UTF-8 byte order mark is skipped; otherwise cJSON_Parse's reading (the
 * first value, what follows ignored).  A syntax error fills err with the
 * line (and, for MUST_BE wording, the column in the message). */
pb_result pb_json_parse(pb_json *j, const char *text, size_t text_size, int strict,
                        cJSON **out_root);

/* The path: push returns a mark for pop. */
size_t pb_json_push_key(pb_json *j, const char *key);
size_t pb_json_push_index(pb_json *j, size_t index);
void pb_json_pop(pb_json *j, size_t mark);

/* Fills err with the file, the current path (or the path of member `key`
 * of the current value) and the message; returns `code`. */
pb_result pb_json_fail(pb_json *j, pb_result code, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
pb_result pb_json_fail_at(pb_json *j, const char *key, pb_result code, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* The same with an explicit path, for code that walks its own structures
 * (the scene's load pass). */
pb_result pb_json_vfail(pb_error *err, pb_result code, const char *file, const char *where,
                        const char *format, va_list args)
#if defined(__GNUC__)
    __attribute__((format(printf, 5, 0)))
#endif
    ;

#if defined(__clang_analyzer__) && !defined(PB_JSON_FAIL_NO_MODEL)
/* The analyzer does not inline variadic functions, so it took every
 * failure as possibly "returning PB_OK"; the same model as pb_error_set's. */
#define pb_json_fail(j, code, ...)                                                                 \
    pb_error_set_model_((code), pb_json_fail((j), (code), __VA_ARGS__))
#define pb_json_fail_at(j, key, code, ...)                                                         \
    pb_error_set_model_((code), pb_json_fail_at((j), (key), (code), __VA_ARGS__))
#endif

/* "a number", "a string", "an object", ... */
const char *pb_json_type_name(const cJSON *v);

/* An object whose keys are all in `allowed` (NULL-terminated) and unique. */
pb_result pb_json_check_object(pb_json *j, const cJSON *v, const char *const *allowed);
/* Only the keys (the caller has checked that v is an object). */
pb_result pb_json_check_keys(pb_json *j, const cJSON *obj, const char *const *allowed);
/* Member m of obj has a key no earlier member has (for objects whose keys
 * are not a fixed list). */
pb_result pb_json_check_unique(pb_json *j, const cJSON *obj, const cJSON *m);

/* Getters of the value v at the current path.  v NULL is "missing". */
pb_result pb_json_value_object(pb_json *j, const cJSON *v);
pb_result pb_json_value_string(pb_json *j, const cJSON *v, const char **out);
pb_result pb_json_value_array(pb_json *j, const cJSON *v, size_t *out_count);
/* Any number (cJSON turns an overflowing literal into an infinity). */
pb_result pb_json_value_number(pb_json *j, const cJSON *v, double *out);
/* A finite number. */
pb_result pb_json_value_finite(pb_json *j, const cJSON *v, double *out);
/* An integer in [lo, hi]. */
pb_result pb_json_value_int(pb_json *j, const cJSON *v, int64_t lo, int64_t hi, int64_t *out);

/* Getters of member `key` of object obj, at path <current>.key.  When the
 * member is absent and not `required`, they return PB_OK with *present 0
 * (present may be NULL) and leave *out as it was (strings and arrays:
 * NULL). */
pb_result pb_json_string(pb_json *j, const cJSON *obj, const char *key, int required,
                         const char **out);
pb_result pb_json_array(pb_json *j, const cJSON *obj, const char *key, int required,
                        const cJSON **out, size_t *out_count);
pb_result pb_json_finite(pb_json *j, const cJSON *obj, const char *key, int required, double *out,
                         int *present);
pb_result pb_json_int(pb_json *j, const cJSON *obj, const char *key, int required, int64_t lo,
                      int64_t hi, int64_t *out, int *present);
/* An array member of exactly `count` finite numbers. */
pb_result pb_json_finites(pb_json *j, const cJSON *obj, const char *key, int required, size_t count,
                          double *out, int *present);

/* A malloc'd copy of s; NULL on no memory. */
char *pb_json_strdup(const char *s);

#endif
