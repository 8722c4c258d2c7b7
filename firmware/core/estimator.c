/* The time-stamping estimator (estimator.h) in integers: events, their rules, the horizon,
 * the estimate (the fit itself: estimator_fit.c). */
#include "estimator.h"

#include "estimator_fit.h"
#include "fixed.h"

#define CAPACITY IXI_TS_EVENTS
#define ONE IXI_STEP_Q26
#define HALF (IXI_STEP_Q26 / 2)
#define HORIZON_NEVER 0xFFFFFFFFu
#define AGE_MAX 0xFFFFFFFEu

void ixi_estimator_reset(ixi_estimator *e)
{
    int i;
    for (i = 0; i < CAPACITY; ++i) {
        e->event_t[i] = 0;
        e->event_b[i] = 0;
    }
    e->head = 0;
    e->stored = 0;
    e->direction = 0;
    e->reversals = 0;
    e->fit = IXI_FIT_NONE;
    e->speed_exp = 0;
    e->speed_man = 0;
    e->horizon = 0;
    e->poly.z[0] = e->poly.z[1] = e->poly.z[2] = 0;
    e->poly.sum = 0;
    e->poly.shift = 0;
    e->poly.m = 0;
}

static int64_t by_m(int64_t x, int m)
{
    return ixi_fx_mul_shift(x, ixi_inverse_q28[m], 28);
}

/* a + b, saturated (the fit's terms can be large where its events cluster). */
static int64_t add(int64_t a, int64_t b)
{
    if (b > 0 && a > INT64_MAX - b) {
        return INT64_MAX;
    }
    if (b < 0 && a < -INT64_MAX - b) {
        return -INT64_MAX;
    }
    return a + b;
}

/* The fit's value at s (Q24, |s| < 128): x(s) in Q26 steps, saturated. */
static int64_t value_q24(const int64_t *z, int32_t s)
{
    return add(z[0], ixi_fx_mul_shift(add(z[1], ixi_fx_mul_shift(z[2], s, 24)), s, 24));
}

static uint64_t magnitude(int64_t v)
{
    return v < 0 ? (uint64_t)-v : (uint64_t)v;
}

/* A Q24 value clipped to +-128. */
static int32_t clip_q24(int64_t v)
{
    return (int32_t)(v > INT32_MAX ? INT32_MAX : (v < -INT32_MAX ? -INT32_MAX : v));
}

/* s at `ticks` after the newest event, Q24 (clipped to +-128). */
static int32_t sigma_q24(const ixi_fit_poly *p, uint32_t ticks)
{
    return clip_q24(ixi_fx_shift((int64_t)p->m * ticks - p->sum, p->shift + 6));
}

/* Ticks after the newest event at which s = `s_q24`; HORIZON_NEVER past 2^32. */
static uint32_t ticks_at(const ixi_fit_poly *p, int64_t s_q24)
{
    /* s 2^shift = m t - sum, so t = (s 2^shift + sum) / m */
    const int64_t scaled = ixi_fx_shift(s_q24, -(p->shift + 6)) + p->sum;
    if (scaled <= 0) {
        return 0;
    }
    if (scaled <= (int64_t)UINT32_MAX - CAPACITY) {
        return ((uint32_t)scaled + p->m / 2u) / p->m; /* the 32-bit divider, to nearest */
    }
    {
        const int64_t t = by_m(scaled, p->m);
        return t >= (int64_t)HORIZON_NEVER ? HORIZON_NEVER : (uint32_t)t;
    }
}

/* Ticks from the newest event until the fit crosses the cell's far edge, or comes back to its
 * near edge after turning (the roots in s, then in time: s grows with time); HORIZON_NEVER if
 * none. */
