/*
 * The wheel loop's discrete systems, as generated from engine.control (coefficients.h).
 *
 * Each is a SISO state-space system x' = A x + B u, y = C x + D u of order <= 3 in its
 * balanced realisation (the same transfer function the engine's kernel runs), in fixed point:
 * the input u an int32 in Q15 wire units (1/32768 of 50 urad), each state an int32 of LSB
 * 2^-k (k in coefficients.h's comment: no input can take a state past 2^31), A in Q30, B, C
 * and D as int32 mantissas of the shifts IXI_B_SHIFT, IXI_C_SHIFT and IXI_D_SHIFT
 * (coefficients.h, the same for every system: constant shifts), the output y an int64 in
 * 2^-32 % of duty.
 */
#ifndef IXI_DESIGN_H
#define IXI_DESIGN_H

#include <stdint.h>

#define IXI_MAX_ORDER 3
#define IXI_DUTY_BITS 32 /* y's LSB: 2^-32 % */

typedef struct ixi_filter_design {
    int order;
    int32_t a[IXI_MAX_ORDER][IXI_MAX_ORDER]; /* Q30 */
    int32_t b[IXI_MAX_ORDER];                /* x_i += b_i u 2^-IXI_B_SHIFT */
    int32_t c[IXI_MAX_ORDER];                /* y += c_i x_i 2^-IXI_C_SHIFT */
    int32_t d;                               /* y += d u 2^-IXI_D_SHIFT */
} ixi_filter_design;

/* The plant models whose feedforward the firmware carries (engine.control.PLANTS). */
enum ixi_plant { IXI_PLANT_MODEL_INTEGRATING = 0, IXI_PLANT_MODEL_IDENTIFIED = 1 };

typedef struct ixi_feedforward_design {
    ixi_filter_design filter;
    int differenced;                /* runs on r_k - r_(k-1) (F's zero at z = 1 made exact) */
    int32_t steady[IXI_MAX_ORDER]; /* state at rest under a unit input, (I - A)^-1 B ... */
    int steady_shift;               /* ... times 2^-steady_shift, per Q15 unit */
} ixi_feedforward_design;

extern const ixi_filter_design ixi_controller_design;
extern const ixi_feedforward_design ixi_feedforward_designs[2];
/* The stop ramp's profiles (coefficients.h): travel per unit of the last reference step, and
 * the blend onto the encoder grid, at tick i = 0 ... IXI_STOP_TICKS - 1 of the ramp. */
extern const float ixi_ramp_travel[];
extern const float ixi_ramp_blend[];

#endif
