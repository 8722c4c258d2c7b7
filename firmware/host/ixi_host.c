/*
 * The host build (ixi_host.h): the core behind a C ABI, and a HAL over memory buffers.
 */
#include "ixi_host.h"

#include <string.h>

#include "../core/estimator.h"
#include "../core/fixed.h"
#include "../core/memory_uart.h"

void ixi_host_sizes(uint32_t *sizes)
{
    sizes[0] = (uint32_t)sizeof(ixi_firmware);
    sizes[1] = (uint32_t)sizeof(ixi_config);
    sizes[2] = (uint32_t)sizeof(ixi_encoders);
    sizes[3] = (uint32_t)sizeof(ixi_host_status);
    sizes[4] = (uint32_t)sizeof(ixi_message);
}

uint32_t ixi_host_abi_version(void)
{
    return IXI_HOST_ABI_VERSION;
}

size_t ixi_host_size(void)
{
    return sizeof(ixi_firmware);
}

int ixi_host_init(void *fw, const ixi_config *config, const int32_t *counts)
{
    return ixi_fw_init((ixi_firmware *)fw, config, counts);
}

void ixi_host_receive(void *fw, const uint8_t *data, size_t length)
{
    ixi_fw_receive((ixi_firmware *)fw, data, length);
}

void ixi_host_tick(void *fw, const ixi_encoders *encoders)
{
    ixi_fw_tick((ixi_firmware *)fw, encoders);
}

size_t ixi_host_take(void *fw, uint8_t *out, size_t capacity)
{
    return ixi_fw_tx_take((ixi_firmware *)fw, out, capacity);
}

void ixi_host_status_of(const void *instance, ixi_host_status *s)
{
    const ixi_firmware *fw = (const ixi_firmware *)instance;
    int w;
    memset(s, 0, sizeof *s);
    for (w = 0; w < IXI_WHEELS; ++w) {
        s->duty_pct[w] = fw->drive.duty_pct[w];
        s->measured_steps[w] =
            (float)fw->counts[w] + (float)fw->loop_out.offset_q26[w] * (1.0f / 67108864.0f);
        s->reference_q15[w] = fw->reference[w];
        s->last_setpoint[w] = fw->last.setpoint[w];
    }
    s->tick = fw->tick;
    s->next_seq = fw->run.next_seq;
    s->executed_seq = fw->run.executed_seq;
    s->total = fw->run.total;
    s->buffer_level = fw->queue.level;
    s->capacity = fw->queue.capacity;
    s->drive_offs = fw->drive_offs;
    s->tx_dropped = fw->tx_dropped;
    s->tx_pending = fw->tx_length;
    s->last_tick = fw->last.tick;
    s->last_executed_seq = fw->last.executed_seq;
    s->run_id = fw->run.run_id;
    s->underruns = fw->run.underruns;
    s->crc_errors = fw->crc_errors;
    s->state = fw->state;
    s->error = fw->error;
    s->saturated = fw->loop_out.saturated;
    s->drive_enabled = fw->drive.enabled;
    s->last_state = fw->last.state;
    s->last_executed = fw->last.executed;
}

/* The host's HAL: memory in, memory out. */
typedef struct host_board {
    ixi_memory_uart uart;
    const ixi_encoders *encoders;
} host_board;

static size_t board_read(void *context, uint8_t *buffer, size_t capacity)
{
    return ixi_memory_uart_read(&((host_board *)context)->uart, buffer, capacity);
}

static size_t board_write(void *context, const uint8_t *data, size_t length)
{
    return ixi_memory_uart_write(&((host_board *)context)->uart, data, length);
}

static void board_encoders(void *context, ixi_encoders *encoders)
{
    *encoders = *((host_board *)context)->encoders;
}

static void board_drive(void *context, const ixi_drive *drive)
{
    (void)context; /* the status carries the drive */
    (void)drive;
}

size_t ixi_host_service(void *fw, const uint8_t *rx, size_t rx_length,
                        const ixi_encoders *encoders, uint8_t *tx, size_t tx_capacity)
{
    host_board board;
    ixi_hal hal;
    ixi_memory_uart_start(&board.uart, rx, rx_length, tx, tx_capacity);
    board.encoders = encoders;
    hal.context = &board;
    hal.uart_read = board_read;
    hal.uart_write = board_write;
    hal.read_encoders = board_encoders;
    hal.set_drive = board_drive;
    ixi_service((ixi_firmware *)fw, &hal);
    return board.uart.tx_length;
}

size_t ixi_host_estimator_size(void)
{
    return sizeof(ixi_estimator);
}

void ixi_host_estimator_reset(void *estimator)
{
    ixi_estimator_reset((ixi_estimator *)estimator);
}

void ixi_host_estimator_events(void *estimator, int32_t from, int32_t to, uint64_t first,
                               uint64_t last)
{
    ixi_estimator_events((ixi_estimator *)estimator, from, to, first, last);
}

int32_t ixi_host_estimator_offset(const void *estimator, uint64_t now, uint32_t ticks_per_sample)
{
    return ixi_estimator_offset((const ixi_estimator *)estimator, now, ticks_per_sample);
}

int64_t ixi_host_fx_quotient(int64_t num, int64_t den, int shift)
{
    return ixi_fx_quotient(num, den, shift);
}

uint32_t ixi_host_fx_sqrt(uint64_t x)
{
    return ixi_fx_sqrt(x);
}

uint32_t ixi_host_fx_div64_32(uint64_t u, uint32_t v)
{
    return ixi_fx_div64_32(u, v);
}

int64_t ixi_host_fx_mul_shift(int64_t a, int32_t b, int s)
{
    return ixi_fx_mul_shift(a, b, s);
}

uint16_t ixi_host_crc16(const uint8_t *data, size_t length)
{
    return ixi_crc16(data, length);
}

size_t ixi_host_cobs_encode(const uint8_t *data, size_t length, uint8_t *out)
{
    return ixi_cobs_encode(data, length, out);
}

int ixi_host_cobs_decode(const uint8_t *data, size_t length, uint8_t *out)
{
    return ixi_cobs_decode(data, length, out);
}

size_t ixi_host_encode(const ixi_message *message, uint8_t *out, size_t capacity)
{
    return ixi_encode(message, out, capacity);
}

uint32_t ixi_host_decode(const uint8_t *encoded, size_t length, ixi_message *message)
{
    ixi_decoded decoded = ixi_decode(encoded, length, message);
    return (uint32_t)decoded.error | ((uint32_t)decoded.refused_type << 8);
}
