/* Start-up code of the firmware for a Cortex-M4F on the Arm MPS2 AN386 board (qemu-system-arm -M mps2-an386):
 * the vector table, Reset_Handler (enable the FPU, copy .data, zero .bss, start SysTick at 1 kHz, run main,
 * exit with its status) and the output through semihosting (the debugger's or qemu's console: SYS_WRITE0,
 * SYS_EXIT through `bkpt 0xab`). Memory map: mps2_an386.ld.
 *
 * Semihosting needs a debugger or an emulator: on a board without one, `bkpt` stops the core (a HardFault
 * without a debug monitor). A board port replaces board_write() (a UART) and board_exit() (a reset or a halt). */
#include <stdint.h>

#include "board.h"

/* the processor clock of the MPS2 FPGA images [Hz]; SysTick counts it (CLKSOURCE = 1) */
#define CPU_HZ 25000000u

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define ADP_STOPPED_APPLICATION_EXIT 0x20026   /* SYS_EXIT reason: exit status 0 */
#define ADP_STOPPED_RUN_TIME_ERROR 0x20023     /* SYS_EXIT reason: exit status 1 */

/* the linker script's symbols */
extern uint32_t __data_load__, __data_start__, __data_end__, __bss_start__, __bss_end__, __stack_top__;

int main(void);
void Reset_Handler(void);
void Default_Handler(void);
void HardFault_Handler(void);
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));

typedef void (*vector)(void);

/* the Armv7-M core exceptions (the board's interrupts are not enabled: none needs a vector) */
__attribute__((section(".vectors"), used)) const vector vectors[16] = {
    (vector)(uintptr_t)&__stack_top__,   /* initial main stack pointer */
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0, 0, 0, 0,                          /* reserved */
    SVC_Handler,
    DebugMon_Handler,
    0,                                   /* reserved */
    PendSV_Handler,
    SysTick_Handler,
};

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void board_write(const char *text)
{
    semihost(SYS_WRITE0, text);
}

void board_exit(int status)
{
    /* 32-bit SYS_EXIT takes the reason itself (no parameter block): qemu exits 0 or 1 */
    semihost(SYS_EXIT, (const void *)(uintptr_t)(status == 0 ? ADP_STOPPED_APPLICATION_EXIT
                                                            : ADP_STOPPED_RUN_TIME_ERROR));
    for (;;) {}
}

void Reset_Handler(void)
{
    uint32_t *src, *dst;
    /* CP10 and CP11 (the FPU) full access, before any floating-point instruction (main is compiled with
     * -mfloat-abi=hard); the barriers make the new access rights apply to the next instruction */
    SCB_CPACR |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" : : : "memory");
    for (src = &__data_load__, dst = &__data_start__; dst < &__data_end__;) *dst++ = *src++;
    for (dst = &__bss_start__; dst < &__bss_end__;) *dst++ = 0u;
    /* SysTick: every CPU_HZ / 1000 processor cycles, an interrupt (SysTick_Handler) */
    SYST_RVR = CPU_HZ / 1000u - 1u;
    SYST_CVR = 0u;
    SYST_CSR = 7u;   /* ENABLE | TICKINT | CLKSOURCE (processor clock) */
    board_exit(main());
}

void HardFault_Handler(void)
{
    board_write("fault: HardFault\n");
    board_exit(1);
}

void Default_Handler(void)
{
    board_write("fault: an unexpected exception\n");
    board_exit(1);
}
