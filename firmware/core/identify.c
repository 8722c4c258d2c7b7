/* The identification experiment (identify.h). Python reference: studio/robot/firmware_identify.py. */
#include "identify.h"

#define DUTY_LIMIT_UNITS 5000 /* +-50 % in 0.01 % units */
#define GAIN_DIVISOR 20000    /* kp [0.01 %/rad] e [50 urad] = kp e / 20000 [0.01 %] */

/* x / d rounded half away from zero, d > 0. */
static int64_t round_half_away(int64_t x, int64_t d)
{
    return x >= 0 ? (x + d / 2) / d : -((-x + d / 2) / d);
}

static int16_t clip16(int64_t x)
{
    return (int16_t)(x > 32767 ? 32767 : (x < -32768 ? -32768 : x));
}

int ixi_identify_valid(const ixi_identify_request *r)
{
    return r->wheel < IXI_WHEELS && r->flags == 0 && r->kp_units >= 1 &&
           r->amplitude_units <= DUTY_LIMIT_UNITS && r->samples >= IXI_IDENT_BATCH &&
           r->samples <= IXI_IDENT_MAX_SAMPLES && r->samples % IXI_IDENT_BATCH == 0 &&
           r->seed != 0;
}

void ixi_identify_start(ixi_identify *x, const ixi_identify_request *r)
{
    x->samples = r->samples;
    x->k = 0;
    x->noise_state = r->seed;
    x->kp_units = r->kp_units;
    x->amplitude_units = r->amplitude_units;
    x->wheel = r->wheel;
    x->pending.run_id = r->run_id;
    x->pending.first_sample = 0;
}

/* The generator's next value, an integer in [-A, A]: xorshift32 (13, 17, 5), then
 * ((s >> 8) (2A + 1)) >> 24 - A (engine/identification/noise.py). */
static int32_t noise(ixi_identify *x)
{
    uint32_t s = x->noise_state;
    const uint64_t span = 2u * (uint32_t)x->amplitude_units + 1u;
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    x->noise_state = s;
    return (int32_t)(((uint64_t)(s >> 8) * span) >> 24) - (int32_t)x->amplitude_units;
}

int ixi_identify_step(ixi_identify *x, const int32_t *counts, ixi_loop_output *out,
                      ixi_ident_data *data)
{
    const uint32_t slot = x->k % IXI_IDENT_BATCH;
    const int32_t n = noise(x);
    int w;
    out->saturated = 0;
    x->pending.noise[slot] = (int16_t)n;
    for (w = 0; w < IXI_WHEELS; ++w) {
        /* e = 0 - count, in 50 urad; the controller's output rounded to 0.01 % of duty. */
        const int64_t e = -(int64_t)IXI_UNITS_PER_STEP * counts[w];
        const int64_t command =
            round_half_away(e * x->kp_units, GAIN_DIVISOR) + (w == x->wheel ? n : 0);
        const int64_t u = command > DUTY_LIMIT_UNITS    ? DUTY_LIMIT_UNITS
                          : command < -DUTY_LIMIT_UNITS ? -DUTY_LIMIT_UNITS
                                                        : command;
        if (u != command) {
            out->saturated = (uint8_t)(out->saturated | (1u << w));
        }
        x->pending.error[slot][w] = clip16(e);
        x->pending.duty[slot][w] = (int16_t)u;
        /* The drive gets u 0.01 %, the float nearest it; telemetry the Q24 value, which
         * rounds back to u exactly. */
        out->duty_q24[w] = (int32_t)round_half_away(u * 16777216, 100);
        out->duty_pct[w] = (float)(int32_t)u / 100.0f;
        out->offset_q26[w] = 0;
    }
    ++x->k;
    if (slot + 1 < IXI_IDENT_BATCH) {
        return 0;
    }
    x->pending.first_sample = x->k - IXI_IDENT_BATCH;
    *data = x->pending;
    return 1;
}
