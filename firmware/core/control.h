/*
 * The six wheel loops (docs/control.md), the controller's side only: per wheel, at 500 Hz,
 * the measurement (the encoder count, or the time-stamped estimate), the controller C(z) of
 * the error, the feedforward F(z) of the reference, and the saturation at +-50 % duty.
 *
 * The plant is not here: on a robot it is the motor; in the twin it stays simulated in Python
 * (engine.control). References arrive in Q15 wire units (1/32768 of 50 urad), so that the
 * queue's setpoints are exact and the error r - count is formed exactly in integers.
 */
#ifndef IXI_CONTROL_H
#define IXI_CONTROL_H

#include <stdint.h>

#include "design.h"
#include "estimator.h"
#include "hal.h"

#define IXI_Q15_PER_UNIT 32768
#define IXI_UNITS_PER_STEP 100 /* the encoder's 0.005 rad in 50 urad */

typedef struct ixi_wheel {
    int32_t xc[IXI_MAX_ORDER]; /* the controller's state (design.h: fixed point) */
    int32_t xf[IXI_MAX_ORDER]; /* the feedforward's state */
    int32_t count;           /* the count at the previous sample */
    ixi_estimator estimator;
} ixi_wheel;

typedef struct ixi_loop {
    ixi_wheel wheels[IXI_WHEELS];
    const ixi_feedforward_design *feedforward[IXI_WHEELS]; /* each wheel's: nominal or installed */
    const ixi_feedforward_design *nominal;                 /* the plant's (coefficients.h) */
    ixi_feedforward_design installed[IXI_WHEELS];          /* FEEDFORWARD's, in RAM */
    uint8_t installed_mask;                                /* bit w: wheel w runs installed[w] */
    uint8_t use_feedforward;
    uint8_t timestamping;
    uint8_t clock_started;
    uint32_t ticks_per_sample; /* the capture timer's */
    uint32_t now32;         /* the timer at the last sample, as read */
    uint64_t now;           /* ... extended to 64 bits */
} ixi_loop;

typedef struct ixi_loop_output {
    float duty_pct[IXI_WHEELS];       /* after saturation, for the drive */
    int32_t duty_q24[IXI_WHEELS];     /* the same in Q24 %, exactly: for telemetry */
    int32_t offset_q26[IXI_WHEELS]; /* what the controller saw less the count, Q26 steps */
    uint8_t saturated;                /* bit w: wheel w's command exceeded +-50 % */
} ixi_loop_output;

void ixi_loop_init(ixi_loop *loop, int plant, int feedforward, int timestamping,
                   uint32_t ticks_per_sample);

/* Wheel `wheel` runs `design` from the next restart on (copied), or the nominal one (NULL). */
void ixi_loop_install(ixi_loop *loop, int wheel, const ixi_feedforward_design *design);

/* Start (again) at rest: the wheels at `counts`, holding `reference_q15` (its count): the
 * controller settled on a zero error, the feedforward on the reference, no encoder events. */
void ixi_loop_restart(ixi_loop *loop, const int32_t *counts, const int32_t *reference_q15);

/* Advance the capture timer's extension to this sample; every sample, whatever the state. */
void ixi_loop_clock(ixi_loop *loop, uint32_t now);

/* One sample of the six loops towards `reference_q15`; `previous_q15` is the last sample's
 * reference (the differenced feedforward's input is their difference). */
void ixi_loop_step(ixi_loop *loop, const ixi_encoders *encoders, const int32_t *reference_q15,
                   const int32_t *previous_q15, ixi_loop_output *out);

#endif
