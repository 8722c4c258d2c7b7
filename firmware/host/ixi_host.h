/*
 * The host build's C ABI: the firmware core as a shared library (libixi_firmware.so) for the
 * twin and the tests, loaded with ctypes (studio/robot/cfirmware/binding.py).
 *
 * The caller owns the memory of each instance (ixi_host_size() bytes, any alignment of 8):
 * the core allocates nothing. Every struct is the core's own (firmware.h, hal.h,
 * protocol.h); ixi_host_sizes reports their sizes so that a binding can check its layouts.
 */
#ifndef IXI_HOST_H
#define IXI_HOST_H

#include <stddef.h>
#include <stdint.h>

#include "../core/firmware.h"

#define IXI_HOST_ABI_VERSION 1u

#if defined(__GNUC__)
#define IXI_EXPORT __attribute__((visibility("default")))
#else
#define IXI_EXPORT
#endif

/* What a test or the twin reads of an instance after a call. */
typedef struct ixi_host_status {
    float duty_pct[IXI_WHEELS];       /* the drive's duty now */
    float measured_steps[IXI_WHEELS]; /* what the controller saw, encoder steps */
    int32_t reference_q15[IXI_WHEELS];/* the loop's reference, 1/32768 wire unit */
    uint32_t tick;                    /* samples run */
    uint32_t next_seq;
    uint32_t executed_seq;            /* 0xFFFFFFFF before the run's first */
    uint32_t total;
    uint32_t buffer_level;
    uint32_t capacity;
    uint32_t drive_offs;              /* times the drive went off: the twin's plant clamps */
    uint32_t tx_dropped;
    uint32_t tx_pending;              /* bytes waiting to be sent */
    uint32_t last_tick;               /* the latest sample's record: */
    uint32_t last_executed_seq;
    int16_t last_setpoint[IXI_WHEELS];
    uint16_t run_id;
    uint16_t underruns;
    uint16_t crc_errors;
    uint8_t state;
    uint8_t error;
    uint8_t saturated;
    uint8_t drive_enabled;
    uint8_t last_state;
    uint8_t last_executed;            /* 1: the latest sample executed a setpoint */
} ixi_host_status;

/* sizeof of ixi_firmware, ixi_config, ixi_encoders, ixi_host_status, ixi_message, in order. */
IXI_EXPORT void ixi_host_sizes(uint32_t *sizes);
IXI_EXPORT uint32_t ixi_host_abi_version(void);
IXI_EXPORT size_t ixi_host_size(void);
IXI_EXPORT int ixi_host_init(void *fw, const ixi_config *config, const int32_t *counts);
IXI_EXPORT void ixi_host_receive(void *fw, const uint8_t *data, size_t length);
IXI_EXPORT void ixi_host_tick(void *fw, const ixi_encoders *encoders);
IXI_EXPORT size_t ixi_host_take(void *fw, uint8_t *out, size_t capacity);
IXI_EXPORT void ixi_host_status_of(const void *fw, ixi_host_status *status);

/* One sample through the HAL (ixi_service): `rx` as the bytes received since the last
 * sample, `encoders` as the encoders; writes up to `tx_capacity` sent bytes into `tx` and
 * returns how many. The board's path, for tests; the twin can use it or the calls above. */
IXI_EXPORT size_t ixi_host_service(void *fw, const uint8_t *rx, size_t rx_length,
                                   const ixi_encoders *encoders, uint8_t *tx,
                                   size_t tx_capacity);

/* The protocol layer alone. */
IXI_EXPORT uint16_t ixi_host_crc16(const uint8_t *data, size_t length);
IXI_EXPORT size_t ixi_host_cobs_encode(const uint8_t *data, size_t length, uint8_t *out);
IXI_EXPORT int ixi_host_cobs_decode(const uint8_t *data, size_t length, uint8_t *out);
IXI_EXPORT size_t ixi_host_encode(const ixi_message *message, uint8_t *out, size_t capacity);
/* Decode one encoded frame; returns error | refused_type << 8 (ixi_decoded). */
/* The time-stamping estimator of one wheel alone (core/estimator.h), for its tests. */
IXI_EXPORT size_t ixi_host_estimator_size(void);
IXI_EXPORT void ixi_host_estimator_reset(void *estimator);
IXI_EXPORT void ixi_host_estimator_events(void *estimator, int32_t from, int32_t to,
                                          uint64_t first, uint64_t last);
IXI_EXPORT int32_t ixi_host_estimator_offset(const void *estimator, uint64_t now,
                                             uint32_t ticks_per_sample);
/* Its integer arithmetic (core/fixed.h). */
IXI_EXPORT int64_t ixi_host_fx_quotient(int64_t num, int64_t den, int shift);
IXI_EXPORT uint32_t ixi_host_fx_sqrt(uint64_t x);
IXI_EXPORT uint32_t ixi_host_fx_div64_32(uint64_t u, uint32_t v);
IXI_EXPORT int64_t ixi_host_fx_mul_shift(int64_t a, int32_t b, int s);

IXI_EXPORT uint32_t ixi_host_decode(const uint8_t *encoded, size_t length, ixi_message *message);

#endif
