/*
 * The time-stamping estimator's least-squares fit (thesis eq. 8.3) through the newest events
 * of an `ixi_estimator`, in integers: times centred and scaled by a power of two (Q30), the
 * solve by Gram-Schmidt, the coefficients in Q26 steps (firmware/README.md, "Numerics").
 */
#ifndef IXI_ESTIMATOR_FIT_H
#define IXI_ESTIMATOR_FIT_H

#include <stdint.h>

#include "estimator.h"

typedef struct ixi_fit_result {
    int ok;
    ixi_fit_poly poly;
    int64_t misses; /* the squared residuals' sum, Q52 steps^2; -1: an exact fit */
} ixi_fit_result;

/* 2^28 / m for the event counts m = 0 ... IXI_TS_EVENTS: a multiply where a division was. */
extern const int32_t ixi_inverse_q28[IXI_TS_EVENTS + 1];

/* Order min(2, m - 1) through the newest `m` events; not ok with fewer than 2 events, all at
 * one time, or a singular system. */
void ixi_estimator_fit(const ixi_estimator *estimator, int m, ixi_fit_result *result);

#endif
