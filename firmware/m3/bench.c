/*
 * The worst sample of the 2 ms budget, measured on the emulated Cortex-M3 (bench.h).
 *
 * The firmware is RUNNING with feedforward and (but in the first case) time stamping, the
 * costliest loop, the six wheels moving; at the measured sample a full SETPOINTS frame (16 setpoints, 205 bytes on
 * the wire) arrives, every wheel crosses encoder edges, and the sample sends telemetry. Each
 * case runs ten warm-up samples, keeps a copy of the firmware, and then times ixi_service and,
 * from the copy, each part of it alone.
 *
 * Time is SysTick's count in QEMU's virtual time. Under -icount shift=0 QEMU advances virtual
 * time by 1 ns per instruction executed, so a count is a fixed number of instructions; the
 * calibration (a loop of a known number of instructions) says how many, and the empty
 * measurement its overhead. The LM3S6965's RCC (0x400FE060) sets the SysTick clock: SYSDIV
 * 0 is QEMU's 5 ns (its model divides a 200 MHz input), 5 instructions a count.
 */
#include "bench.h"

#include <string.h>

#include "../core/firmware.h"
#include "../core/memory_uart.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u) /* ARMv7-M ARM B3.3: SysTick */
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define LM3S_RCC (*(volatile uint32_t *)0x400FE060u) /* LM3S6965 data sheet 6.4: RCC */
#define SYSDIV_MASK (0xFu << 23)

#define TICKS_PER_SAMPLE 48000u
#define WARMUP 10 /* samples before the measured one, a multiple of 5: it sends telemetry */
#define BATCH IXI_MAX_BATCH

typedef struct bench_case {
    const char *name;
    int warm_steps;   /* encoder steps a sample, every wheel, during the warm-up */
    int steps;        /* ... at the measured sample (negative: the wheels reverse) */
    int timestamping; /* the loops feed back the estimate (1) or the count (0) */
} bench_case;

static const bench_case cases[] = {
    {"count", 1, 1, 0},          /* one edge a sample, the count fed back: no estimator */
    {"still", 0, 0, 1},          /* time stamping, no edge: the estimator only extrapolates */
    {"steady", 1, 1, 1},         /* one edge a sample (2.5 rad/s): a fit of five events */
    {"reversal", 1, -1, 1},      /* the fit through the turn rejected, refitted */
    {"fast", 5, 5, 1},           /* five edges a sample (12.5 rad/s): five events recorded */
    {"fast-reversal", 5, -5, 1}, /* a turn at speed: the longest path the inputs reach */
};
#define CASES (sizeof cases / sizeof cases[0])

static ixi_firmware fw, snapshot, after;
static uint8_t frame[IXI_MAX_ENCODED + 1];
static size_t frame_length;
static uint8_t sent[IXI_TX_BYTES + 256];

/* The bench's board: one frame waiting in the UART, the encoders, a sink for what is sent. */
typedef struct bench_board {
    ixi_memory_uart uart; /* into `sent` */
    ixi_encoders encoders;
} bench_board;

static size_t board_read(void *context, uint8_t *buffer, size_t capacity)
{
    return ixi_memory_uart_read(&((bench_board *)context)->uart, buffer, capacity);
}

static size_t board_write(void *context, const uint8_t *data, size_t length)
{
    return ixi_memory_uart_write(&((bench_board *)context)->uart, data, length);
}

static void board_encoders(void *context, ixi_encoders *encoders)
{
    *encoders = ((bench_board *)context)->encoders;
}

static void board_drive(void *context, const ixi_drive *drive)
{
    (void)context;
    (void)drive;
}

static void timer_start(void)
{
    LM3S_RCC = LM3S_RCC & ~SYSDIV_MASK;
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0u;
    SYST_CSR = 5u; /* enabled, the processor clock, no interrupt */
}

static uint32_t timer_now(void)
{
    return SYST_CVR;
}

static uint32_t timer_since(uint32_t start)
{
    return (start - SYST_CVR) & 0x00FFFFFFu; /* it counts down */
}

static void spin(uint32_t n)
{
    /* Two instructions an iteration. */
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}

__attribute__((noinline)) void ixi_bench_mark(void)
{
    __asm__ volatile("nop" ::: "memory");
}

