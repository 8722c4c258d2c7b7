/*
 * The IXI-Play firmware on the MBED LPC1768: power up, then one ixi_service every 2 ms.
 *
 * Build options (-D): IXI_BOARD_TIMESTAMPING (0: feed back the encoder count, as the review's
 * loop does by default; 1: the chapter-8 estimate; both within the 2 ms budget's target,
 * docs/firmware.md),
 * IXI_BOARD_PLANT (0 integrating, 1 identified: whose feedforward).
 */
#include <string.h>

#include "../core/coefficients.h"
#include "../core/firmware.h"
#include "board.h"
#include "profile.h"

#ifndef IXI_BOARD_TIMESTAMPING
#define IXI_BOARD_TIMESTAMPING 0
#endif
#ifndef IXI_BOARD_PLANT
#define IXI_BOARD_PLANT 0
#endif
#define FIRMWARE_ID "ixi-lpc1768/1"

static ixi_firmware firmware;

static uint8_t hex_digit(char c)
{
    return (uint8_t)(c <= '9' ? c - '0' : c - 'a' + 10);
}

static void configure(ixi_config *config)
{
    static const char fingerprint[] = IXI_PROFILE_FINGERPRINT;
    int i;
    memset(config, 0, sizeof *config);
    config->capacity = IXI_QUEUE_MAX;
    config->watchdog_ticks = IXI_WATCHDOG_TICKS;
    config->timer_ticks_per_sample = BOARD_TICKS_PER_SAMPLE;
    config->wheel_min_nrad = IXI_PROFILE_WHEEL_MIN_NRAD;
    config->wheel_max_nrad = IXI_PROFILE_WHEEL_MAX_NRAD;
    config->timestamping = IXI_BOARD_TIMESTAMPING;
    config->feedforward = 1;
    config->plant = IXI_BOARD_PLANT;
    memcpy(config->firmware_id, FIRMWARE_ID, sizeof FIRMWARE_ID - 1);
    for (i = 0; i < IXI_FINGERPRINT_BYTES; ++i) {
        config->fingerprint[i] =
            (uint8_t)((hex_digit(fingerprint[2 * i]) << 4) | hex_digit(fingerprint[2 * i + 1]));
    }
}

int main(void)
{
    ixi_config config;
    ixi_hal hal;
    const int32_t counts[IXI_WHEELS] = {0, 0, 0, 0, 0, 0}; /* the home pose (board.c) */
    board_init();
    configure(&config);
    board_hal(&hal);
    if (ixi_fw_init(&firmware, &config, counts) != IXI_INIT_OK) {
        return 1; /* not reached: the configuration is fixed */
    }
    for (;;) {
        (void)board_wait_tick();
        board_sample_begin();
        ixi_service(&firmware, &hal);
        board_sample_end();
    }
}
