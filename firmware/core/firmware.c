/*
 * The robot's side of the protocol (firmware.h): frames and their answers, the states, the
 * queue. The sample itself (watchdog, execution, stop ramp, e-stop, telemetry) is in tick.c.
 * Python reference: studio/robot/firmware.py, Firmware.receive and its helpers.
 */
#include "firmware.h"

#include <string.h>

#include "coefficients.h"
#include "feedforward.h"
#include "internal.h"

static int64_t round_div(int64_t x, int64_t d)
{
    /* x / d to nearest, halves to even, d > 0 (numpy's rint of the quotient). */
    int64_t q = x >= 0 ? x / d : -((-x + d - 1) / d);
    int64_t r = x - q * d;
    if (2 * r > d || (2 * r == d && (q & 1))) {
        ++q;
    }
    return q;
}

int ixi_fw_init(ixi_firmware *fw, const ixi_config *config, const int32_t *counts)
{
    int w;
    if (config->capacity < 1 || config->capacity > IXI_QUEUE_MAX ||
        config->capacity > 0xFFFFu) {
        return IXI_INIT_CAPACITY;
    }
    if (config->timer_ticks_per_sample < 1) {
        return IXI_INIT_TIMER;
    }
    if (config->plant > IXI_PLANT_MODEL_IDENTIFIED) {
        return IXI_INIT_PLANT;
    }
    /* Setpoints are rounded to the wire unit, so the limits are too: pi/2 travels as 31416. */
    if (config->wheel_min_nrad >= config->wheel_max_nrad ||
        round_div(config->wheel_min_nrad, 50000) < -32768 ||
        round_div(config->wheel_max_nrad, 50000) > 32767) {
        return IXI_INIT_RANGE;
    }
    memset(fw, 0, sizeof *fw);
    fw->config = *config;
    fw->limit_lo_units = (int32_t)round_div(config->wheel_min_nrad, 50000);
    fw->limit_hi_units = (int32_t)round_div(config->wheel_max_nrad, 50000);
    fw->clip_lo_q15 = (int32_t)round_div((int64_t)config->wheel_min_nrad * IXI_Q15_PER_UNIT, 50000);
    fw->clip_hi_q15 = (int32_t)round_div((int64_t)config->wheel_max_nrad * IXI_Q15_PER_UNIT, 50000);
    fw->state = IXI_IDLE;
    fw->error = IXI_E_NONE;
    fw->run.executed_seq = IXI_NO_SEQUENCE;
    ixi_queue_init(&fw->queue, config->capacity);
    ixi_decoder_reset(&fw->decoder);
    ixi_loop_init(&fw->loop, config->plant, config->feedforward, config->timestamping,
                  config->timer_ticks_per_sample);
    for (w = 0; w < IXI_WHEELS; ++w) {
        fw->counts[w] = counts[w];
    }
    ixi_fw_restart_loop(fw);
    fw->drive.enabled = 1;
    return IXI_INIT_OK;
}

void ixi_fw_restart_loop(ixi_firmware *fw)
{
    /* A loop at rest where the wheels are, holding their count (what the encoders say). */
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        fw->reference[w] = fw->counts[w] * (IXI_UNITS_PER_STEP * IXI_Q15_PER_UNIT);
        fw->previous[w] = fw->reference[w];
    }
    ixi_loop_restart(&fw->loop, fw->counts, fw->reference);
}

void ixi_fw_send(ixi_firmware *fw, const ixi_message *message)
{
    uint8_t frame[IXI_MAX_TX_FRAME];
    size_t length = ixi_encode(message, frame, sizeof frame);
    if (length == 0 || length > IXI_TX_BYTES - fw->tx_length) {
        ++fw->tx_dropped; /* as a UART with nobody listening would */
        return;
    }
    {
        /* into the ring in at most two pieces: up to its end, then from its start */
        const uint32_t tail = fw->tx_head + fw->tx_length;
        const uint32_t at = tail >= IXI_TX_BYTES ? tail - IXI_TX_BYTES : tail;
        const size_t first = length < IXI_TX_BYTES - at ? length : IXI_TX_BYTES - at;
        memcpy(fw->tx + at, frame, first);
        memcpy(fw->tx, frame + first, length - first);
        fw->tx_length += (uint32_t)length;
    }
}

