/*
 * The IXI-Play wire protocol (docs/protocol.md), the robot's side: framing, messages, codes.
 *
 * A frame on the wire is COBS(version | type | body | crc_lo | crc_hi) 0x00, with the
 * CRC-16/CCITT-FALSE of version, type and body. This layer turns messages into frames and a
 * byte stream back into messages (or the reason a frame is refused); it knows nothing of the
 * robot's state. Python reference: studio/robot/messages.py, bodies.py and protocol.py.
 */
#ifndef IXI_PROTOCOL_H
#define IXI_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

/* Version 2: the identification experiment (IDENTIFY, IDENT_DATA, IDENTIFYING, PARAMETER),
 * and a wheel's own feedforward (FEEDFORWARD). */
#define IXI_PROTOCOL_VERSION 2u
#define IXI_RATE_HZ 500u
#define IXI_TELEMETRY_DIVIDER 5u
#define IXI_SETPOINT_UNIT_URAD 50u
#define IXI_WHEELS 6
#define IXI_MAX_BATCH 16
/* Samples an IDENT_DATA frame carries. */
#define IXI_IDENT_BATCH 5
/* The longest payload (version, type, body, CRC): a SETPOINTS frame of 16 setpoints. */
#define IXI_MAX_PAYLOAD (2 + 7 + 12 * IXI_MAX_BATCH + 2)
/* What the decoder buffers between two delimiters; a longer run is dropped as it arrives.
 * The same bound as studio.robot.protocol.MAX_ENCODED_BYTES: payload + 1 + ceil(payload/254). */
#define IXI_MAX_ENCODED (IXI_MAX_PAYLOAD + 2)
/* The longest frame this side sends (IDENT_DATA, 136 bytes of body), COBS-encoded with its
 * delimiter. */
#define IXI_MAX_TX_FRAME (6 + 26 * IXI_IDENT_BATCH + 4 + 1 + 1)
#define IXI_FIRMWARE_ID_BYTES 16
#define IXI_FINGERPRINT_BYTES 32
#define IXI_NO_SEQUENCE 0xFFFFFFFFu

/* The second byte of a frame: host to robot below 0x40, robot to host from 0x40. */
enum ixi_type {
    IXI_HELLO = 0x01,
    IXI_BEGIN = 0x02,
    IXI_SETPOINTS = 0x03,
    IXI_START = 0x04,
    IXI_STOP = 0x05,
    IXI_ESTOP = 0x06,
    IXI_HEARTBEAT = 0x07,
    IXI_IDENTIFY = 0x08,
    IXI_FEEDFORWARD = 0x09,
    IXI_INFO = 0x41,
    IXI_ACK = 0x42,
    IXI_NAK = 0x43,
    IXI_TELEMETRY = 0x44,
    IXI_IDENT_DATA = 0x45
};

/* Why a frame was refused (NAK) or what stopped a run (telemetry). */
enum ixi_error {
    IXI_E_NONE = 0,
    IXI_E_CRC = 1,
    IXI_E_MALFORMED = 2,
    IXI_E_VERSION = 3,
    IXI_E_GAP = 4,
    IXI_E_BUFFER_FULL = 5,
    IXI_E_BAD_STATE = 6,
    IXI_E_SETPOINT_RANGE = 7,
    IXI_E_WATCHDOG = 8,
    IXI_E_ESTOP = 9,
    IXI_E_RUN_ID = 10,
    /* A run longer than IXI_MAX_ENCODED without a delimiter; answered as CRC on the wire. */
    IXI_E_OVERSIZE = 11,
    /* A command's parameter outside its range (IDENTIFY, FEEDFORWARD). */
    IXI_E_PARAMETER = 12
};

enum ixi_state {
    IXI_IDLE = 0,
    IXI_LOADING = 1,
    IXI_RUNNING = 2,
    IXI_STOPPING = 3,
    IXI_HOLDING = 4,
    IXI_ESTOPPED = 5,
    IXI_IDENTIFYING = 6
};

