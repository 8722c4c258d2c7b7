/* Rounding as numpy's rint does it (to nearest, halves to even), without libm or double. */
#ifndef IXI_NUMERIC_H
#define IXI_NUMERIC_H

#include <stdint.h>

/* round-half-even of `x`, saturated to [lo, hi] (both well inside +-2^30). */
static inline int32_t ixi_round_even(float x, int32_t lo, int32_t hi)
{
    int32_t whole;
    float rest;
    if (!(x > (float)lo)) {
        return lo; /* also NaN */
    }
    if (!(x < (float)hi)) {
        return hi;
    }
    whole = (int32_t)x; /* towards zero */
    if ((float)whole > x) {
        --whole; /* now the floor */
    }
    rest = x - (float)whole;
    if (rest > 0.5f || (!(rest < 0.5f) && (whole & 1))) {
        ++whole;
    }
    return whole < lo ? lo : (whole > hi ? hi : whole);
}

/* x 2^-s rounded to nearest, halves to even (1 <= s <= 62; arithmetic shifts). */
static inline int64_t ixi_shift_round_even(int64_t x, int s)
{
    const int64_t floor = x >> s;
    const int64_t rest = x - floor * ((int64_t)1 << s), half = (int64_t)1 << (s - 1);
    return floor + (rest > half || (rest == half && (floor & 1)) ? 1 : 0);
}

#endif
