/*
 * The MBED LPC1768 board (board.h): clock, UART0, PWM1, the encoders, the 2 ms tick, and the
 * firmware core's HAL over them. Registers: lpc17xx.h (UM10360, chapters cited there).
 *
 * Interrupt priorities: UART0 0 (its FIFO holds 16 bytes, 174 us of the line), Timer 2 and
 * the GPIO edges 1 (the same, so that the tick's snapshot of the encoders never interleaves
 * with an edge). The sample itself runs in thread mode (main.c), preempted by all three.
 */
#include "board.h"

#include <errno.h>
#include <string.h>

#include "lpc17xx.h"

volatile board_stats ixi_board_stats;

/* Should a libm function be linked (none is: the loops and the estimator are integer), its
 * errno would bring in newlib's 1 KB reentrancy structure (impure_data) through newlib's own
 * __errno. Nothing reads errno here: one int instead. */
static int errno_value;

int *__errno(void)
{
    return &errno_value;
}

/* --- interrupts on and off (PRIMASK), for the rings' producers in thread mode ---------------- */

static void irq_off(void)
{
    __asm__ volatile("cpsid i" ::: "memory");
}

static void irq_on(void)
{
    __asm__ volatile("cpsie i" ::: "memory");
}

/* --- clock: 96 MHz from the 12 MHz crystal (UM10360 4.5.13, the PLL0 setup sequence) ------- */

static void pll0_feed(void)
{
    SC_PLL0FEED = 0xAAu;
    SC_PLL0FEED = 0x55u;
}

static void clock_init(void)
{
    /* Flash accesses take 5 CPU clocks, enough up to 100 MHz (5.4; the MBED SDK sets 4). */
    SC_FLASHCFG = (SC_FLASHCFG & 0x0FFFu) | (4u << 12);
    if (SC_PLL0STAT & PLL0STAT_PLLC) { /* 1. disconnect PLL0, 2. disable it */
        SC_PLL0CON = 1u;
        pll0_feed();
    }
    SC_PLL0CON = 0u;
    pll0_feed();
    SC_SCS = SCS_OSCEN; /* the main oscillator, range 1-20 MHz (3.7.1) */
    while (!(SC_SCS & SCS_OSCSTAT)) {
    }
    /* The peripheral clocks before PLL0 connects (LPC1768 errata, PCLKSELx): UART0 and PWM1
     * at CCLK, Timer 2 at CCLK / 4. */
    SC_PCLKSEL0 = (PCLK_CCLK << PCLKSEL0_UART0_SHIFT) | (PCLK_CCLK << PCLKSEL0_PWM1_SHIFT);
    SC_PCLKSEL1 = PCLK_CCLK_DIV4 << PCLKSEL1_TIMER2_SHIFT;
    SC_CLKSRCSEL = 1u; /* 4. PLL0 from the main oscillator */
    SC_PLL0CFG = (0u << 16) | (12u - 1u); /* 5. N = 1, M = 12: FCCO = 2 M 12 MHz / N = 288 MHz */
    pll0_feed();
    SC_PLL0CON = 1u; /* 6. enable */
    pll0_feed();
    SC_CCLKCFG = 3u - 1u; /* 7. CCLK = FCCO / 3 = 96 MHz */
    while (!(SC_PLL0STAT & PLL0STAT_PLOCK)) { /* 8. lock */
    }
    SC_PLL0CON = 3u; /* 9. connect */
    pll0_feed();
    while ((SC_PLL0STAT & (PLL0STAT_PLLE | PLL0STAT_PLLC)) != (PLL0STAT_PLLE | PLL0STAT_PLLC)) {
    }
    SC_PCONP |= PCONP_PCUART0 | PCONP_PCPWM1 | PCONP_PCGPIO | PCONP_PCTIM2;
    /* The cycle counter, for the sample's cycles (ARMv7-M C1.8). */
    DEMCR |= 1u << 24;
    DWT_CYCCNT = 0u;
    DWT_CTRL |= 1u;
}

/* --- UART0: interrupt driven, a ring each way --------------------------------------------- */

static volatile uint8_t rx_ring[BOARD_UART_RX_BYTES];
static volatile uint32_t rx_head, rx_tail; /* the ISR writes head, the sample reads tail */
static volatile uint8_t tx_ring[BOARD_UART_TX_BYTES];
static volatile uint32_t tx_head, tx_tail; /* the sample writes head, the ISR reads tail */
static volatile uint8_t tx_busy;           /* the transmitter has bytes in flight */

