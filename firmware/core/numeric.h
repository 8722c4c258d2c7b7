/* Rounding as numpy's rint does it (to nearest, halves to even), in integers. */
#ifndef IXI_NUMERIC_H
#define IXI_NUMERIC_H

#include <stdint.h>

/* x 2^-s rounded to nearest, halves to even (1 <= s <= 62; arithmetic shifts). */
static inline int64_t ixi_shift_round_even(int64_t x, int s)
{
    const int64_t floor = x >> s;
    const int64_t rest = x - floor * ((int64_t)1 << s), half = (int64_t)1 << (s - 1);
    return floor + (rest > half || (rest == half && (floor & 1)) ? 1 : 0);
}

#endif