static uint32_t next_event(const ixi_fit_poly *p, int direction, int64_t dxds)
{
    const int64_t s_now = sigma_q24(p, 0);
    const int64_t curve = direction * p->z[2], rising = direction * dxds;
    int64_t best = -1;
    int n;
    /* Rising at the newest event, the fit crosses the far edge (if ever) before it can turn
     * and come back through the near one; falling, the near edge first: the edge it meets
     * first is looked for first, and the other only if it meets none. */
    for (n = 0; n < 2 && best < 0; ++n) {
        const int t = rising > 0 ? n : 1 - n;
        const int64_t target = t == 0 ? ONE : 0;
        /* Past the newest event a fit that never falls cannot come back through the near
         * edge, one that never rises cannot cross the far one: no root to look for. */
        if (t == 0 ? (curve <= 0 && rising <= 0) : (curve >= 0 && rising >= 0)) {
            continue;
        }
        /* The roots do not change with the coefficients' common scale: below 2^30, the
         * discriminant stays below 2^63. */
        int64_t c2 = direction * p->z[2], c1 = direction * p->z[1];
        int64_t c = add(direction * p->z[0], -target), disc, q;
        const uint64_t largest = magnitude(c2) | magnitude(c1) | magnitude(c);
        const int down = ixi_fx_bits(largest) - 30;
        if (down > 0) {
            c2 = ixi_fx_shift(c2, down);
            c1 = ixi_fx_shift(c1, down);
            c = ixi_fx_shift(c, down);
        }
        disc = c1 * c1 - 4 * c2 * c;
        if (disc < 0) {
            continue;
        }
        {
            /* The cancellation-free form: a near-linear fit keeps its one finite root. */
            const int64_t root_disc = (int64_t)ixi_fx_sqrt((uint64_t)disc);
            const int sign = c1 >= 0 ? 1 : -1;
            int64_t num, den, root;
            q = -(c1 + sign * root_disc) / 2;
            /* The fit's slope c1 + 2 c2 s is -sign sqrt(disc) at q / c2 and +sign sqrt(disc)
             * at c / q (Vieta): only one root crosses the edge the way that counts, outwards
             * through the far edge (slope > 0), inwards through the near one. */
            if (target > 0 && root_disc == 0) {
                continue;
            }
            if ((target > 0) == (sign > 0)) {
                num = c, den = q;
            } else {
                num = q, den = c2;
            }
            if (den == 0) {
                continue;
            }
            root = den > 0 ? ixi_fx_quotient(num, den, 24) : ixi_fx_quotient(-num, -den, 24);
            if (root > s_now) {
                best = root;
            }
        }
    }
    return best < 0 ? HORIZON_NEVER : ticks_at(p, best);
}

static void record(ixi_estimator *e, int32_t boundary, uint64_t time)
{
    e->event_t[e->head] = time;
    e->event_b[e->head] = boundary;
    e->head = (uint8_t)(e->head + 1 < CAPACITY ? e->head + 1 : 0);
    if (e->stored < CAPACITY) {
        ++e->stored;
    }
}

/* The boundaries crossed from `from` to `to`, only the newest CAPACITY of them. */
static int64_t record_crossings(ixi_estimator *e, int32_t from, int32_t to, uint64_t first,
                                uint64_t last, int direction)
{
    const int64_t crossings = direction > 0 ? (int64_t)to - from : (int64_t)from - to;
    const uint64_t span = last - first;
    int64_t j = crossings > CAPACITY ? crossings - CAPACITY : 0;
    if (crossings <= 64 && span <= 0x3FFFFFFu) {
        /* Within a sample (always): 32-bit times, the newest event last, `back` gaps before
         * it; the boundary of the newest is `to` rising, to + 1 falling. */
        const uint32_t gaps = (uint32_t)crossings - 1u, span32 = (uint32_t)span;
        uint32_t back = gaps < CAPACITY ? gaps : CAPACITY - 1;
        int64_t boundary = direction > 0 ? (int64_t)to - back : (int64_t)to + 1 + back;
        for (;; --back) {
            const uint64_t time = gaps ? last - (span32 * back + gaps / 2u) / gaps : last;
            record(e, (int32_t)boundary, time);
            if (back == 0) {
                return crossings;
            }
            boundary += direction;
        }
    }
    for (; j < crossings; ++j) {
        /* Evenly spaced from the first edge to the last, counted back from the last. */
        const uint64_t back = (uint64_t)(crossings - 1 - j);
        const uint64_t gaps = (uint64_t)(crossings - 1);
        const uint64_t time = gaps ? last - (span * back + gaps / 2) / gaps : last;
        record(e, (int32_t)(direction > 0 ? (int64_t)from + j + 1 : (int64_t)from - j), time);
    }
    return crossings;
}

/* dx/ds at the newest event, Q26 steps (its sign: the fit's direction there). */
static int64_t slope(const ixi_fit_poly *p)
{
    return add(p->z[1], 2 * ixi_fx_mul_shift(p->z[2], (int32_t)ixi_fx_shift(-p->sum, p->shift), 30));
}

/* The speed at the newest event, steps a tick, as speed_man 2^-speed_exp, from the fit's
 * slope there, dx/ds. */
static void set_speed(ixi_estimator *e, const ixi_fit_poly *p, int64_t dxds)
{
    /* dx/dt = dx/ds ds/dt with ds/dt = m 2^-shift in Q30 a tick */
    const uint64_t speed = (magnitude(dxds) >> 3) * p->m; /* 2^-3: m dx/ds stays in 64 bits */
    const int bits = ixi_fx_bits(speed);
    if (bits == 0) {
        e->speed_man = 0;
        return;
    }
    /* speed 2^-(shift + 30 + 26 - 3) steps a tick, as a 32-bit mantissa */
    e->speed_man = (uint32_t)(bits > 32 ? speed >> (bits - 32) : speed << (32 - bits));
    e->speed_exp = (int8_t)(p->shift + 53 + 32 - bits);
}

