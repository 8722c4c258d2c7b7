/* The six wheel loops (control.h): measurement, C(z) + F(z), saturation. */
#include "control.h"

#include <stddef.h>

#include "coefficients.h"

/* The count's steps in Q15 wire units. */
#define STEP_Q15 ((int64_t)IXI_UNITS_PER_STEP * IXI_Q15_PER_UNIT)
typedef char ixi_step_is_25_2_17[STEP_Q15 == 25 * 131072 ? 1 : -1];
/* The saturation in the filters' output units (2^-32 %). */
#define LIMIT_Q32 ((int64_t)IXI_DUTY_LIMIT_WHOLE_PCT << IXI_DUTY_BITS)

/* The shifts below divide negative numbers: they must be arithmetic (gcc and clang are). */
typedef char ixi_arithmetic_shift[((int64_t)-3 >> 1) == -2 ? 1 : -1];

/* v 2^-s, to nearest (halves up); 1 <= s <= 62. */
static int64_t scaled(int64_t v, int s)
{
    return (v + ((int64_t)1 << (s - 1))) >> s;
}

static int32_t clip32(int64_t v)
{
    return v > INT32_MAX ? INT32_MAX : (v < INT32_MIN ? INT32_MIN : (int32_t)v);
}

/* Within the wire's reach (+-2^30, +-1.6384 rad), where every reference the protocol can
 * express lies: the bound the feedforward's states are scaled for. */
static int32_t within_reach(int32_t r)
{
    return r > IXI_REFERENCE_LIMIT_Q15 ? IXI_REFERENCE_LIMIT_Q15
                                       : (r < -IXI_REFERENCE_LIMIT_Q15 ? -IXI_REFERENCE_LIMIT_Q15 : r);
}

void ixi_loop_init(ixi_loop *loop, int plant, int feedforward, int timestamping,
                   uint32_t ticks_per_sample)
{
    int w;
    loop->nominal = &ixi_feedforward_designs[plant == IXI_PLANT_MODEL_IDENTIFIED ? 1 : 0];
    for (w = 0; w < IXI_WHEELS; ++w) {
        loop->feedforward[w] = loop->nominal;
    }
    loop->installed_mask = 0;
    loop->use_feedforward = (uint8_t)(feedforward != 0);
    loop->timestamping = (uint8_t)(timestamping != 0);
    loop->ticks_per_sample = ticks_per_sample;
    loop->clock_started = 0;
    loop->now32 = 0;
    loop->now = 0;
}

void ixi_loop_install(ixi_loop *loop, int wheel, const ixi_feedforward_design *design)
{
    if (design == NULL) {
        loop->feedforward[wheel] = loop->nominal;
        loop->installed_mask = (uint8_t)(loop->installed_mask & ~(1u << wheel));
    } else {
        loop->installed[wheel] = *design;
        loop->feedforward[wheel] = &loop->installed[wheel];
        loop->installed_mask = (uint8_t)(loop->installed_mask | (1u << wheel));
    }
}

void ixi_loop_restart(ixi_loop *loop, const int32_t *counts, const int32_t *reference_q15)
{
    int w, i;
    for (w = 0; w < IXI_WHEELS; ++w) {
        const ixi_feedforward_design *ff = loop->feedforward[w];
        ixi_wheel *wheel = &loop->wheels[w];
        /* The differenced feedforward rests at 0; F of r at (I - A)^-1 B r. */
        const int32_t input = ff->differenced ? 0 : within_reach(reference_q15[w]);
        for (i = 0; i < IXI_MAX_ORDER; ++i) {
            wheel->xc[i] = 0;
            wheel->xf[i] = clip32(scaled((int64_t)ff->steady[i] * input, ff->steady_shift));
        }
        wheel->count = counts[w];
        ixi_estimator_reset(&wheel->estimator);
    }
}

void ixi_loop_clock(ixi_loop *loop, uint32_t now)
{
    if (!loop->clock_started) {
        loop->clock_started = 1;
        loop->now = now;
    } else {
        loop->now += (uint32_t)(now - loop->now32);
    }
    loop->now32 = now;
}

