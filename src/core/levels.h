/* The largest K, shared by the baker and the sampler: a baked quad stores
 * the levels of rates 2^K .. 1, and K is at most 12 since
 * 2^12 = PB_MAX_DICE_RATE (paintbake/subdiv.h), the finest grid a quad
 * can be diced into. */
#ifndef PB_CORE_LEVELS_H
#define PB_CORE_LEVELS_H

#define PB_MAX_K 12u

#endif