typedef struct ixi_info {
    uint32_t nonce;
    uint16_t protocol_version;
    uint16_t capacity_setpoints;
    uint16_t rate_hz;
    uint16_t telemetry_divider;
    uint16_t setpoint_unit_urad;
    uint8_t firmware_id[IXI_FIRMWARE_ID_BYTES];
    uint8_t fingerprint[IXI_FINGERPRINT_BYTES];
} ixi_info;

typedef struct ixi_setpoints {
    uint16_t run_id;
    uint32_t first_seq;
    uint8_t count;
    int16_t values[IXI_MAX_BATCH][IXI_WHEELS];
} ixi_setpoints;

typedef struct ixi_answer {
    /* ACK and NAK share it: `code` is the NAK's error (unused by an ACK). */
    uint8_t type;
    uint8_t code;
    uint16_t run_id;
    uint32_t next_seq;
    uint16_t buffer_level;
} ixi_answer;

typedef struct ixi_telemetry {
    uint32_t tick;
    uint16_t run_id;
    uint8_t state;
    uint8_t error;
    uint32_t executed_seq;
    uint32_t next_seq;
    uint16_t buffer_level;
    uint16_t underruns;
    uint16_t crc_errors;
    uint8_t saturated;
    uint8_t flags;
    int16_t measured[IXI_WHEELS];
    int16_t reference[IXI_WHEELS];
    int16_t duty[IXI_WHEELS];
} ixi_telemetry;

/* IDENTIFY: the identification experiment's parameters (docs/protocol.md, "IDENTIFY"). */
typedef struct ixi_identify_request {
    uint16_t run_id;
    uint8_t wheel;            /* the wheel the noise is injected on, 0-5 */
    uint8_t flags;            /* 0 */
    uint16_t kp_units;        /* the proportional gain, 0.01 %/rad */
    uint16_t amplitude_units; /* the noise's amplitude A, 0.01 % of duty */
    uint32_t samples;         /* M, a multiple of 5 in [5, 2^24] */
    uint32_t seed;            /* the xorshift32 seed, non-zero */
} ixi_identify_request;

/* FEEDFORWARD: a wheel's own feedforward (docs/protocol.md, "FEEDFORWARD"): F(s) as float32
 * bits (the Python reference runs it; here only checked), and F(z) in this core's fixed point
 * (design.h), computed by the host from the same float32 values. */
#define IXI_FEEDFORWARD_NOMINAL 0x01u /* flags bit 0: the nominal feedforward again */
typedef struct ixi_feedforward_request {
    uint8_t wheel;        /* 0-5 */
    uint8_t flags;        /* IXI_FEEDFORWARD_NOMINAL, or 0 */
    uint8_t steady_shift; /* the steady state's mantissas are of 2^-steady_shift, 1-62 */
    uint8_t reserved;     /* 0 */
    uint32_t num[4];      /* F(s) = num/den, descending powers of s, float32 bits */
    uint32_t den[4];      /* den[0] != 0: third order */
    int32_t a[9];         /* A, row by row, Q30 */
    int32_t b[3];         /* mantissas of 2^-IXI_B_SHIFT */
    int32_t c[3];         /* mantissas of 2^-IXI_C_SHIFT */
    int32_t d;            /* mantissa of 2^-IXI_D_SHIFT */
    int32_t steady[3];    /* (I - A)^-1 B per Q15 unit, mantissas of 2^-steady_shift */
} ixi_feedforward_request;

/* IDENT_DATA: five samples of an experiment, each n, e of the six wheels, u of the six. */
typedef struct ixi_ident_data {
    uint16_t run_id;
    uint32_t first_sample;
    int16_t noise[IXI_IDENT_BATCH];               /* 0.01 % of duty */
    int16_t error[IXI_IDENT_BATCH][IXI_WHEELS];   /* 50 urad */
    int16_t duty[IXI_IDENT_BATCH][IXI_WHEELS];    /* 0.01 % of duty */
} ixi_ident_data;

