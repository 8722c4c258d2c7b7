/*
 * The robot's side of docs/protocol.md, one 2 ms sample at a time: frames in, answers out,
 * the states, the setpoint queue and its sequence numbers, the watchdog, the stop ramp and
 * the e-stop, telemetry, the six wheel loops (control.h) and the identification experiment
 * (identify.h).
 *
 * No clock and no UART here: a board (hal.h, service.c) feeds received bytes with
 * ixi_fw_receive, runs ixi_fw_tick every 2 ms with the encoders, applies `drive`, and sends
 * what ixi_fw_tx_take hands it. All memory is in the ixi_firmware object; nothing is
 * allocated. Python reference: studio/robot/firmware.py (Firmware.receive and Firmware.step),
 * which this follows answer for answer.
 */
#ifndef IXI_FIRMWARE_H
#define IXI_FIRMWARE_H

#include <stddef.h>
#include <stdint.h>

#include "control.h"
#include "hal.h"
#include "identify.h"
#include "protocol.h"
#include "queue.h"

#ifndef IXI_TX_BYTES
/* The answers and telemetry waiting for the UART; a frame that does not fit is dropped. */
#define IXI_TX_BYTES 2048
#endif

/* What the firmware is built with (studio.robot.firmware.FirmwareConfig). */
typedef struct ixi_config {
    uint32_t capacity;               /* the queue's length, 1 ... IXI_QUEUE_MAX */
    uint32_t watchdog_ticks;         /* samples without a valid frame before it stops itself */
    uint32_t timer_ticks_per_sample; /* the capture timer's ticks in 2 ms, >= 1 */
    int32_t wheel_min_nrad;          /* the wheels' range, nanoradians (-pi/2, pi/2) */
    int32_t wheel_max_nrad;
    uint8_t timestamping;            /* feed back the chapter-8 estimate, not the count */
    uint8_t feedforward;             /* add F(z) of the reference (the review's loop: 1) */
    uint8_t plant;                   /* enum ixi_plant: whose feedforward */
    uint8_t reserved;
    uint8_t firmware_id[IXI_FIRMWARE_ID_BYTES]; /* ASCII, NUL-padded */
    uint8_t fingerprint[IXI_FINGERPRINT_BYTES]; /* the profile's SHA-256 */
} ixi_config;

/* What one sample did (the twin's execution log; studio.robot.firmware.TickRecord). */
typedef struct ixi_tick_record {
    uint32_t tick;
    uint8_t state;    /* the state the sample ran in (after the watchdog) */
    uint8_t executed; /* 1 when a setpoint was executed */
    uint16_t run_id;
    uint32_t executed_seq;
    int16_t setpoint[IXI_WHEELS]; /* its wire values, exactly as received */
} ixi_tick_record;

typedef struct ixi_run {
    uint16_t run_id;
    uint32_t total;
    uint32_t next_seq;
    uint32_t executed_seq;
    uint16_t underruns;
    uint8_t starved;
} ixi_run;

typedef struct ixi_ramp {
    uint8_t active;
    uint8_t index;
    uint8_t then_state;
    uint8_t then_error;
    int32_t start[IXI_WHEELS]; /* r0, Q15 */
    float step[IXI_WHEELS];    /* r0 - r_(-1), Q15 */
    float blend[IXI_WHEELS];   /* the encoder count nearest the end, less the end, Q15 */
} ixi_ramp;

typedef struct ixi_firmware {
    ixi_config config;
    int32_t limit_lo_units, limit_hi_units; /* a setpoint's range, wire units */
    int32_t clip_lo_q15, clip_hi_q15;       /* the wheels' range, Q15 */
    uint32_t tick;
    uint8_t telemetry_phase;
    uint8_t state;
    uint8_t error;
    uint16_t crc_errors;
    uint32_t drive_offs; /* times the drive went off (e-stops): the twin's plant clamps */
    uint8_t restart_pending; /* BEGIN after an e-stop, the end of an experiment: restart the
                              * loops at the next sample */
    uint32_t tx_dropped; /* frames that did not fit the send buffer */
    ixi_run run;
    uint32_t last_frame_tick;
    ixi_queue queue;
    ixi_ramp ramp;
    int32_t reference[IXI_WHEELS]; /* the loop's reference, Q15 wire units */
    int32_t previous[IXI_WHEELS];  /* ... at the sample before */
    int32_t counts[IXI_WHEELS];    /* the encoders at the latest sample */
    ixi_loop loop;
    ixi_loop_output loop_out;
    ixi_identify ident; /* the experiment while IDENTIFYING */
    ixi_drive drive;
    ixi_tick_record last;
    ixi_decoder decoder;
    ixi_message scratch;
    uint8_t tx[IXI_TX_BYTES];
    uint32_t tx_head;
    uint32_t tx_length;
} ixi_firmware;

enum ixi_init_error {
    IXI_INIT_OK = 0,
    IXI_INIT_CAPACITY = -1,
    IXI_INIT_TIMER = -2,
    IXI_INIT_PLANT = -3,
    IXI_INIT_RANGE = -4
};

/* Power-up with the wheels at `counts`, holding there; 0, or an ixi_init_error. */
int ixi_fw_init(ixi_firmware *fw, const ixi_config *config, const int32_t *counts);

/* Bytes off the wire: every frame they complete is answered at once (into the send buffer). */
void ixi_fw_receive(ixi_firmware *fw, const uint8_t *data, size_t length);

/* One control sample with the encoders now; sets `fw->drive`, and every 5th queues a
 * TELEMETRY frame. */
void ixi_fw_tick(ixi_firmware *fw, const ixi_encoders *encoders);

/* The TELEMETRY message of the firmware's state now, as a sample sends it every fifth time. */
void ixi_fw_telemetry(const ixi_firmware *fw, ixi_message *message);

/* Up to `capacity` bytes to send, taken off the send buffer; returns how many. */
size_t ixi_fw_tx_take(ixi_firmware *fw, uint8_t *out, size_t capacity);

/* One 2 ms sample the way a board runs it, through its HAL (service.c): encoders, received
 * bytes, the sample, the drive, the bytes to send. */
void ixi_service(ixi_firmware *fw, const ixi_hal *hal);

#endif
