/*
 * The chapter-8 time-stamping estimator for one wheel (thesis §8.2, n = 5 events, order 2),
 * with the rules of docs/control.md ("Time stamping"): reversals, stale fits, hovering.
 *
 * Positions are in encoder steps, times in capture-timer ticks; an event is a count boundary
 * crossed, at the timer's time. Python reference: engine/control's estimator kernel
 * (on_events, estimate), which this follows rule for rule, in integers (firmware/README.md,
 * "Numerics"): the fit is solved on times centred and scaled by a power of two to [-1, 1]
 * (sigma, Q30), its coefficients in Q26 steps, positions in Q26 steps.
 */
#ifndef IXI_ESTIMATOR_H
#define IXI_ESTIMATOR_H

#include <stdint.h>

#include "coefficients.h"

#define IXI_STEP_Q26 ((int32_t)1 << 26) /* one encoder step in the estimator's Q26 */

enum ixi_fit { IXI_FIT_NONE = 0, IXI_FIT_ROUGH = 1, IXI_FIT_SMOOTH = 2 };

/* The last fit: position x (steps from the newest event's boundary) = z0 + z1 s + z2 s^2 with
 * s(t) = (m (t - t_newest) - sum) 2^-shift (Q30: a power-of-two scale of the centred times). */
typedef struct ixi_fit_poly {
    int64_t z[3];  /* Q26 steps */
    int64_t sum;   /* the sum of the fitted events' times less the newest's, ticks (<= 0) */
    int8_t shift;  /* s's shift (negative: a left shift) */
    uint8_t m;     /* the events fitted */
} ixi_fit_poly;

typedef struct ixi_estimator {
    uint64_t event_t[IXI_TS_EVENTS]; /* capture times, timer ticks (64-bit) */
    int32_t event_b[IXI_TS_EVENTS];  /* the boundary crossed: the edge at (b - 1/2) steps */
    uint8_t head;                    /* where the next event goes */
    uint8_t stored;                  /* events in the fit's window */
    int8_t direction;                /* of the newest event, +1 or -1; 0 before the first */
    uint8_t reversals;               /* events in a row that reversed the direction */
    uint8_t fit;                     /* enum ixi_fit */
    int8_t speed_exp;                /* the speed is speed_man 2^-speed_exp steps a tick */
    uint32_t speed_man;              /* ... at the newest event, from the last fit; 0: none */
    uint32_t horizon;                /* ticks after the newest event the fit is trusted */
    ixi_fit_poly poly;
} ixi_estimator;

void ixi_estimator_reset(ixi_estimator *estimator);

/* The slot of the newest event. */
static inline int ixi_estimator_newest(const ixi_estimator *estimator)
{
    return estimator->head > 0 ? estimator->head - 1 : IXI_TS_EVENTS - 1;
}

/* The count went from `from` to `to` during the last sample: record the boundaries crossed,
 * the first at timer time `first`, the last at `last` (64-bit), in between evenly spaced
 * (the wheel moves linearly within a sample), and refit. */
void ixi_estimator_events(ixi_estimator *estimator, int32_t from, int32_t to, uint64_t first,
                          uint64_t last);

/* The estimate at timer time `now`, as an offset from the count, in Q26 steps, within
 * [-1/2, 1/2] steps. */
int32_t ixi_estimator_offset(const ixi_estimator *estimator, uint64_t now,
                             uint32_t ticks_per_sample);

#endif
