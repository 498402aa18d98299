/* 2D drawing for the demo's paint images and its comparison sheet: a tiny
 * 5x7 bitmap font and anti-aliased brush strokes, blended into a pb_image
 * (any channel count: a value has one float per channel). */
#ifndef CLI_DEMO_DRAW_H
#define CLI_DEMO_DRAW_H

#include <paintbake/image.h>
#include <stddef.h>

/* pixel = pixel * (1 - a) + value * a, every channel; outside: nothing. */
void demo_blend(pb_image *image, int x, int y, const float *value, float a);

/* Glyph cells are 6 x 8 font pixels (5 x 7 and a gap); `scale` image
 * pixels per font pixel.  Upper case, digits and . , : = - + / % ( ); other
 * characters draw as blanks (lower case as upper case). */
int demo_text_width(const char *text, int scale);
enum { DEMO_TEXT_HEIGHT = 7 };

/* Draws `text` with its top-left corner at (x, y). */
void demo_text(pb_image *image, int x, int y, int scale, const char *text, const float *value);

/* A brush stroke: the polyline through `count` points (xy pairs, pixel
 * units) swept by a disc of `radius` pixels, anti-aliased (coverage falls
 * over one pixel at the edge). */
void demo_stroke(pb_image *image, const double *xy, size_t count, double radius,
                 const float *value);

#endif