/* Any message of the protocol: `type` says which member of `body` holds it. */
typedef struct ixi_message {
    uint8_t type;
    uint8_t version; /* the frame's version byte (decoding); encoding always sends ours */
    union {
        uint32_t nonce;                      /* HELLO */
        ixi_info info;                       /* INFO */
        struct {
            uint16_t run_id;
            uint32_t total_setpoints;
        } begin;                             /* BEGIN */
        ixi_setpoints setpoints;             /* SETPOINTS */
        uint16_t run_id;                     /* START */
        ixi_answer answer;                   /* ACK, NAK */
        ixi_telemetry telemetry;             /* TELEMETRY */
        ixi_identify_request identify;       /* IDENTIFY */
        ixi_ident_data ident_data;           /* IDENT_DATA */
        ixi_feedforward_request feedforward; /* FEEDFORWARD */
    } body;
} ixi_message;

/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, not reflected, no final XOR. */
uint16_t ixi_crc16(const uint8_t *data, size_t length);

/* COBS of `length` bytes into `out` (room for length + 1 + length / 254 bytes), no delimiter;
 * returns the bytes written. */
size_t ixi_cobs_encode(const uint8_t *data, size_t length, uint8_t *out);

/* COBS-decode `length` bytes (no delimiter) into `out` (room for `length` bytes); returns the
 * decoded length, or -1 when the input is not valid COBS. */
int ixi_cobs_decode(const uint8_t *data, size_t length, uint8_t *out);

/* ixi_cobs_decode of bytes known to hold no 0x00 (a frame the stream decoder split at its
 * delimiters): the same result without looking for one. */
int ixi_cobs_decode_delimited(const uint8_t *data, size_t length, uint8_t *out);

/* The body's length of a message of `type` (SETPOINTS: of `count` setpoints); -1 if unknown. */
int ixi_body_length(uint8_t type, unsigned count);

/* The whole frame of `message` (COBS, then the delimiter) into `out` of `capacity` bytes;
 * returns its length, or 0 when the message cannot be framed (unknown type, a SETPOINTS count
 * outside 1..16, too little room). */
size_t ixi_encode(const ixi_message *message, uint8_t *out, size_t capacity);

/* What decoding one frame gave: a message, or why it is refused. */
typedef struct ixi_decoded {
    uint8_t error;        /* IXI_E_NONE, CRC, MALFORMED, VERSION or OVERSIZE */
    uint8_t refused_type; /* the type byte of a refused frame whose CRC matched, else 0 */
} ixi_decoded;

/* Decode one encoded frame (the bytes between two delimiters) into `message`. */
ixi_decoded ixi_decode(const uint8_t *encoded, size_t length, ixi_message *message);

/* ixi_decode of a frame known to hold no 0x00 (split at its delimiters: ixi_decoder's). */
ixi_decoded ixi_decode_delimited(const uint8_t *encoded, size_t length, ixi_message *message);

/* Splits a byte stream at its 0x00 delimiters, holding at most IXI_MAX_ENCODED bytes. */
typedef struct ixi_decoder {
    uint8_t buffer[IXI_MAX_ENCODED];
    uint16_t length;
    uint8_t overflowed;
} ixi_decoder;

void ixi_decoder_reset(ixi_decoder *decoder);

/* The bytes before the next delimiter in `data[0 .. length)`, taken in bulk exactly as
 * ixi_decoder_push would take them one by one (kept, or dropped once the frame is oversize);
 * returns how many were taken: the delimiter, if any, is at that index, for
 * ixi_decoder_push. */
size_t ixi_decoder_take(ixi_decoder *decoder, const uint8_t *data, size_t length);

/* Feed one byte; returns 1 when it completes a frame (then `*decoded` and `*message` say what
 * it was: a message or a refusal, OVERSIZE for a run past the bound), else 0. */
int ixi_decoder_push(ixi_decoder *decoder, uint8_t byte, ixi_decoded *decoded,
                     ixi_message *message);

#endif
