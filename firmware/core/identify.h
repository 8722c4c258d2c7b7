/*
 * The identification experiment (docs/protocol.md, "IDENTIFY"; thesis 6.2, figure 6.3): every
 * reference 0, a proportional controller u = kp e on each wheel, white noise n added after it
 * on one wheel, u saturated at +-50 %, and every sample's n, e and u sent in IDENT_DATA.
 *
 * Integers only, exactly as docs/protocol.md spells them out, so that the Python reference
 * (studio/robot/firmware_identify.py) and this core agree bit for bit: the noise is
 * engine/identification/noise.py's xorshift32.
 */
#ifndef IXI_IDENTIFY_H
#define IXI_IDENTIFY_H

#include <stdint.h>

#include "control.h"
#include "protocol.h"

#define IXI_IDENT_MAX_SAMPLES 0x1000000u /* 2^24 */

typedef struct ixi_identify {
    uint32_t samples;     /* M */
    uint32_t k;           /* the next sample */
    uint32_t noise_state; /* xorshift32 */
    uint16_t kp_units;
    uint16_t amplitude_units;
    uint8_t wheel;
    ixi_ident_data pending; /* the samples of the next IDENT_DATA */
} ixi_identify;

/* Whether every parameter of `request` is within its range (else NAK PARAMETER). */
int ixi_identify_valid(const ixi_identify_request *request);

/* A new experiment of `request` (valid), from its sample 0. */
void ixi_identify_start(ixi_identify *x, const ixi_identify_request *request);

/* Sample k of the experiment with the encoders at `counts`: the duties into `out` (its
 * offsets 0: the count is what it measures); returns 1, with the five samples in `data`
 * (all but its run_id), after every fifth. */
int ixi_identify_step(ixi_identify *x, const int32_t *counts, ixi_loop_output *out,
                      ixi_ident_data *data);

#endif