size_t ixi_fw_tx_take(ixi_firmware *fw, uint8_t *out, size_t capacity)
{
    size_t n = 0;
    while (n < capacity && fw->tx_length > 0) {
        out[n++] = fw->tx[fw->tx_head];
        fw->tx_head = fw->tx_head + 1 == IXI_TX_BYTES ? 0 : fw->tx_head + 1;
        --fw->tx_length;
    }
    return n;
}

static void answer(ixi_firmware *fw, uint8_t kind, uint8_t type, uint8_t code)
{
    ixi_message m;
    m.type = kind;
    m.version = (uint8_t)IXI_PROTOCOL_VERSION;
    m.body.answer.type = type;
    m.body.answer.code = code;
    m.body.answer.run_id = fw->run.run_id;
    m.body.answer.next_seq = fw->run.next_seq;
    m.body.answer.buffer_level = (uint16_t)fw->queue.level;
    ixi_fw_send(fw, &m);
}

static void ack(ixi_firmware *fw, uint8_t type)
{
    answer(fw, IXI_ACK, type, 0);
}

static void nak(ixi_firmware *fw, uint8_t type, uint8_t code)
{
    answer(fw, IXI_NAK, type, code);
}

static void info(ixi_firmware *fw, uint32_t nonce)
{
    ixi_message m;
    m.type = IXI_INFO;
    m.version = (uint8_t)IXI_PROTOCOL_VERSION;
    m.body.info.nonce = nonce;
    m.body.info.protocol_version = (uint16_t)IXI_PROTOCOL_VERSION;
    m.body.info.capacity_setpoints = (uint16_t)fw->config.capacity;
    m.body.info.rate_hz = (uint16_t)IXI_RATE_HZ;
    m.body.info.telemetry_divider = (uint16_t)IXI_TELEMETRY_DIVIDER;
    m.body.info.setpoint_unit_urad = (uint16_t)IXI_SETPOINT_UNIT_URAD;
    memcpy(m.body.info.firmware_id, fw->config.firmware_id, IXI_FIRMWARE_ID_BYTES);
    memcpy(m.body.info.fingerprint, fw->config.fingerprint, IXI_FINGERPRINT_BYTES);
    ixi_fw_send(fw, &m);
}

static void begin(ixi_firmware *fw, uint16_t run_id, uint32_t total)
{
    if ((fw->state == IXI_LOADING || fw->state == IXI_RUNNING) && run_id == fw->run.run_id) {
        ack(fw, IXI_BEGIN); /* resent because its ACK was lost: the run goes on as it is */
        return;
    }
    if (fw->state == IXI_RUNNING || fw->state == IXI_STOPPING || fw->state == IXI_IDENTIFYING) {
        nak(fw, IXI_BEGIN, IXI_E_BAD_STATE);
        return;
    }
    if (fw->state == IXI_ESTOPPED) {
        /* Power the drive again, at rest where the wheels are clamped: at the next sample,
         * whose encoder counts say where that is (the last sample's may be a count behind). */
        fw->restart_pending = 1;
        fw->drive.enabled = 1;
    }
    memset(&fw->run, 0, sizeof fw->run);
    fw->run.run_id = run_id;
    fw->run.total = total;
    fw->run.executed_seq = IXI_NO_SEQUENCE;
    ixi_queue_clear(&fw->queue);
    fw->state = IXI_LOADING;
    fw->error = IXI_E_NONE;
    ack(fw, IXI_BEGIN);
}

/* Every one of the `count` values within the wheels' range (one unsigned compare each: a
 * value below the low limit wraps past the range's width). */
static int within_limits(const ixi_firmware *fw, const int16_t *values, size_t count)
{
    const uint32_t lo = (uint32_t)fw->limit_lo_units;
    const uint32_t width = (uint32_t)fw->limit_hi_units - lo;
    size_t i;
    if (fw->limit_hi_units < fw->limit_lo_units) {
        return count == 0;
    }
    for (i = 0; i < count; ++i) {
        if ((uint32_t)(int32_t)values[i] - lo > width) {
            return 0;
        }
    }
    return 1;
}

