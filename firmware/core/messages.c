/*
 * Message layouts (docs/protocol.md, "Messages"): bodies to bytes and back, little-endian,
 * and the checks that refuse a frame: CRC, type, version, length.
 *
 * Python reference: studio/robot/bodies.py (pack_body, unpack_body) and
 * studio/robot/protocol.py (payload_of, decode_payload, _check_length).
 */
#include "protocol.h"

#include <string.h>

static void put_u16(uint8_t *at, uint16_t value)
{
    at[0] = (uint8_t)(value & 0xFFu);
    at[1] = (uint8_t)(value >> 8);
}

static void put_u32(uint8_t *at, uint32_t value)
{
    put_u16(at, (uint16_t)(value & 0xFFFFu));
    put_u16(at + 2, (uint16_t)(value >> 16));
}

static uint16_t get_u16(const uint8_t *at)
{
    return (uint16_t)(at[0] | (at[1] << 8));
}

static uint32_t get_u32(const uint8_t *at)
{
    return (uint32_t)get_u16(at) | ((uint32_t)get_u16(at + 2) << 16);
}

static int16_t get_i16(const uint8_t *at)
{
    uint16_t raw = get_u16(at);
    /* Two's complement without implementation-defined conversions. */
    return raw < 0x8000u ? (int16_t)raw : (int16_t)(-(int32_t)(0x10000u - raw));
}

static void put_i16(uint8_t *at, int16_t value)
{
    put_u16(at, (uint16_t)(value < 0 ? (uint16_t)(0x10000 + (int32_t)value) : (uint16_t)value));
}

static void put_six(uint8_t *at, const int16_t *values)
{
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        put_i16(at + 2 * w, values[w]);
    }
}

static void get_six(const uint8_t *at, int16_t *values)
{
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        values[w] = get_i16(at + 2 * w);
    }
}

int ixi_body_length(uint8_t type, unsigned count)
{
    switch (type) {
    case IXI_HELLO:
        return 4;
    case IXI_BEGIN:
        return 6;
    case IXI_SETPOINTS:
        return 7 + 12 * (int)count;
    case IXI_START:
        return 2;
    case IXI_STOP:
    case IXI_ESTOP:
    case IXI_HEARTBEAT:
        return 0;
    case IXI_IDENTIFY:
        return 16;
    case IXI_FEEDFORWARD:
        return 112;
    case IXI_INFO:
        return 62;
    case IXI_ACK:
        return 9;
    case IXI_NAK:
        return 10;
    case IXI_TELEMETRY:
        return 60;
    case IXI_IDENT_DATA:
        return 6 + 26 * IXI_IDENT_BATCH;
    default:
        return -1;
    }
}

static void pack_telemetry(const ixi_telemetry *t, uint8_t *body)
{
    put_u32(body, t->tick);
    put_u16(body + 4, t->run_id);
    body[6] = t->state;
    body[7] = t->error;
    put_u32(body + 8, t->executed_seq);
    put_u32(body + 12, t->next_seq);
    put_u16(body + 16, t->buffer_level);
    put_u16(body + 18, t->underruns);
    put_u16(body + 20, t->crc_errors);
    body[22] = t->saturated;
    body[23] = t->flags;
    put_six(body + 24, t->measured);
    put_six(body + 36, t->reference);
    put_six(body + 48, t->duty);
}

static void pack_identify(const ixi_identify_request *r, uint8_t *body)
{
    put_u16(body, r->run_id);
    body[2] = r->wheel;
    body[3] = r->flags;
    put_u16(body + 4, r->kp_units);
    put_u16(body + 6, r->amplitude_units);
    put_u32(body + 8, r->samples);
    put_u32(body + 12, r->seed);
}