static void uart_init(void)
{
    PINSEL0 = (PINSEL0 & ~(0xFu << 4)) | (1u << 4) | (1u << 6); /* P0.2 TXD0, P0.3 RXD0 */
    U0LCR = 0x83u; /* 8 bits, no parity, 1 stop bit; DLAB = 1 */
    U0DLL = BOARD_UART_DL & 0xFFu;
    U0DLM = BOARD_UART_DL >> 8;
    U0FDR = (BOARD_UART_MULVAL << 4) | BOARD_UART_DIVADDVAL;
    U0LCR = 0x03u;                /* DLAB = 0 */
    U0FCR = 0x07u | (2u << 6);    /* FIFOs on and reset; receive interrupt at 8 bytes */
    U0TER = 1u << 7;
    U0IER = 0x07u;                /* received data (and time-out), THR empty, line status */
    NVIC_IPR(IRQ_UART0) = 0u << 3;
    NVIC_ISER0 = 1u << IRQ_UART0;
}

/* Refill the transmit FIFO (16 bytes) from the ring; the caller holds off the UART ISR. */
static void tx_fill(void)
{
    int room = 16;
    while (room-- > 0 && tx_tail != tx_head) {
        U0THR = tx_ring[tx_tail];
        tx_tail = (tx_tail + 1u) % BOARD_UART_TX_BYTES;
    }
    tx_busy = (uint8_t)(tx_tail != tx_head || !(U0LSR & LSR_THRE));
}

void UART0_IRQHandler(void)
{
    uint32_t iir;
    while (!((iir = U0IIR) & IIR_PENDING_NONE)) {
        switch (IIR_ID(iir)) {
        case IIR_RLS:
            (void)U0LSR; /* overrun, parity, framing or break: reading clears it */
            break;
        case IIR_RDA:
        case IIR_CTI:
            while (U0LSR & LSR_RDR) {
                const uint8_t byte = (uint8_t)U0RBR;
                const uint32_t next = (rx_head + 1u) % BOARD_UART_RX_BYTES;
                if (next == rx_tail) {
                    ++ixi_board_stats.rx_dropped; /* the protocol's CRC catches the gap */
                } else {
                    rx_ring[rx_head] = byte;
                    rx_head = next;
                }
            }
            break;
        case IIR_THRE:
            tx_fill();
            break;
        default:
            break;
        }
    }
}

static size_t hal_uart_read(void *context, uint8_t *buffer, size_t capacity)
{
    size_t n = 0;
    (void)context;
    while (n < capacity && rx_tail != rx_head) {
        buffer[n++] = rx_ring[rx_tail];
        rx_tail = (rx_tail + 1u) % BOARD_UART_RX_BYTES;
    }
    return n;
}

static size_t hal_uart_write(void *context, const uint8_t *data, size_t length)
{
    size_t n = 0;
    (void)context;
    while (n < length) {
        const uint32_t next = (tx_head + 1u) % BOARD_UART_TX_BYTES;
        if (next == tx_tail) {
            break; /* full: the core keeps the rest for the next sample */
        }
        tx_ring[tx_head] = data[n++];
        tx_head = next;
    }
    irq_off();
    if (!tx_busy) {
        tx_fill(); /* the transmitter was idle: start it; its THRE interrupt goes on */
    }
    irq_on();
    return n;
}

/* --- PWM1: six single-edge outputs at 20 kHz -------------------------------------------------- */

static volatile uint32_t *const pwm_match[IXI_WHEELS] = {&PWM1MR1, &PWM1MR2, &PWM1MR3,
                                                          &PWM1MR4, &PWM1MR5, &PWM1MR6};

#define ENABLE_PIN (1u << 25) /* P0.25, MBED p17 */
#define BUSY_PIN (1u << 26)   /* P0.26, MBED p18 */
#define LED1 (1u << 18)       /* P1.18 */
#define LED4 (1u << 23)       /* P1.23 */

static void pwm_init(void)
{
    int w;
    PINSEL4 = (PINSEL4 & ~0xFFFu) | 0x555u; /* P2.0-P2.5: PWM1.1-PWM1.6 */
    PWM1TCR = 1u << 1;                      /* reset */
    PWM1PR = 0u;
    PWM1MR0 = BOARD_PWM_PERIOD - 1u; /* the period: TC counts 0 ... MR0 */
    for (w = 0; w < IXI_WHEELS; ++w) {
        *pwm_match[w] = BOARD_PWM_PERIOD / 2u; /* 50 %: no drive */
    }
    PWM1MCR = 1u << 1;             /* reset on MR0 */
    PWM1PCR = 0x3Fu << 9;          /* PWMENA1-6, single edge */
    PWM1LER = 0x7Fu;
    PWM1TCR = (1u << 0) | (1u << 3); /* counter and PWM on */
    FIO0DIR |= ENABLE_PIN | BUSY_PIN;
    FIO0SET = ENABLE_PIN;
    FIO0CLR = BUSY_PIN;
    FIO1DIR |= LED1 | LED4;
    FIO1CLR = LED1 | LED4;
}