static void setpoints(ixi_firmware *fw, const ixi_setpoints *s)
{
    ixi_run *run = &fw->run;
    uint32_t skip, fresh;
    if (fw->state != IXI_LOADING && fw->state != IXI_RUNNING) {
        nak(fw, IXI_SETPOINTS, IXI_E_BAD_STATE);
        return;
    }
    if (s->run_id != run->run_id) {
        nak(fw, IXI_SETPOINTS, IXI_E_RUN_ID);
        return;
    }
    if (s->first_seq > run->next_seq) {
        nak(fw, IXI_SETPOINTS, IXI_E_GAP); /* a frame before it was lost */
        return;
    }
    if (!within_limits(fw, &s->values[0][0], (size_t)s->count * IXI_WHEELS)) {
        nak(fw, IXI_SETPOINTS, IXI_E_SETPOINT_RANGE);
        return;
    }
    if ((uint64_t)s->first_seq + s->count > run->total) {
        nak(fw, IXI_SETPOINTS, IXI_E_SETPOINT_RANGE);
        return;
    }
    /* Setpoints before next_seq are queued or executed already: a resent frame adds only
     * what is new, so no setpoint ever runs twice. */
    skip = run->next_seq - s->first_seq;
    fresh = s->count > skip ? s->count - skip : 0;
    if (!ixi_queue_fits(&fw->queue, fresh)) {
        nak(fw, IXI_SETPOINTS, IXI_E_BUFFER_FULL);
        return;
    }
    if (fresh > 0) {
        ixi_queue_push_many(&fw->queue, s->values + skip, fresh);
    }
    run->next_seq += fresh;
    ack(fw, IXI_SETPOINTS);
}

static void start(ixi_firmware *fw, uint16_t run_id)
{
    if (run_id != fw->run.run_id) {
        nak(fw, IXI_START, IXI_E_RUN_ID);
        return;
    }
    if (fw->state == IXI_LOADING) {
        fw->state = IXI_RUNNING;
    } else if (fw->state != IXI_RUNNING) {
        nak(fw, IXI_START, IXI_E_BAD_STATE);
        return;
    }
    ack(fw, IXI_START);
}

static void identify(ixi_firmware *fw, const ixi_identify_request *r)
{
    if (r->run_id == fw->run.run_id &&
        (fw->state == IXI_IDENTIFYING || fw->state == IXI_IDLE || fw->state == IXI_HOLDING ||
         fw->state == IXI_ESTOPPED)) {
        /* Resent because its ACK was lost: the experiment goes on, or, ended, is not run
         * again (nor an e-stop cleared) by a late copy. */
        ack(fw, IXI_IDENTIFY);
        return;
    }
    if (fw->state != IXI_IDLE && fw->state != IXI_HOLDING && fw->state != IXI_ESTOPPED) {
        nak(fw, IXI_IDENTIFY, IXI_E_BAD_STATE);
        return;
    }
    if (!ixi_identify_valid(r)) {
        nak(fw, IXI_IDENTIFY, IXI_E_PARAMETER);
        return;
    }
    /* From the next sample on; the drive on again after an e-stop (the experiment's duties
     * do not use the loops, which restart when it ends). */
    fw->drive.enabled = 1;
    memset(&fw->run, 0, sizeof fw->run);
    fw->run.run_id = r->run_id;
    fw->run.executed_seq = IXI_NO_SEQUENCE;
    ixi_queue_clear(&fw->queue);
    ixi_identify_start(&fw->ident, r);
    fw->state = IXI_IDENTIFYING;
    fw->error = IXI_E_NONE;
    ack(fw, IXI_IDENTIFY);
}

