/* What a texture file says about itself, shared by texture.c and the back
 * ends (texture_meta.c): the names of the layer's enums, the rules for
 * metadata keys and channel names, the metadata list of a reader, and the
 * JSON description TIFF files carry in their ImageDescription. */
#ifndef PB_TEXTURE_META_H
#define PB_TEXTURE_META_H

#include "texture/texture_internal.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

const char *pb_texture_data_name(pb_texture_data data);
const char *pb_texture_layout_name(pb_texture_layout layout);

/* True for a key the layer reserves for its own fields. */
bool pb_texture_meta_key_reserved(const char *key);

/* A metadata key: 1 to PB_TEXTURE_MAX_META_KEY characters of
 * [A-Za-z0-9_.], starting with a letter. */
bool pb_texture_valid_meta_key(const char *key);

/* A channel name: 1 to PB_TEXTURE_MAX_CHANNEL_NAME characters of
 * [A-Za-z0-9_.-]. */
bool pb_texture_valid_channel_name(const char *name);

/* Appends a copy of one metadata entry to t->meta. */
pb_result pb_texture_add_meta(pb_texture *t, const char *key, pb_texture_meta_type type,
                              const char *string_value, int32_t int_value, pb_error *err);

/* Sets t->info.channel_names from a ','-separated list; false if malformed. */
bool pb_texture_set_channels(pb_texture *t, const char *list);

/* The JSON text stored in a TIFF's ImageDescription (malloc'd), from the
 * writer's settings and the user metadata. */
char *pb_texture_describe_json(const pb_texture_writer *w, const pb_texture_meta *meta,
                               size_t meta_count);

/* Parses that JSON into t (version, layout, data name, channels,
 * supplied levels, metadata).  Errors name t->path. */
pb_result pb_texture_parse_json(pb_texture *t, const char *text, pb_error *err);

#endif