/* FEEDFORWARD's body: four bytes, then num, den, A, B, C, D and the steady state, 4 bytes each. */
static void pack_feedforward(const ixi_feedforward_request *r, uint8_t *body)
{
    int i;
    body[0] = r->wheel;
    body[1] = r->flags;
    body[2] = r->steady_shift;
    body[3] = r->reserved;
    for (i = 0; i < 4; ++i) {
        put_u32(body + 4 + 4 * i, r->num[i]);
        put_u32(body + 20 + 4 * i, r->den[i]);
    }
    for (i = 0; i < 9; ++i) {
        put_u32(body + 36 + 4 * i, (uint32_t)r->a[i]);
    }
    for (i = 0; i < 3; ++i) {
        put_u32(body + 72 + 4 * i, (uint32_t)r->b[i]);
        put_u32(body + 84 + 4 * i, (uint32_t)r->c[i]);
        put_u32(body + 100 + 4 * i, (uint32_t)r->steady[i]);
    }
    put_u32(body + 96, (uint32_t)r->d);
}

static void pack_ident_data(const ixi_ident_data *d, uint8_t *body)
{
    int i;
    put_u16(body, d->run_id);
    put_u32(body + 2, d->first_sample);
    for (i = 0; i < IXI_IDENT_BATCH; ++i) {
        uint8_t *at = body + 6 + 26 * i;
        put_i16(at, d->noise[i]);
        put_six(at + 2, d->error[i]);
        put_six(at + 14, d->duty[i]);
    }
}

static void pack_info(const ixi_info *info, uint8_t *body)
{
    put_u32(body, info->nonce);
    put_u16(body + 4, info->protocol_version);
    put_u16(body + 6, info->capacity_setpoints);
    put_u16(body + 8, info->rate_hz);
    put_u16(body + 10, info->telemetry_divider);
    put_u16(body + 12, info->setpoint_unit_urad);
    memcpy(body + 14, info->firmware_id, IXI_FIRMWARE_ID_BYTES);
    memcpy(body + 30, info->fingerprint, IXI_FINGERPRINT_BYTES);
}

/* The body of `m` into `body`; its length (the caller has checked the type and count). */
static size_t pack_body(const ixi_message *m, uint8_t *body)
{
    unsigned i;
    switch (m->type) {
    case IXI_HELLO:
        put_u32(body, m->body.nonce);
        break;
    case IXI_BEGIN:
        put_u16(body, m->body.begin.run_id);
        put_u32(body + 2, m->body.begin.total_setpoints);
        break;
    case IXI_SETPOINTS:
        put_u16(body, m->body.setpoints.run_id);
        put_u32(body + 2, m->body.setpoints.first_seq);
        body[6] = m->body.setpoints.count;
        for (i = 0; i < m->body.setpoints.count; ++i) {
            put_six(body + 7 + 12 * i, m->body.setpoints.values[i]);
        }
        break;
    case IXI_START:
        put_u16(body, m->body.run_id);
        break;
    case IXI_INFO:
        pack_info(&m->body.info, body);
        break;
    case IXI_ACK:
        body[0] = m->body.answer.type;
        put_u16(body + 1, m->body.answer.run_id);
        put_u32(body + 3, m->body.answer.next_seq);
        put_u16(body + 7, m->body.answer.buffer_level);
        break;
    case IXI_NAK:
        body[0] = m->body.answer.type;
        body[1] = m->body.answer.code;
        put_u16(body + 2, m->body.answer.run_id);
        put_u32(body + 4, m->body.answer.next_seq);
        put_u16(body + 8, m->body.answer.buffer_level);
        break;
    case IXI_TELEMETRY:
        pack_telemetry(&m->body.telemetry, body);
        break;
    case IXI_IDENTIFY:
        pack_identify(&m->body.identify, body);
        break;
    case IXI_IDENT_DATA:
        pack_ident_data(&m->body.ident_data, body);
        break;
    case IXI_FEEDFORWARD:
        pack_feedforward(&m->body.feedforward, body);
        break;
    default: /* STOP, ESTOP, HEARTBEAT: no body */
        break;
    }
    return (size_t)ixi_body_length(m->type, m->type == IXI_SETPOINTS ? m->body.setpoints.count : 0);
}

