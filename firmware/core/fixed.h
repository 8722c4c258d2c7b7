/*
 * Integer arithmetic for the fixed-point estimator: shifts that round, a 64-by-32 division on
 * the Cortex-M3's 32-bit divider, quotients and square roots to 31 significant bits.
 *
 * Every function is exact integer arithmetic, the same bits on every target; none uses libgcc's
 * 64-bit division. Signed right shifts must be arithmetic (control.c checks it at compile time).
 */
#ifndef IXI_FIXED_H
#define IXI_FIXED_H

#include <stdint.h>

/* The number of significant bits of x (0 for 0). */
int ixi_fx_bits(uint64_t x);

/* x 2^-s for s <= 0, exactly, saturated; 0 for s > 62 (ixi_fx_shift's rare cases). */
int64_t ixi_fx_shift_wide(int64_t x, int s);

/* x 2^-s, to nearest (halves up), for any s (negative: x 2^-s exactly, saturated). */
static inline int64_t ixi_fx_shift(int64_t x, int s)
{
    if (s > 0 && s <= 62) {
        return (x + ((int64_t)1 << (s - 1))) >> s;
    }
    if (s < 0 && s > -32 && x >= INT32_MIN && x <= INT32_MAX) {
        return x * ((int64_t)1 << -s); /* below 2^62: a left shift that cannot overflow */
    }
    return s == 0 ? x : ixi_fx_shift_wide(x, s);
}

/* floor(u / v) for v >= 2^31 and u < v 2^32 (the quotient fits 32 bits): two 32-by-16 steps. */
uint32_t ixi_fx_div64_32(uint64_t u, uint32_t v);

/* num 2^shift / den, den > 0, to 31 significant bits (truncated), saturated to +-(2^63 - 1). */
int64_t ixi_fx_quotient(int64_t num, int64_t den, int shift);

/* floor(sqrt(x)), exactly. */
uint32_t ixi_fx_sqrt(uint64_t x);

/* ixi_fx_mul_shift for an `a` beyond 32 bits: the product in two halves. */
int64_t ixi_fx_mul_shift_wide(int64_t a, int32_t b, int s);

/* (a b) 2^-s, to nearest, for a 64-bit a and s in 1 ... 32, without a 128-bit product. */
static inline int64_t ixi_fx_mul_shift(int64_t a, int32_t b, int s)
{
    if (a >= INT32_MIN && a <= INT32_MAX) {
        return ((int64_t)(int32_t)a * b + ((int64_t)1 << (s - 1))) >> s; /* one SMLAL */
    }
    return ixi_fx_mul_shift_wide(a, b, s);
}

#endif