static void hal_set_drive(void *context, const ixi_drive *drive)
{
    int w;
    (void)context;
    for (w = 0; w < IXI_WHEELS; ++w) {
        uint32_t match = BOARD_PWM_PERIOD / 2u;
        if (drive->enabled) {
            const float high = (50.0f + drive->duty_pct[w]) * ((float)BOARD_PWM_PERIOD / 100.0f);
            match = high <= 0.0f ? 0u
                    : high >= (float)BOARD_PWM_PERIOD ? BOARD_PWM_PERIOD
                                                       : (uint32_t)(high + 0.5f);
        }
        *pwm_match[w] = match;
    }
    PWM1LER = 0x7Eu; /* MR1-MR6 at the next period: no output glitches */
    if (drive->enabled) {
        FIO0SET = ENABLE_PIN;
    } else {
        FIO0CLR = ENABLE_PIN; /* the drivers off: the piezos clamp */
    }
}

/* --- the encoders: quadrature on GPIO port 0, edges timed by Timer 2 ------------------------ */

/* Channel A and B of each wheel, P0 bit numbers (MBED pins p5/p6, p7/p8, p9/p10, p11/p12,
 * p13/p14, p15/p16). The MBED brings out only four of the LPC1768's timer capture inputs
 * (CAP2.0, CAP2.1, CAP3.0, CAP3.1), too few for twelve channels, so every channel is a GPIO
 * interrupt on both edges (UM10360 9.5.6) and the handler reads Timer 2's counter on entry:
 * the same 24 MHz time base as a capture, late by the interrupt's entry (12 cycles + the
 * handler's prologue, about 0.25 us = 6 timer ticks, the same for every edge). */
static const uint8_t pin_a[IXI_WHEELS] = {9, 7, 0, 18, 15, 23};
static const uint8_t pin_b[IXI_WHEELS] = {8, 6, 1, 17, 16, 24};

/* Gray code steps: index (old << 2) | new of the state (A << 1) | B; 2 marks an impossible
 * transition (both channels changed between two interrupts: an edge was missed). */
static const int8_t quadrature[16] = {0, 1, -1, 2, -1, 0, 2, 1, 1, 2, 0, -1, 2, -1, 1, 0};

typedef struct encoder {
    int32_t count;
    uint32_t first, last; /* Timer 2 at the first and the last edge since the last sample */
    uint8_t state;
    uint8_t moved;
} encoder;

static volatile encoder encoders[IXI_WHEELS];
static uint32_t encoder_pins;
static ixi_encoders sample_encoders; /* the tick's snapshot, for read_encoders */
static volatile uint8_t tick_pending;
static volatile uint8_t tick_missed;
static uint8_t led_on;

static uint8_t state_of(uint32_t pins, int w)
{
    return (uint8_t)((((pins >> pin_a[w]) & 1u) << 1) | ((pins >> pin_b[w]) & 1u));
}

static void encoders_init(void)
{
    const uint32_t pins = FIO0PIN;
    int w;
    encoder_pins = 0u;
    for (w = 0; w < IXI_WHEELS; ++w) {
        encoder_pins |= (1u << pin_a[w]) | (1u << pin_b[w]);
        encoders[w].count = 0; /* the wheels' zero: the robot powers up at its home pose */
        encoders[w].state = state_of(pins, w);
        encoders[w].moved = 0u;
    }
    /* GPIO (PINSEL 00; two bits a pin: P0.n at 2n of PINSEL0, P0.(16 + n) at 2n of PINSEL1)
     * with pull-ups (PINMODE 00, the reset state): P0.0, P0.1, P0.6-P0.9, P0.15 and P0.16-
     * P0.18, P0.23, P0.24, and the enable and busy outputs P0.25, P0.26. */
    PINSEL0 &= ~((3u << 0) | (3u << 2) | (0xFFu << 12) | (3u << 30));
    PINSEL1 &= ~((0x3Fu << 0) | (0xFu << 14) | (0xFu << 18));
    FIO0DIR &= ~encoder_pins;
    IO0INTCLR = encoder_pins;
    IO0INTENR = encoder_pins;
    IO0INTENF = encoder_pins;
    NVIC_IPR(IRQ_EINT3) = 1u << 3;
    NVIC_ISER0 = 1u << IRQ_EINT3;
}