static void feedforward(ixi_firmware *fw, const ixi_feedforward_request *r)
{
    ixi_feedforward_design design;
    if (fw->state != IXI_IDLE && fw->state != IXI_HOLDING && fw->state != IXI_ESTOPPED) {
        nak(fw, IXI_FEEDFORWARD, IXI_E_BAD_STATE);
        return;
    }
    if (!ixi_feedforward_valid(r, fw->loop.nominal->differenced)) {
        nak(fw, IXI_FEEDFORWARD, IXI_E_PARAMETER);
        return;
    }
    if (r->flags & IXI_FEEDFORWARD_NOMINAL) {
        ixi_loop_install(&fw->loop, r->wheel, NULL);
    } else {
        ixi_feedforward_design_of(r, &design);
        ixi_loop_install(&fw->loop, r->wheel, &design);
    }
    if (fw->state != IXI_ESTOPPED) {
        /* The loops restart at rest where the wheels are, at the next sample (its counts);
         * after an e-stop the BEGIN or IDENTIFY that powers the drive again restarts them. */
        fw->restart_pending = 1;
    }
    ack(fw, IXI_FEEDFORWARD);
}

static void stop(ixi_firmware *fw)
{
    if (fw->state == IXI_RUNNING) {
        ixi_fw_begin_ramp(fw, IXI_IDLE, IXI_E_NONE);
    } else if (fw->state == IXI_LOADING) {
        ixi_queue_clear(&fw->queue);
        fw->state = IXI_IDLE;
    } else if (fw->state == IXI_IDENTIFYING) {
        /* The experiment ends early: the loops hold where the wheels are at the next sample. */
        fw->state = IXI_IDLE;
        fw->restart_pending = 1;
    }
    ack(fw, IXI_STOP);
}

static void estop(ixi_firmware *fw)
{
    if (fw->state != IXI_ESTOPPED) {
        /* The drive goes off between two samples: the wheels clamp where they are now. */
        ++fw->drive_offs;
    }
    fw->drive.enabled = 0;
    ixi_queue_clear(&fw->queue);
    fw->ramp.active = 0;
    fw->state = IXI_ESTOPPED;
    fw->error = IXI_E_ESTOP;
    ack(fw, IXI_ESTOP);
}

static void handle(ixi_firmware *fw, ixi_decoded decoded, const ixi_message *m)
{
    if (decoded.error != IXI_E_NONE) {
        if (decoded.error == IXI_E_CRC || decoded.error == IXI_E_OVERSIZE) {
            ++fw->crc_errors;
        }
        /* A NAK at once lets the host resend now instead of at its timeout. */
        nak(fw, decoded.refused_type,
            decoded.error == IXI_E_OVERSIZE ? (uint8_t)IXI_E_CRC : decoded.error);
        return;
    }
    fw->last_frame_tick = fw->tick;
    switch (m->type) {
    case IXI_HELLO:
        info(fw, m->body.nonce);
        break;
    case IXI_HEARTBEAT:
        break;
    case IXI_BEGIN:
        begin(fw, m->body.begin.run_id, m->body.begin.total_setpoints);
        break;
    case IXI_SETPOINTS:
        setpoints(fw, &m->body.setpoints);
        break;
    case IXI_START:
        start(fw, m->body.run_id);
        break;
    case IXI_STOP:
        stop(fw);
        break;
    case IXI_ESTOP:
        estop(fw);
        break;
    case IXI_IDENTIFY:
        identify(fw, &m->body.identify);
        break;
    case IXI_FEEDFORWARD:
        feedforward(fw, &m->body.feedforward);
        break;
    default:
        /* Robot-to-host messages have no business arriving here. */
        nak(fw, m->type, IXI_E_MALFORMED);
        break;
    }
}

void ixi_fw_receive(ixi_firmware *fw, const uint8_t *data, size_t length)
{
    size_t i = 0;
    ixi_decoded decoded;
    while (i < length) {
        /* A frame's bytes in bulk, then its delimiter (ixi_decoder_push's rules either way). */
        i += ixi_decoder_take(&fw->decoder, data + i, length - i);
        if (i < length) {
            if (ixi_decoder_push(&fw->decoder, data[i], &decoded, &fw->scratch)) {
                handle(fw, decoded, &fw->scratch);
            }
            ++i;
        }
    }
}
