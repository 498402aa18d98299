/* The limit of a dart: a smooth vertex with exactly one infinitely sharp
 * edge.  Sdc's smooth limit masks are not exact there; dart.c explains the
 * eigen-analysis used instead. */
#ifndef PB_SUBDIV_DART_H
#define PB_SUBDIV_DART_H

#include <stdint.h>

enum { PB_DART_MAX_VALENCE = 256, PB_DART_MAX_RING = 2 * PB_DART_MAX_VALENCE + 1 };

/* Limit position P and normal N (unit length not guaranteed, sign arbitrary;
 * not computed when N is NULL or n < 3) of a dart of valence n, 2 <= n <=
 * PB_DART_MAX_VALENCE, from its 1-ring pts[0 .. 2n]: the vertex, then the
 * far ends e_0 .. e_n-1 of its edges, e_0 on the sharp edge, going round, then
 * the far corners d_0 .. d_n-1 of its quads, quad j between e_j and e_j+1. */
void pb_dart_limit(uint32_t n, const double *const *pts, double P[3], double N[3]);

#endif