void EINT3_IRQHandler(void)
{
    const uint32_t now = T2TC;
    const uint32_t changed = (IO0INTSTATR | IO0INTSTATF) & encoder_pins;
    uint32_t pins;
    int w;
    IO0INTCLR = changed;
    pins = FIO0PIN;
    for (w = 0; w < IXI_WHEELS; ++w) {
        volatile encoder *e = &encoders[w];
        const uint8_t state = state_of(pins, w);
        const int8_t step = quadrature[(e->state << 2) | state];
        if (state == e->state) {
            continue;
        }
        e->state = state;
        if (step == 2) {
            ++ixi_board_stats.encoder_errors;
            continue;
        }
        e->count += step;
        if (!e->moved) {
            e->first = now;
            e->moved = 1u;
        }
        e->last = now;
    }
}

/* --- the 2 ms tick: Timer 2's match 0, 48,000 ticks apart, the timer running free --------- */

static void tick_init(void)
{
    T2TCR = 1u << 1; /* reset */
    T2PR = 0u;       /* 24 MHz */
    T2MCR = 1u;      /* interrupt on MR0, no reset: the timer is the capture time base */
    T2MR0 = BOARD_TICKS_PER_SAMPLE;
    T2TCR = 1u;
    NVIC_IPR(IRQ_TIMER2) = 1u << 3;
    NVIC_ISER0 = 1u << IRQ_TIMER2;
}

void TIMER2_IRQHandler(void)
{
    const uint32_t now = T2MR0; /* the sample's instant, exactly */
    int w;
    T2IR = 1u;
    T2MR0 = now + BOARD_TICKS_PER_SAMPLE;
    /* The encoders at this instant. An edge the GPIO handler timed after it (it ran between
     * the match and this handler) is taken as at the instant: its count is already in. */
    for (w = 0; w < IXI_WHEELS; ++w) {
        volatile encoder *e = &encoders[w];
        sample_encoders.count[w] = e->count;
        if (e->moved) {
            const uint32_t first = e->first, last = e->last;
            sample_encoders.first_edge[w] = (int32_t)(first - now) > 0 ? now : first;
            sample_encoders.last_edge[w] = (int32_t)(last - now) > 0 ? now : last;
            e->moved = 0u;
        } else {
            sample_encoders.first_edge[w] = now;
            sample_encoders.last_edge[w] = now;
        }
    }
    sample_encoders.now = now;
    if (tick_pending) {
        tick_missed = 1u;
        ++ixi_board_stats.overruns;
    }
    tick_pending = 1u;
}

static void hal_read_encoders(void *context, ixi_encoders *out)
{
    (void)context;
    irq_off(); /* the snapshot is read with the tick held off */
    *out = sample_encoders;
    irq_on();
}

/* --- the board --------------------------------------------------------------------------- */

void board_init(void)
{
    clock_init();
    uart_init();
    pwm_init();
    encoders_init();
    tick_init();
    irq_on();
}

void board_hal(ixi_hal *hal)
{
    memset(hal, 0, sizeof *hal);
    hal->uart_read = hal_uart_read;
    hal->uart_write = hal_uart_write;
    hal->read_encoders = hal_read_encoders;
    hal->set_drive = hal_set_drive;
}

int board_wait_tick(void)
{
    int missed;
    /* WFI with interrupts masked: a tick that arrives between the test and the WFI still
     * wakes it (ARMv7-M B1.5.19), and is taken once they are unmasked. */
    for (;;) {
        irq_off();
        if (tick_pending) {
            break;
        }
        __asm__ volatile("wfi");
        irq_on();
    }
    tick_pending = 0u;
    missed = tick_missed;
    tick_missed = 0u;
    irq_on();
    if (missed) {
        FIO1SET = LED4;
    }
    return missed;
}

void board_sample_begin(void)
{
    FIO0SET = BUSY_PIN;
    ixi_board_stats.last_cycles = DWT_CYCCNT;
}

void board_sample_end(void)
{
    const uint32_t cycles = DWT_CYCCNT - ixi_board_stats.last_cycles;
    FIO0CLR = BUSY_PIN;
    ixi_board_stats.last_cycles = cycles;
    if (cycles > ixi_board_stats.worst_cycles) {
        ixi_board_stats.worst_cycles = cycles;
    }
    if (++ixi_board_stats.samples % 500u == 0u) {
        led_on = (uint8_t)!led_on; /* LED1 blinks: 1 s on, 1 s off */
        if (led_on) {
            FIO1SET = LED1;
        } else {
            FIO1CLR = LED1;
        }
    }
}