size_t ixi_encode(const ixi_message *message, uint8_t *out, size_t capacity)
{
    uint8_t payload[IXI_MAX_PAYLOAD];
    size_t length;
    size_t encoded;
    uint16_t crc;
    int body = ixi_body_length(message->type, message->type == IXI_SETPOINTS
                                                  ? message->body.setpoints.count
                                                  : 0);
    if (body < 0 || (message->type == IXI_SETPOINTS && (message->body.setpoints.count < 1 ||
                                                        message->body.setpoints.count >
                                                            IXI_MAX_BATCH))) {
        return 0;
    }
    length = (size_t)body + 4;
    /* COBS adds one byte per 254 (one here), the delimiter one more. */
    if (capacity < length + 2) {
        return 0;
    }
    payload[0] = (uint8_t)IXI_PROTOCOL_VERSION;
    payload[1] = message->type;
    (void)pack_body(message, payload + 2);
    crc = ixi_crc16(payload, length - 2);
    put_u16(payload + length - 2, crc);
    encoded = ixi_cobs_encode(payload, length, out);
    out[encoded] = 0;
    return encoded + 1;
}

static void unpack_info(const uint8_t *body, ixi_info *info)
{
    info->nonce = get_u32(body);
    info->protocol_version = get_u16(body + 4);
    info->capacity_setpoints = get_u16(body + 6);
    info->rate_hz = get_u16(body + 8);
    info->telemetry_divider = get_u16(body + 10);
    info->setpoint_unit_urad = get_u16(body + 12);
    memcpy(info->firmware_id, body + 14, IXI_FIRMWARE_ID_BYTES);
    memcpy(info->fingerprint, body + 30, IXI_FINGERPRINT_BYTES);
}

static void unpack_telemetry(const uint8_t *body, ixi_telemetry *t)
{
    t->tick = get_u32(body);
    t->run_id = get_u16(body + 4);
    t->state = body[6];
    t->error = body[7];
    t->executed_seq = get_u32(body + 8);
    t->next_seq = get_u32(body + 12);
    t->buffer_level = get_u16(body + 16);
    t->underruns = get_u16(body + 18);
    t->crc_errors = get_u16(body + 20);
    t->saturated = body[22];
    t->flags = body[23];
    get_six(body + 24, t->measured);
    get_six(body + 36, t->reference);
    get_six(body + 48, t->duty);
}

static void unpack_identify(const uint8_t *body, ixi_identify_request *r)
{
    r->run_id = get_u16(body);
    r->wheel = body[2];
    r->flags = body[3];
    r->kp_units = get_u16(body + 4);
    r->amplitude_units = get_u16(body + 6);
    r->samples = get_u32(body + 8);
    r->seed = get_u32(body + 12);
}

/* A u32 read as the int32 of its bits, without implementation-defined conversions. */
static int32_t get_i32(const uint8_t *at)
{
    const uint32_t raw = get_u32(at);
    return raw < 0x80000000u ? (int32_t)raw : -(int32_t)(0xFFFFFFFFu - raw) - 1;
}

static void unpack_feedforward(const uint8_t *body, ixi_feedforward_request *r)
{
    int i;
    r->wheel = body[0];
    r->flags = body[1];
    r->steady_shift = body[2];
    r->reserved = body[3];
    for (i = 0; i < 4; ++i) {
        r->num[i] = get_u32(body + 4 + 4 * i);
        r->den[i] = get_u32(body + 20 + 4 * i);
    }
    for (i = 0; i < 9; ++i) {
        r->a[i] = get_i32(body + 36 + 4 * i);
    }
    for (i = 0; i < 3; ++i) {
        r->b[i] = get_i32(body + 72 + 4 * i);
        r->c[i] = get_i32(body + 84 + 4 * i);
        r->steady[i] = get_i32(body + 100 + 4 * i);
    }
    r->d = get_i32(body + 96);
}

static void unpack_ident_data(const uint8_t *body, ixi_ident_data *d)
{
    int i;
    d->run_id = get_u16(body);
    d->first_sample = get_u32(body + 2);
    for (i = 0; i < IXI_IDENT_BATCH; ++i) {
        const uint8_t *at = body + 6 + 26 * i;
        d->noise[i] = get_i16(at);
        get_six(at + 2, d->error[i]);
        get_six(at + 14, d->duty[i]);
    }
}

