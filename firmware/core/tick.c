/*
 * The control sample (firmware.h, ixi_fw_tick): the watchdog, one setpoint executed, the stop
 * ramp, the e-stop's clamp, the wheel loops or the identification experiment, and telemetry
 * every 5th sample.
 * Python reference: studio/robot/firmware.py, Firmware.step, _begin_ramp and _telemetry.
 */
#include "coefficients.h"
#include "firmware.h"
#include "internal.h"
#include "numeric.h"

#if IXI_STOP_TICKS % 2 != 0 || IXI_STOP_TICKS > 255
#error "the stop ramp needs an even number of ticks, at most 255"
#endif

#define STEP_Q15 ((int64_t)IXI_UNITS_PER_STEP * IXI_Q15_PER_UNIT)
#define RAMP_BOUND_Q15 2147483520.0f

static int64_t floor_div(int64_t x, int64_t d)
{
    return x >= 0 ? x / d : -((-x + d - 1) / d);
}

static int32_t clip(int64_t x, int32_t lo, int32_t hi)
{
    return x < lo ? lo : (x > hi ? hi : (int32_t)x);
}

void ixi_fw_begin_ramp(ixi_firmware *fw, uint8_t then, uint8_t error)
{
    /* From r0 and its speed v0: r(tau) = r0 + v0 T (tau - tau^3 + tau^4 / 2) + (c - e)(3 tau^2
     * - 2 tau^3), e = r0 + v0 T / 2, c the count nearest e in the wheels' range
     * (docs/protocol.md, "The stop ramp"); in Q15 units v0 T = 50 (r0 - previous).
     * Between samples `previous` holds the reference of the sample before the latest (it is
     * taken at the start of each sample, before the sample replaces `reference`), so that
     * r0 - previous is the reference's step at the latest sample: its speed, whether the STOP
     * arrives between samples or the watchdog fires at the start of one. As the Python
     * reference (Firmware._previous_reference). */
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        const int64_t r0 = fw->reference[w];
        const int64_t step = r0 - fw->previous[w];
        const int64_t end = r0 + step * (IXI_STOP_TICKS / 2);
        const int64_t target = floor_div(end + STEP_Q15 / 2, STEP_Q15) * STEP_Q15;
        fw->ramp.start[w] = (int32_t)r0;
        fw->ramp.step[w] = (float)step;
        fw->ramp.blend[w] = (float)(clip(target, fw->clip_lo_q15, fw->clip_hi_q15) - end);
    }
    fw->ramp.active = 1;
    fw->ramp.index = 0;
    fw->ramp.then_state = then;
    fw->ramp.then_error = error;
    ixi_queue_clear(&fw->queue);
    fw->state = IXI_STOPPING;
    if (error != IXI_E_NONE) {
        fw->error = error;
    }
}

static void ramp_reference(ixi_firmware *fw)
{
    const int i = fw->ramp.index;
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        const float delta =
            fw->ramp.step[w] * ixi_ramp_travel[i] + fw->ramp.blend[w] * ixi_ramp_blend[i];
        /* To int32_t, not int64_t: libgcc converts a float to a 64-bit integer in double
         * arithmetic (__aeabi_f2lz), which would put double emulation in the tick. The bound,
         * the largest float below 2^31, is past the wheel's whole range in Q15 (2.06e9), so
         * the clip below gives the same reference. */
        const float bounded = delta > RAMP_BOUND_Q15 ? RAMP_BOUND_Q15
                              : delta < -RAMP_BOUND_Q15 ? -RAMP_BOUND_Q15
                                                        : delta;
        const int64_t rounded = (int32_t)(bounded + (bounded >= 0.0f ? 0.5f : -0.5f));
        fw->reference[w] = clip(fw->ramp.start[w] + rounded, fw->clip_lo_q15, fw->clip_hi_q15);
    }
    if (++fw->ramp.index == IXI_STOP_TICKS) {
        fw->ramp.active = 0;
        fw->state = fw->ramp.then_state;
        fw->error = fw->ramp.then_error;
    }
}

static void execute(ixi_firmware *fw)
{
    ixi_run *run = &fw->run;
    int16_t setpoint[IXI_WHEELS];
    const uint32_t seq = run->next_seq - fw->queue.level;
    int w;
    if (ixi_queue_pop(&fw->queue, setpoint)) {
        for (w = 0; w < IXI_WHEELS; ++w) {
            fw->reference[w] = (int32_t)setpoint[w] * IXI_Q15_PER_UNIT;
            fw->last.setpoint[w] = setpoint[w];
        }
        fw->last.executed = 1;
        fw->last.executed_seq = seq;
        run->executed_seq = seq;
        run->starved = 0;
        if (seq == run->total - 1) {
            fw->state = IXI_IDLE;
        }
    } else if (!run->starved) {
        /* Starved: hold the last setpoint until more arrive, and count it once. */
        run->underruns = (uint16_t)(run->underruns + 1);
        run->starved = 1;
    }
}

/* The reference in wire units, as numpy's rint of the value would give it. */
static int16_t units_of_q15(int32_t q15)
{
    int64_t q = floor_div(q15, IXI_Q15_PER_UNIT);
    int64_t rest = q15 - q * IXI_Q15_PER_UNIT;
    if (2 * rest > IXI_Q15_PER_UNIT || (2 * rest == IXI_Q15_PER_UNIT && (q & 1))) {
        ++q;
    }
    return (int16_t)clip(q, -32768, 32767);
}