static void receive(const ixi_message *m)
{
    uint8_t bytes[IXI_MAX_ENCODED + 1];
    size_t n = ixi_encode(m, bytes, sizeof bytes);
    ixi_fw_receive(&fw, bytes, n);
}

static int16_t setpoint_of(uint32_t seq, int w, int steps)
{
    /* The wheels' path in wire units, within the +-pi/2 range. */
    int32_t v = (int32_t)seq * steps * IXI_UNITS_PER_STEP + 40 * w - 100;
    v = v > 31000 ? 31000 : (v < -31000 ? -31000 : v);
    return (int16_t)v;
}

static void setpoints_message(ixi_message *m, uint32_t first, int steps)
{
    int i, w;
    m->type = IXI_SETPOINTS;
    m->version = (uint8_t)IXI_PROTOCOL_VERSION;
    m->body.setpoints.run_id = 1;
    m->body.setpoints.first_seq = first;
    m->body.setpoints.count = BATCH;
    for (i = 0; i < BATCH; ++i) {
        for (w = 0; w < IXI_WHEELS; ++w) {
            m->body.setpoints.values[i][w] = setpoint_of(first + (uint32_t)i, w, steps);
        }
    }
}

/* The encoders after sample k with the wheels moving `steps` a sample from `counts`. */
static void encoders_at(ixi_encoders *e, int32_t *counts, uint32_t k, int steps)
{
    const uint32_t now = k * TICKS_PER_SAMPLE;
    const uint32_t n = (uint32_t)(steps < 0 ? -steps : steps);
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        const uint32_t start = now - TICKS_PER_SAMPLE + 211u * (uint32_t)w;
        counts[w] += steps;
        e->count[w] = counts[w];
        e->first_edge[w] = n ? start + TICKS_PER_SAMPLE / (2 * n) : now;
        e->last_edge[w] = n ? start + TICKS_PER_SAMPLE - TICKS_PER_SAMPLE / (2 * n) : now;
    }
    e->now = now;
}

static ixi_config bench_config(int timestamping)
{
    ixi_config c;
    memset(&c, 0, sizeof c);
    c.capacity = 512;
    c.watchdog_ticks = 50;
    c.timer_ticks_per_sample = TICKS_PER_SAMPLE;
    c.wheel_min_nrad = -1570796327;
    c.wheel_max_nrad = 1570796327;
    c.timestamping = (uint8_t)timestamping;
    c.feedforward = 1;
    c.plant = IXI_PLANT_MODEL_INTEGRATING;
    memcpy(c.firmware_id, "ixi-m3/1", 8);
    return c;
}

/* Power-up, HELLO, BEGIN, two frames, START, the warm-up; then the measured sample's frame
 * and encoders are in `board`. */
static void prepare(const bench_case *c, bench_board *board, int32_t *counts)
{
    ixi_config config = bench_config(c->timestamping);
    ixi_message m;
    uint32_t k;
    int w;
    for (w = 0; w < IXI_WHEELS; ++w) {
        counts[w] = -1;
    }
    (void)ixi_fw_init(&fw, &config, counts);
    m.type = IXI_HELLO;
    m.version = (uint8_t)IXI_PROTOCOL_VERSION;
    m.body.nonce = 0x1234u;
    receive(&m);
    m.type = IXI_BEGIN;
    m.body.begin.run_id = 1;
    m.body.begin.total_setpoints = 1000;
    receive(&m);
    setpoints_message(&m, 0, c->warm_steps);
    receive(&m);
    setpoints_message(&m, BATCH, c->warm_steps);
    receive(&m);
    m.type = IXI_START;
    m.body.run_id = 1;
    receive(&m);
    for (k = 0; k < WARMUP; ++k) {
        ixi_encoders e;
        encoders_at(&e, counts, k, k == 0 ? 0 : c->warm_steps);
        ixi_fw_tick(&fw, &e);
        (void)ixi_fw_tx_take(&fw, sent, sizeof sent);
    }
    setpoints_message(&m, fw.run.next_seq, c->warm_steps);
    frame_length = ixi_encode(&m, frame, sizeof frame);
    ixi_memory_uart_start(&board->uart, frame, frame_length, sent, sizeof sent);
    encoders_at(&board->encoders, counts, WARMUP, c->steps);
}

