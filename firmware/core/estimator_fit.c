/* The time-stamping estimator's least-squares fit (estimator_fit.h), in integers. */
#include "estimator_fit.h"

#include "fixed.h"

#define CAPACITY IXI_TS_EVENTS
#define ONE IXI_STEP_Q26

const int32_t ixi_inverse_q28[CAPACITY + 1] = {0, 268435456, 134217728, 89478485, 67108864,
                                               53687091};

/* b - b_ref, within +-2^12 steps: a window's events are within 4 steps of each other on a
 * wheel (consecutive boundaries), but not on encoders gone wrong, where this keeps every sum
 * below its bound. */
static int32_t steps_from(int32_t b, int32_t b_ref)
{
    /* in 32 bits: the difference modulo 2^32, within +-4096 exactly when the true one is */
    const uint32_t d = (uint32_t)b - (uint32_t)b_ref;
    if (d <= 4096u) {
        return (int32_t)d;
    }
    if (0u - d <= 4096u) {
        return -(int32_t)(0u - d);
    }
    return b > b_ref ? 4096 : -4096;
}

/* The events' scaled times s_i (Q30) and the shift that made them: |s| < 1, max |s| >= 1/2. */
static int scaled_times(const ixi_estimator *e, int m, int32_t *s, int32_t *x, int64_t *sum)
{
    int64_t c[CAPACITY], spread = 0;
    int i, k = ixi_estimator_newest(e), shift;
    const uint64_t t_ref = e->event_t[k];
    const int32_t b_ref = e->event_b[k];
    int32_t c32[CAPACITY], sum32 = 0;
    uint32_t spread32 = 0;
    for (i = 0; i < m; ++i) {
        /* Each event within 2^26 ticks before the newest (1,400 samples), the usual window:
         * |m d - sum| < 2^30, all in 32 bits. (A capture timer gone wrong can put an event
         * after the newest: the 64-bit path below takes that.) */
        const uint64_t back = t_ref - e->event_t[k];
        if (back >= ((uint64_t)1 << 26)) {
            break;
        }
        c32[i] = -(int32_t)back;
        x[i] = steps_from(e->event_b[k], b_ref);
        sum32 += c32[i];
        k = k > 0 ? k - 1 : CAPACITY - 1;
    }
    if (i == m) {
        for (i = 0; i < m; ++i) {
            c32[i] = m * c32[i] - sum32;
            spread32 |= (uint32_t)(c32[i] < 0 ? -c32[i] : c32[i]); /* the largest's bits */
        }
        *sum = sum32;
        if (spread32 == 0) {
            return -128;
        }
        shift = ixi_fx_bits(spread32) - 30; /* <= 0 */
        for (i = 0; i < m; ++i) {
            s[i] = c32[i] * ((int32_t)1 << -shift);
        }
        return shift;
    }
    k = ixi_estimator_newest(e);
    *sum = 0;
    for (i = 0; i < m; ++i) {
        /* Times are at most 2^58 ticks apart (350 years at 24 MHz): m d stays in int64. */
        const uint64_t back = t_ref - e->event_t[k];
        c[i] = -(int64_t)(back < ((uint64_t)1 << 58) ? back : ((uint64_t)1 << 58));
        x[i] = steps_from(e->event_b[k], b_ref);
        *sum += c[i];
        k = k > 0 ? k - 1 : CAPACITY - 1;
    }
    for (i = 0; i < m; ++i) {
        c[i] = (int64_t)m * c[i] - *sum; /* m (d_i - mean): centred, exactly */
        spread = c[i] > spread ? c[i] : (-c[i] > spread ? -c[i] : spread);
    }
    if (spread == 0) {
        return -128;
    }
    shift = ixi_fx_bits((uint64_t)spread) - 30;
    for (i = 0; i < m; ++i) {
        /* below 2^30 either way: a left shift in 32 bits, or a right one that rounds */
        s[i] = shift <= 0 ? (int32_t)c[i] * ((int32_t)1 << -shift)
                          : (int32_t)((c[i] + ((int64_t)1 << (shift - 1))) >> shift);
    }
    return shift;
}

/* The squared residuals' sum of the fit a0 + a1 s + a2 q2 (Q52 steps^2), in the orthogonal
 * basis, where they are cheapest. Beyond 1/16 step a residual fails every residual test (0.02
 * step RMS at most): clipped there, the squares stay small. `near`: every |x| <= 8 steps. */