/* The message of a body whose length the caller has checked against its type's layout. */
static void unpack_body(uint8_t type, const uint8_t *body, ixi_message *m)
{
    unsigned i;
    switch (type) {
    case IXI_HELLO:
        m->body.nonce = get_u32(body);
        break;
    case IXI_BEGIN:
        m->body.begin.run_id = get_u16(body);
        m->body.begin.total_setpoints = get_u32(body + 2);
        break;
    case IXI_SETPOINTS:
        m->body.setpoints.run_id = get_u16(body);
        m->body.setpoints.first_seq = get_u32(body + 2);
        m->body.setpoints.count = body[6];
        for (i = 0; i < m->body.setpoints.count; ++i) {
            get_six(body + 7 + 12 * i, m->body.setpoints.values[i]);
        }
        break;
    case IXI_START:
        m->body.run_id = get_u16(body);
        break;
    case IXI_INFO:
        unpack_info(body, &m->body.info);
        break;
    case IXI_ACK:
        m->body.answer.type = body[0];
        m->body.answer.code = 0;
        m->body.answer.run_id = get_u16(body + 1);
        m->body.answer.next_seq = get_u32(body + 3);
        m->body.answer.buffer_level = get_u16(body + 7);
        break;
    case IXI_NAK:
        m->body.answer.type = body[0];
        m->body.answer.code = body[1];
        m->body.answer.run_id = get_u16(body + 2);
        m->body.answer.next_seq = get_u32(body + 4);
        m->body.answer.buffer_level = get_u16(body + 8);
        break;
    case IXI_TELEMETRY:
        unpack_telemetry(body, &m->body.telemetry);
        break;
    case IXI_IDENTIFY:
        unpack_identify(body, &m->body.identify);
        break;
    case IXI_IDENT_DATA:
        unpack_ident_data(body, &m->body.ident_data);
        break;
    case IXI_FEEDFORWARD:
        unpack_feedforward(body, &m->body.feedforward);
        break;
    default:
        break;
    }
}

static ixi_decoded refused(uint8_t error, uint8_t type)
{
    ixi_decoded result;
    result.error = error;
    result.refused_type = type;
    return result;
}

ixi_decoded ixi_decode(const uint8_t *encoded, size_t length, ixi_message *message)
{
    if (length <= IXI_MAX_ENCODED && memchr(encoded, 0, length) != NULL) {
        return refused(IXI_E_CRC, 0); /* a delimiter inside: not COBS */
    }
    return ixi_decode_delimited(encoded, length, message);
}

ixi_decoded ixi_decode_delimited(const uint8_t *encoded, size_t length, ixi_message *message)
{
    uint8_t payload[IXI_MAX_ENCODED];
    int decoded;
    size_t size;
    uint8_t version;
    uint8_t type;
    int expected;
    if (length > IXI_MAX_ENCODED) {
        return refused(IXI_E_OVERSIZE, 0);
    }
    decoded = ixi_cobs_decode_delimited(encoded, length, payload);
    if (decoded < 0) {
        return refused(IXI_E_CRC, 0); /* COBS failed: nothing of the frame can be read */
    }
    size = (size_t)decoded;
    if (size < 4) {
        return refused(IXI_E_MALFORMED, 0);
    }
    if (ixi_crc16(payload, size - 2) != get_u16(payload + size - 2)) {
        return refused(IXI_E_CRC, 0);
    }
    version = payload[0];
    type = payload[1];
    expected = ixi_body_length(type, 0);
    if (expected < 0) {
        return refused(IXI_E_MALFORMED, type);
    }
    /* HELLO's and INFO's layouts never change between versions; the others need ours. */
    if (version != IXI_PROTOCOL_VERSION && type != IXI_HELLO && type != IXI_INFO) {
        return refused(IXI_E_VERSION, type);
    }
    if (type == IXI_SETPOINTS) {
        unsigned count = size - 4 >= 7 ? payload[2 + 6] : 0;
        if (count < 1 || count > IXI_MAX_BATCH) {
            return refused(IXI_E_MALFORMED, type);
        }
        expected = ixi_body_length(type, count);
    }
    if ((size_t)expected != size - 4) {
        return refused(IXI_E_MALFORMED, type);
    }
    message->type = type;
    message->version = version;
    unpack_body(type, payload + 2, message);
    return refused(IXI_E_NONE, 0);
}