void ixi_estimator_events(ixi_estimator *e, int32_t from, int32_t to, uint64_t first,
                          uint64_t last)
{
    const int direction = to > from ? 1 : -1;
    const int reversed = direction != e->direction;
    int64_t crossings, dxds;
    int m, keep;
    ixi_fit_result f;
    e->reversals = (uint8_t)(reversed ? (e->reversals < 255 ? e->reversals + 1 : 255) : 0);
    e->direction = (int8_t)direction;
    crossings = record_crossings(e, from, to, first, last, direction);
    m = e->stored;
    ixi_estimator_fit(e, m, &f);
    /* A fit that moves against the newest event is wrong; through a reversal, only a smooth,
     * overdetermined turn may keep the events from before it. */
    dxds = f.ok ? slope(&f.poly) : 0;
    keep = f.ok && (direction > 0 ? dxds > 0 : dxds < 0);
    if (reversed) {
        keep = keep && f.misses >= 0 && f.misses < IXI_TS_TURN_MISSES_Q52 * m;
    }
    if (!keep && (f.ok || reversed)) {
        m = crossings < CAPACITY ? (int)crossings : CAPACITY;
        ixi_estimator_fit(e, m, &f);
        dxds = f.ok ? slope(&f.poly) : 0;
    }
    e->stored = (uint8_t)m;
    if (!f.ok) {
        /* No fit: the last speed stays, for the glide from the edge. */
        e->fit = IXI_FIT_NONE;
        return;
    }
    e->poly = f.poly;
    set_speed(e, &f.poly, dxds);
    if (f.misses >= 0 && f.misses < IXI_TS_SMOOTH_MISSES_Q52 * m) {
        e->fit = IXI_FIT_SMOOTH;
        e->horizon = next_event(&e->poly, direction, dxds);
    } else {
        /* ROUGH_HORIZON / speed ticks */
        const int64_t h = e->speed_man ? ixi_fx_quotient(IXI_TS_ROUGH_HORIZON_Q26, e->speed_man,
                                                         e->speed_exp - 26)
                                       : (int64_t)HORIZON_NEVER;
        e->fit = IXI_FIT_ROUGH;
        e->horizon = h >= (int64_t)HORIZON_NEVER ? HORIZON_NEVER : (uint32_t)h;
    }
}

int32_t ixi_estimator_offset(const ixi_estimator *e, uint64_t now, uint32_t ticks_per_sample)
{
    const int direction = e->direction;
    uint32_t age;
    int64_t progress;
    if (direction == 0 || e->reversals >= IXI_TS_HOVER_REVERSALS) {
        return 0; /* the count: no event yet, or the wheel hovers on an edge */
    }
    {
        const uint64_t ticks = now - e->event_t[ixi_estimator_newest(e)];
        age = ticks < AGE_MAX ? (uint32_t)ticks : AGE_MAX;
    }
    if (e->fit == IXI_FIT_NONE) {
        uint64_t travelled;
        int shift = e->speed_exp - 26;
        if (e->speed_man == 0) {
            return 0;
        }
        /* speed age in Q26, capped at half a step (a shift past 63: a speed too small to
         * move it) */
        travelled = (uint64_t)e->speed_man * age;
        if (shift >= 64) {
            progress = 0;
        } else {
            progress = shift <= 0 || (travelled >> shift) >= HALF ? HALF
                                                                   : (int64_t)(travelled >> shift);
        }
    } else {
        const uint32_t tau = age < e->horizon ? age : e->horizon;
        progress = direction * value_q24(e->poly.z, sigma_q24(&e->poly, tau));
        progress = progress > 0 ? (progress < ONE ? progress : ONE) : 0;
        if (e->fit == IXI_FIT_SMOOTH && age > e->horizon) {
            const uint32_t interval = e->horizon > ticks_per_sample ? e->horizon : ticks_per_sample;
            /* share = (age - horizon) / (STALE_GLIDE interval), Q26, at most 1 */
            int64_t share = ixi_fx_quotient((int64_t)(age - e->horizon),
                                            (int64_t)interval * IXI_TS_STALE_GLIDE_Q26, 52);
            share = share < ONE ? share : ONE;
            progress += ixi_fx_shift(share * (HALF - progress), 26);
        }
    }
    progress = progress > 0 ? (progress < ONE ? progress : ONE) : 0;
    return (int32_t)(direction * (progress - HALF));
}
