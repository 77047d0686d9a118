/* Worst-case driver of a generated float step on a Cortex-M4F under qemu-arm (user mode, no C library start-up),
 * for bench/worst_case.py. Built with
 *   arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2 -nostartfiles -static
 *     -DSTEP_H='"paper_f32_step.h"' -DPREFIX=paper_f32 -DPREFIX_MACRO=PAPER_F32 worst_case_m4.c <step>.c -lm
 * It reads from standard input an int32 count n and n records (float x[NX], u[NU], h, chi) and,
 * for each, paints STACK_PAINT bytes below its stack pointer, calls the step once between the markers
 * wc_begin() and wc_end() (empty functions the instruction counter finds in qemu's -d exec log), and writes to
 * standard output int32 rc, impacts, separations, the deepest stack byte the call touched [bytes below the
 * caller's sp] and info.evaluations (with -DHAVE_EVALUATIONS, when the header's info has it; else -1). Instructions are counted outside, from the log: every instruction after wc_begin's return up to
 * the call of wc_end (the argument set-up, the step, and the store of its return code). */
#include STEP_H

#ifndef CHI_SLOTS
#define CHI_SLOTS {0}   /* the params fields set to the record's chi: every stopper's restitution (worst_case.py) */
#endif

#define GLUE_(a, b) a##b
#define GLUE(a, b) GLUE_(a, b)
#define FN(name) GLUE(PREFIX, name)
#define PM(name) GLUE(PREFIX_MACRO, name)

#define NX PM(_STEP_NX)
#define NU PM(_STEP_NU)
#define STACK_PAINT 4096
#define PAINT 0xa5a5a5a5u

static long sys3(long nr, long a, long b, long c)
{
    register long r0 __asm__("r0") = a;
    register long r1 __asm__("r1") = b;
    register long r2 __asm__("r2") = c;
    register long r7 __asm__("r7") = nr;   /* Linux EABI: what qemu-arm user mode understands */
    __asm__ volatile("svc 0" : "+r"(r0) : "r"(r1), "r"(r2), "r"(r7) : "memory");
    return r0;
}

static void sys_exit(int code)
{
    sys3(1, code, 0, 0);
    for (;;) {}
}

static int read_all(void *buf, long n)
{
    char *p = buf;
    while (n > 0) {
        const long got = sys3(3, 0, (long)p, n);
        if (got <= 0) return -1;
        p += got;
        n -= got;
    }
    return 0;
}

static void write_all(const void *buf, long n)
{
    const char *p = buf;
    while (n > 0) {
        const long put = sys3(4, 1, (long)p, n);
        if (put <= 0) sys_exit(3);
        p += put;
        n -= put;
    }
}

__attribute__((noinline)) void wc_begin(void) { __asm__ volatile(""); }
__attribute__((noinline)) void wc_end(int rc) { __asm__ volatile("" : : "r"(rc)); }

typedef struct {
    float x[NX];
#if NU > 0
    float u[NU];
#endif
    float h;
    float chi;   /* every restitution field (CHI_SLOTS); the others keep their defaults */
} record_t;

void _start(void);

__attribute__((noinline)) static void one(const record_t *r, int out[5])
{
    FN(_step_info) info;
    FN(_step_params) p;
    float xn[NX];
    volatile unsigned *sp, *lo, *q;
    int rc;
    FN(_step_params_default)(&p);
    {
        static const int slots[] = CHI_SLOTS;
        unsigned i;
        for (i = 0; i < sizeof slots / sizeof slots[0]; ++i) ((float *)&p)[slots[i]] = r->chi;
    }
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    lo = sp - STACK_PAINT / 4;
    for (q = lo; q < sp - 4; ++q) *q = PAINT;   /* registers only: nothing of this frame lies below sp */
    wc_begin();
#if NU > 0
    rc = FN(_step)(&p, r->x, r->u, r->h, xn, &info);
#else
    rc = FN(_step)(&p, r->x, r->h, xn, &info);
#endif
    wc_end(rc);
    for (q = lo; q < sp - 4 && *q == PAINT; ++q) {}
    out[0] = rc;
    out[1] = rc >= 0 ? info.impacts : 0;
    out[2] = rc >= 0 ? info.separations : 0;
    out[3] = (int)((const volatile char *)sp - (const volatile char *)q);   /* STACK_PAINT: the paint was too short */
#ifdef HAVE_EVALUATIONS
    out[4] = rc >= 0 ? info.evaluations : -1;   /* the step's own count of model evaluations */
#else
    out[4] = -1;
#endif
}

void _start(void)
{
    int n, k, out[5];
    record_t r;
    if (read_all(&n, sizeof n) != 0) sys_exit(2);
    for (k = 0; k < n; ++k) {
        if (read_all(&r, sizeof r) != 0) sys_exit(2);
        one(&r, out);
        write_all(out, sizeof out);
    }
    sys_exit(0);
}
