/*
 * The emulated Cortex-M3's start: the vector table (ARMv7-M Architecture Reference Manual,
 * B1.5.3: the initial stack pointer, then the exceptions' handlers) and the reset handler,
 * which copies .data from flash, zeroes .bss and runs main. Any fault stops the emulation
 * with exit status 3 through semihosting, so that a test sees it at once.
 */
#include <errno.h>
#include <stdint.h>

#include "semihost.h"

/* From the linker script (lm3s6965.ld). */
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;

int main(void);
void ixi_reset(void);

/* Should a libm function be linked (none is: the loops and the estimator are integer), its
 * errno would bring in newlib's 1 KB reentrancy structure (impure_data) through newlib's own
 * __errno. Nothing reads errno here: one int instead. */
static int errno_value;

int *__errno(void)
{
    return &errno_value;
}

typedef union vector {
    void (*handler)(void);
    uint32_t *stack;
} vector;

void ixi_reset(void)
{
    const uint32_t *from = &_sidata;
    uint32_t *to = &_sdata;
    while (to < &_edata) {
        *to++ = *from++;
    }
    for (to = &_sbss; to < &_ebss; ++to) {
        *to = 0;
    }
    sh_exit(main());
}

static void fault(void)
{
    sh_puts("ixi-m3: fault\n");
    sh_exit(3);
}

/* The 16 system exceptions; the LM3S6965's interrupts are not used. */
__attribute__((section(".isr_vector"), used)) static const vector vectors[16] = {
    {.stack = &_estack}, {.handler = ixi_reset}, {.handler = fault}, /* NMI */
    {.handler = fault},                                             /* HardFault */
    {.handler = fault},                                             /* MemManage */
    {.handler = fault},                                             /* BusFault */
    {.handler = fault},                                             /* UsageFault */
    {.handler = 0},     {.handler = 0}, {.handler = 0}, {.handler = 0},
    {.handler = fault}, /* SVCall */
    {.handler = fault}, /* DebugMonitor */
    {.handler = 0},     {.handler = fault}, /* PendSV */
    {.handler = fault},                     /* SysTick: the bench only reads its counter */
};