void ixi_fw_telemetry(const ixi_firmware *fw, ixi_message *m)
{
    ixi_telemetry *t = &m->body.telemetry;
    int w;
    m->type = IXI_TELEMETRY;
    m->version = (uint8_t)IXI_PROTOCOL_VERSION;
    t->tick = fw->tick;
    t->run_id = fw->run.run_id;
    t->state = fw->state;
    t->error = fw->error;
    t->executed_seq = fw->run.executed_seq;
    t->next_seq = fw->run.next_seq;
    t->buffer_level = (uint16_t)fw->queue.level;
    t->underruns = fw->run.underruns;
    t->crc_errors = fw->crc_errors;
    t->saturated = fw->loop_out.saturated;
    t->flags = fw->loop.installed_mask; /* bit w: wheel w runs a host's feedforward */
    for (w = 0; w < IXI_WHEELS; ++w) {
        const int64_t offset = (int64_t)fw->loop_out.offset_q26[w] * IXI_UNITS_PER_STEP;
        const int64_t measured = (int64_t)fw->counts[w] * IXI_UNITS_PER_STEP +
                                 ixi_shift_round_even(offset, 26);
        t->measured[w] = (int16_t)clip(measured, -32768, 32767);
        t->reference[w] = units_of_q15(fw->reference[w]);
        /* 0.01 % units, rounded as numpy's rint: within +-5000, as the duty is */
        t->duty[w] = (int16_t)ixi_shift_round_even((int64_t)fw->loop_out.duty_q24[w] * 100, 24);
    }
}

static void telemetry(ixi_firmware *fw)
{
    ixi_message m;
    ixi_fw_telemetry(fw, &m);
    ixi_fw_send(fw, &m);
}

static void watchdog(ixi_firmware *fw)
{
    if ((fw->state == IXI_LOADING || fw->state == IXI_RUNNING || fw->state == IXI_IDENTIFYING) &&
        fw->tick - fw->last_frame_tick >= fw->config.watchdog_ticks) {
        if (fw->state == IXI_RUNNING) {
            ixi_fw_begin_ramp(fw, IXI_HOLDING, IXI_E_WATCHDOG);
        } else {
            if (fw->state == IXI_IDENTIFYING) {
                /* The reference was 0, no speed to ramp from: hold where the wheels are. */
                ixi_fw_restart_loop(fw);
            }
            ixi_queue_clear(&fw->queue);
            fw->state = IXI_HOLDING;
            fw->error = IXI_E_WATCHDOG;
        }
    }
}

static void clamped(ixi_firmware *fw)
{
    /* Drive off: no duty, the wheels held by the piezos where they are. */
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        fw->reference[w] = fw->counts[w] * (IXI_UNITS_PER_STEP * IXI_Q15_PER_UNIT);
        fw->loop_out.duty_pct[w] = 0.0f;
        fw->loop_out.duty_q24[w] = 0;
        fw->loop_out.offset_q26[w] = 0;
    }
    fw->loop_out.saturated = 0;
}

static void identify_sample(ixi_firmware *fw)
{
    ixi_message m;
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        fw->reference[w] = 0;
    }
    if (ixi_identify_step(&fw->ident, fw->counts, &fw->loop_out, &m.body.ident_data)) {
        m.type = IXI_IDENT_DATA;
        m.version = (uint8_t)IXI_PROTOCOL_VERSION;
        ixi_fw_send(fw, &m);
    }
    if (fw->ident.k == fw->ident.samples) {
        /* Done: the loops hold where the wheels are, from the next sample (its counts). */
        fw->state = IXI_IDLE;
        fw->restart_pending = 1;
    }
}

void ixi_fw_tick(ixi_firmware *fw, const ixi_encoders *encoders)
{
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        fw->counts[w] = encoders->count[w];
    }
    ixi_loop_clock(&fw->loop, encoders->now);
    if (fw->restart_pending) {
        fw->restart_pending = 0;
        ixi_fw_restart_loop(fw);
    }
    watchdog(fw);
    fw->last.tick = fw->tick;
    fw->last.state = fw->state;
    fw->last.executed = 0;
    /* The reference of the sample before: the differenced feedforward's, and the stop ramp's
     * speed between samples (ixi_fw_begin_ramp). */
    for (w = 0; w < IXI_WHEELS; ++w) {
        fw->previous[w] = fw->reference[w];
    }
    if (fw->state == IXI_RUNNING) {
        execute(fw);
    } else if (fw->state == IXI_STOPPING && fw->ramp.active) {
        ramp_reference(fw);
    }
    fw->last.run_id = fw->run.run_id;
    if (fw->state == IXI_ESTOPPED) {
        clamped(fw);
    } else if (fw->state == IXI_IDENTIFYING) {
        identify_sample(fw);
    } else {
        ixi_loop_step(&fw->loop, encoders, fw->reference, fw->previous, &fw->loop_out);
    }
    fw->drive.enabled = (uint8_t)(fw->state != IXI_ESTOPPED);
    for (w = 0; w < IXI_WHEELS; ++w) {
        fw->drive.duty_pct[w] = fw->drive.enabled ? fw->loop_out.duty_pct[w] : 0.0f;
    }
    if (fw->telemetry_phase == 0) {
        telemetry(fw);
    }
    fw->telemetry_phase =
        (uint8_t)(fw->telemetry_phase + 1 == IXI_TELEMETRY_DIVIDER ? 0 : fw->telemetry_phase + 1);
    ++fw->tick;
}