static int64_t misses(const int32_t *x, const int32_t *s, const int32_t *q2, int m, int64_t a0,
                      int64_t a1, int64_t a2, int near)
{
    const int64_t half = (int64_t)1 << 29, most = (int64_t)1 << 22;
    int64_t acc = 0;
    int i;
    if (near && a1 > INT32_MIN && a1 <= INT32_MAX && a2 > INT32_MIN && a2 <= INT32_MAX) {
        /* The usual fit: |x ONE - a0| <= 2^30 in 32 bits, the products in one 64-bit sum
         * rounded once (|sum| < 2^60 + 2^61 + 2^62), two SMLALs an event. */
        const int32_t minus_a1 = -(int32_t)a1, minus_a2 = -(int32_t)a2, a0_32 = (int32_t)a0;
        for (i = 0; i < m; ++i) {
            int64_t miss = (int64_t)(x[i] * ONE - a0_32) * ((int64_t)1 << 30) + half;
            miss += (int64_t)minus_a1 * s[i];
            miss += (int64_t)minus_a2 * q2[i];
            {
                /* |miss| < 2^22 exactly when the sum's high word is within +-2^20: then its
                 * bits 30-61 are the miss; past it, the clip (2^22 either side) */
                const int32_t high = (int32_t)(miss >> 32);
                const int32_t clipped = (uint32_t)high + (1u << 20) < (1u << 21)
                                            ? (int32_t)(miss >> 30)
                                            : (high < 0 ? -(1 << 22) : (1 << 22));
                acc += (int64_t)clipped * clipped;
            }
        }
        return acc;
    }
    for (i = 0; i < m; ++i) {
        int64_t miss = (int64_t)x[i] * ONE - a0 - ixi_fx_mul_shift(a1, s[i], 30) -
                       ixi_fx_mul_shift(a2, q2[i], 30);
        miss = miss > most ? most : (miss < -most ? -most : miss);
        acc += (int64_t)(int32_t)miss * (int32_t)miss;
    }
    return acc;
}

/* Least squares of order min(2, m - 1) through the newest `m` events (thesis eq. 8.3), on
 * the scaled times s, by Gram-Schmidt: the basis 1, q1 = s (centred: its mean is a rounding
 * residue of 2^-30), q2 = s^2 - mean(s^2) - beta s (orthogonal to both), the coefficients
 * the projections of x on them, then back to powers of s. Its singular test is on the squared
 * norms of q1 and q2 (2^-40 m), a sum of squares: where the events cluster (four in one
 * sample after a long hold) q2 is small, and this keeps its digits that the normal equations'
 * elimination (S4 - S2^2 / m - ...) would cancel away. */
void ixi_estimator_fit(const ixi_estimator *e, int m, ixi_fit_result *r)
{
    int32_t s[CAPACITY], x[CAPACITY], sq[CAPACITY], q2[CAPACITY];
    int64_t s2 = 0, s3 = 0, xs = 0, xq2 = 0, p2 = 0, a0, a1, a2 = 0, mean_sq = 0, beta = 0;
    const int64_t tiny = (int64_t)m << 20; /* 2^-40 m in Q60 */
    int32_t sx = 0;
    int i, shift;
    uint32_t far = 0;
    r->ok = 0;
    r->misses = -1;
    if (m < 2) {
        return;
    }
    shift = scaled_times(e, m, s, x, &r->poly.sum);
    if (shift == -128) {
        return;
    }
    for (i = 0; i < m; ++i) {
        const int64_t square = (int64_t)s[i] * s[i];    /* Q60 */
        sq[i] = (int32_t)((square + (1 << 29)) >> 30); /* Q30, <= 2^30 */
        s2 += square;
        s3 += (int64_t)sq[i] * s[i];
        sx += x[i];
        xs += (int64_t)x[i] * s[i];
        far |= (uint32_t)x[i] + 8u > 16u; /* |x| > 8 */
    }
    if (!(s2 >= tiny)) {
        return;
    }
    /* a0 = mean x, a1 = <x, s> / <s, s> (Q26 steps); |sx| <= 20: one 32-bit multiply */
    a0 = ((int64_t)sx * ixi_inverse_q28[m] + 2) >> 2;
    a1 = ixi_fx_quotient(xs, s2, 56);
    if (m > 2) {
        /* Q30, < 1: S2 in Q28 (below 2^31) over m */
        mean_sq = ((int64_t)(int32_t)(s2 >> 32) * ixi_inverse_q28[m] + ((int64_t)1 << 25)) >> 26;
        beta = ixi_fx_quotient(s3, s2, 30); /* Q30, |beta| < 1 */
        for (i = 0; i < m; ++i) {
            /* |s^2 - mean| <= 1 and |beta s| < 1: |q2| < 2, an int32 in Q30 */
            q2[i] = (int32_t)(sq[i] - mean_sq -
                              (((int64_t)(int32_t)beta * s[i] + (1 << 29)) >> 30));
            p2 += (int64_t)q2[i] * q2[i];
            xq2 += (int64_t)x[i] * q2[i];
        }
        if (!(p2 >= tiny)) {
            return;
        }
        a2 = ixi_fx_quotient(xq2, p2, 56);
    }
    /* x = a0 + a1 s + a2 (s^2 - mean_sq - beta s), in powers of s */
    r->poly.z[0] = a0 - ixi_fx_mul_shift(a2, (int32_t)mean_sq, 30);
    r->poly.z[1] = a1 - ixi_fx_mul_shift(a2, (int32_t)beta, 30);
    r->poly.z[2] = a2;
    r->poly.shift = (int8_t)shift;
    r->poly.m = (uint8_t)m;
    r->ok = 1;
    if (m > 3) {
        r->misses = misses(x, s, q2, m, a0, a1, a2, !far);
    }
}