static ixi_hal hal_of(bench_board *board)
{
    ixi_hal hal;
    hal.context = board;
    hal.uart_read = board_read;
    hal.uart_write = board_write;
    hal.read_encoders = board_encoders;
    hal.set_drive = board_drive;
    return hal;
}

static void report(const char *name, const char *phase, uint32_t counts)
{
    char line[96];
    char *at = sh_append(line, "bench ");
    at = sh_append(at, name);
    at = sh_append(at, " ");
    at = sh_append(at, phase);
    at = sh_append(at, " ");
    at = sh_append_u32(at, counts);
    (void)sh_append(at, "\n");
    sh_puts(line);
}

/* The estimator alone, as wheel_step runs it for each wheel (when time stamping is on). */
static void estimators(ixi_loop *loop, const ixi_encoders *e)
{
    int w;
    for (w = 0; w < IXI_WHEELS && loop->timestamping; ++w) {
        ixi_wheel *wheel = &loop->wheels[w];
        if (e->count[w] != wheel->count) {
            ixi_estimator_events(&wheel->estimator, wheel->count, e->count[w],
                                 loop->now - (uint32_t)(loop->now32 - e->first_edge[w]),
                                 loop->now - (uint32_t)(loop->now32 - e->last_edge[w]));
        }
        (void)ixi_estimator_offset(&wheel->estimator, loop->now, loop->ticks_per_sample);
        wheel->count = e->count[w];
    }
}

/* Time one part: the marks around it delimit it in a trace, the timer inside them. */
#define PART(name, phase, statement)                                                          \
    do {                                                                                       \
        uint32_t t_;                                                                           \
        ixi_bench_mark();                                                                      \
        t_ = timer_now();                                                                      \
        statement;                                                                             \
        t_ = timer_since(t_);                                                                  \
        ixi_bench_mark();                                                                      \
        report(name, phase, t_);                                                               \
    } while (0)

/* One case: the whole sample, then each part of it alone from the copy. */
static void measure(const bench_case *c)
{
    bench_board board;
    ixi_hal hal = hal_of(&board);
    ixi_loop loop;
    ixi_loop_output out;
    ixi_message m, decoded;
    uint8_t bytes[IXI_MAX_TX_FRAME];
    int32_t counts[IXI_WHEELS];
    prepare(c, &board, counts);
    snapshot = fw;
    PART(c->name, "service", ixi_service(&fw, &hal));
    after = fw;
    if (after.last.executed != 1 || after.state != IXI_RUNNING || board.uart.tx_length == 0) {
        report(c->name, "not-the-intended-sample", after.state);
    }
    fw = snapshot;
    PART(c->name, "receive", ixi_fw_receive(&fw, frame, frame_length));
    PART(c->name, "decode", (void)ixi_decode_delimited(frame, frame_length - 1, &decoded));
    PART(c->name, "tick", ixi_fw_tick(&fw, &board.encoders));
    loop = snapshot.loop;
    ixi_loop_clock(&loop, board.encoders.now);
    PART(c->name, "loops",
         ixi_loop_step(&loop, &board.encoders, after.reference, snapshot.reference, &out));
    loop = snapshot.loop;
    ixi_loop_clock(&loop, board.encoders.now);
    PART(c->name, "estimator", estimators(&loop, &board.encoders));
    ixi_fw_telemetry(&after, &m);
    PART(c->name, "telemetry-encode", (void)ixi_encode(&m, bytes, sizeof bytes));
}

int ixi_bench(void)
{
    uint32_t t, overhead, base, twice;
    unsigned i;
    timer_start();
    t = timer_now();
    overhead = timer_since(t);
    t = timer_now();
    spin(10000u);
    base = timer_since(t);
    t = timer_now();
    spin(20000u);
    twice = timer_since(t);
    report("calibration", "overhead", overhead);
    report("calibration", "spin-20000", twice - base); /* 20,000 instructions */
    for (i = 0; i < CASES; ++i) {
        measure(&cases[i]);
    }
    return 0;
}

int ixi_bench_profile(const char *name)
{
    unsigned i = 0;
    while (i < CASES && strcmp(cases[i].name, name) != 0) {
        ++i;
    }
    if (i == CASES) {
        sh_puts("profile: no such case\n");
        return 2;
    }
    timer_start();
    measure(&cases[i]);
    return 0;
}
