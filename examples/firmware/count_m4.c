/* Instruction count of the float step on an Armv7E-M core under qemu-arm (user mode, no C library start-up):
 * `make count` builds this twice, with CALLS=0 and CALLS=1, runs both under `qemu-arm -one-insn-per-tb
 * -d exec,nochain` and subtracts the executed-instruction counts. The state is the start of the worst step
 * found on the golden cases (a chatter cascade at chi = 0.3: 8 events in one 1 ms step, the cap), or a free
 * flight step with FREE_FLIGHT=1. */
#include "embedded_f32_step.h"

#ifndef CALLS
#define CALLS 1
#endif

static void sys_exit(int code)
{
    register int r0 __asm__("r0") = code;
    register int r7 __asm__("r7") = 1;   /* Linux EABI exit: what qemu-arm user mode understands */
    __asm__ volatile("svc 0" : : "r"(r0), "r"(r7));
    for (;;) {}
}

void _start(void);

void _start(void)
{
    embedded_f32_step_params p;
    embedded_f32_step_info info;
    const float u[2] = {0.0f, 0.0f};
#if FREE_FLIGHT
    float x[4] = {-1.0f, -1.3f, 0.5f, 0.0f};
    const float chi = 0.8f;
#else
    float x[4] = {0x1.0edf5p-1f, 0x1.0edf46p-1f, 0x1.9a98cep+1f, 0x1.998bfep+1f};
    const float chi = 0x1.333334p-2f;
#endif
    int k, events = 0;
    embedded_f32_step_params_default(&p);
    p.chi = chi;
    for (k = 0; k < CALLS; ++k) {
        embedded_f32_step(&p, x, u, 1e-3f, x, &info);
        events += info.impacts + info.separations;
    }
    sys_exit(events);
}