/* y = C x + D u (in 2^-32 %), then x = A x + B u: 64-bit products of 32-bit operands (the
 * Cortex-M3's SMULL and SMLAL), each sum rounded once. No state can leave int32 (the design's
 * bound); the clip is for a design that would break that promise. `order` is d->order, a
 * constant where the callers below inline it, so that the loops unroll. */
static inline int64_t filter_order(const ixi_filter_design *d, int32_t *x, int32_t u, int order)
{
    int32_t next[IXI_MAX_ORDER];
    int64_t y = 0;
    int i, j;
    for (i = 0; i < order; ++i) {
        y += (int64_t)d->c[i] * x[i];
    }
    y = scaled(y, IXI_C_SHIFT) + scaled((int64_t)d->d * u, IXI_D_SHIFT);
    for (i = 0; i < order; ++i) {
        int64_t acc = 0;
        for (j = 0; j < order; ++j) {
            acc += (int64_t)d->a[i][j] * x[j];
        }
        next[i] = clip32(scaled(acc, 30) + scaled((int64_t)d->b[i] * u, IXI_B_SHIFT));
    }
    for (i = 0; i < order; ++i) {
        x[i] = next[i];
    }
    return y;
}

/* The designs are of order 2 (the controller) and 3 (the feedforwards): those two unrolled. */
static int64_t filter_step(const ixi_filter_design *d, int32_t *x, int32_t u)
{
    switch (d->order) {
    case 2:
        return filter_order(d, x, u, 2);
    case 3:
        return filter_order(d, x, u, 3);
    default:
        return filter_order(d, x, u, d->order);
    }
}

/* A capture time of this sample's interval on the extended clock. */
static uint64_t extended(const ixi_loop *loop, uint32_t time)
{
    return loop->now - (uint32_t)(loop->now32 - time);
}

/* The wheel's command in 2^-32 % of duty. */
static int64_t wheel_step(ixi_loop *loop, int w, const ixi_encoders *enc, int32_t reference,
                          int32_t previous, ixi_loop_output *out)
{
    ixi_wheel *wheel = &loop->wheels[w];
    const int32_t count = enc->count[w];
    int32_t offset = 0, offset_q15 = 0;
    int64_t command;
    if (loop->timestamping) {
        if (count != wheel->count) {
            ixi_estimator_events(&wheel->estimator, wheel->count, count,
                                 extended(loop, enc->first_edge[w]),
                                 extended(loop, enc->last_edge[w]));
        }
        offset = ixi_estimator_offset(&wheel->estimator, loop->now, loop->ticks_per_sample);
        /* Q26 steps to Q15 units: times 100 32768 2^-26 = 25 2^-9 */
        offset_q15 = (int32_t)(((int64_t)offset * 25 + 256) >> 9);
    }
    wheel->count = count;
    out->offset_q26[w] = offset;
    reference = within_reach(reference);
    previous = within_reach(previous);
    /* e = r - measured, in integers. */
    command = filter_step(&ixi_controller_design, wheel->xc,
                          clip32((int64_t)reference - count * STEP_Q15 - offset_q15));
    if (loop->use_feedforward) {
        const ixi_feedforward_design *ff = loop->feedforward[w];
        command += filter_step(&ff->filter, wheel->xf,
                               ff->differenced ? (int32_t)((int64_t)reference - previous) : reference);
    }
    return command;
}

void ixi_loop_step(ixi_loop *loop, const ixi_encoders *encoders, const int32_t *reference_q15,
                   const int32_t *previous_q15, ixi_loop_output *out)
{
    int w;
    out->saturated = 0;
    for (w = 0; w < IXI_WHEELS; ++w) {
        int64_t duty = wheel_step(loop, w, encoders, reference_q15[w], previous_q15[w], out);
        if (duty > LIMIT_Q32 || duty < -LIMIT_Q32) {
            out->saturated = (uint8_t)(out->saturated | (1u << w));
            duty = duty > 0 ? LIMIT_Q32 : -LIMIT_Q32;
        }
        /* Within +-50 % it fits Q24 in an int32, which a float takes to its last bit. */
        out->duty_q24[w] = (int32_t)scaled(duty, IXI_DUTY_BITS - 24);
        out->duty_pct[w] = (float)out->duty_q24[w] * (1.0f / 16777216.0f);
    }
}
