/* A 1 kHz control loop that uses the generated float step for state prediction (scene embedded).
 *
 * Every tick: correct the predicted state with the measured joint angles (a fixed-gain observer), compute the
 * hip and knee torques, then predict the state one period ahead with embedded_f32_step (through any knee
 * impact in the period). A plant -- the same step at 0.1 ms, ten calls per tick -- stands in for the leg and
 * its angles for the encoders, so that the run is the same everywhere:
 *   make host   on this machine, 2000 ticks in a plain loop;
 *   make qemu   on a Cortex-M4F (the MPS2 AN386 board under qemu-system-arm): start-up code and vector table
 *               in startup.c, SysTick at 1 kHz drives the ticks, the results go out through semihosting.
 * Both print the same report (each float in decimal and as its IEEE bits) and exit with status 0 when every
 * step returned a state and the worst one-tick prediction error is below 1 mrad. The step is used only
 * through its header: a negative return is a fault (printed, the run stops), a positive one a warning
 * (counted). Options (DEFS="..."): -DTICKS=n ticks instead of 2000; -DBROKEN_ENCODER_AT=k a NaN angle at
 * tick k (the fault path). */
#include <stdint.h>

#include "embedded_f32_step.h"

#define PERIOD 1e-3f   /* s: 1 kHz */
#define PLANT_CALLS 10 /* plant steps per period */
#ifndef TICKS
#define TICKS 2000     /* 2 s */
#endif
#define GAIN 0.5f      /* observer gain on the angle innovation */

/* the step's warning bits (the header defines them; these are the contract's values for a header without) */
#ifndef EMBEDDED_F32_STEP_CAPPED
#define EMBEDDED_F32_STEP_CAPPED 1
#endif
#ifndef EMBEDDED_F32_STEP_PROJECTED
#define EMBEDDED_F32_STEP_PROJECTED 2
#endif

typedef struct {
    embedded_f32_step_params params;
    float x_hat[4];        /* predicted state theta1, theta2 [rad], omega1, omega2 [rad/s] */
    float u[2];            /* hip, knee torque [N m] */
    embedded_f32_step_info info;
} controller;

/* the whole run: the controller, the plant standing in for the leg, and what the report says */
typedef struct {
    controller c;
    embedded_f32_step_params plant_params;
    embedded_f32_step_info plant_info;
    float plant[4];        /* the leg's state, as x_hat */
    float worst;           /* worst one-tick prediction error |d theta1| + |d theta2| [rad] */
    long ticks, impacts, capped, projected;
    int fault;             /* the first negative return of a step (0: none) */
    const char *fault_in;  /* "plant" or "controller" */
} loop;

void controller_init(controller *c, const float x0[4]);
int controller_tick(controller *c, const float angles[2]);
void loop_init(loop *l);
int loop_tick(loop *l);
int loop_report(const loop *l, void (*out)(const char *));

void controller_init(controller *c, const float x0[4])
{
    int i;
    embedded_f32_step_params_default(&c->params);
    for (i = 0; i < 4; ++i) c->x_hat[i] = x0[i];
    c->u[0] = c->u[1] = 0.0f;
}

/* one tick: correct with the angles measured now, then predict the state at the next tick; the step's code */
int controller_tick(controller *c, const float angles[2])
{
    const float e1 = angles[0] - c->x_hat[0], e2 = angles[1] - c->x_hat[1];
    c->x_hat[0] += GAIN * e1;
    c->x_hat[1] += GAIN * e2;
    c->x_hat[2] += GAIN * e1 / PERIOD * 0.1f;
    c->x_hat[3] += GAIN * e2 / PERIOD * 0.1f;
    c->u[0] = 0.0f;   /* a passive leg: the example predicts, it does not control */
    c->u[1] = 0.0f;
    return embedded_f32_step(&c->params, c->x_hat, c->u, PERIOD, c->x_hat, &c->info);
}

void loop_init(loop *l)
{
    static const float x0[4] = {-0.5f, -1.2f, 0.0f, 0.0f};
    int i;
    for (i = 0; i < 4; ++i) l->plant[i] = x0[i];
    controller_init(&l->c, x0);
    embedded_f32_step_params_default(&l->plant_params);
    l->worst = 0.0f;
    l->ticks = l->impacts = l->capped = l->projected = 0;
    l->fault = 0;
    l->fault_in = "";
}

/* a step's return code: warnings counted, a fault kept; 1 when the run may go on */
static int checked(loop *l, int rc, const char *who)
{
    if (rc < 0) {
        l->fault = rc;
        l->fault_in = who;
        return 0;
    }
    if (rc & EMBEDDED_F32_STEP_CAPPED) ++l->capped;
    if (rc & EMBEDDED_F32_STEP_PROJECTED) ++l->projected;
    return 1;
}

static float absf(float v) { return v < 0.0f ? -v : v; }

/* one period: the plant advances by PERIOD (with the torques held), its angles are measured, the controller
 * ticks; 0 once a step has faulted */
int loop_tick(loop *l)
{
    float angles[2], err;
    int j;
    for (j = 0; j < PLANT_CALLS; ++j) {
        if (!checked(l, embedded_f32_step(&l->plant_params, l->plant, l->c.u, PERIOD / (float)PLANT_CALLS,
                                          l->plant, &l->plant_info), "plant")) return 0;
        l->impacts += l->plant_info.impacts;
    }
    angles[0] = l->plant[0];   /* read_angles() on a board with encoders */
    angles[1] = l->plant[1];
#ifdef BROKEN_ENCODER_AT
    /* -DBROKEN_ENCODER_AT=k: the hip encoder reads NaN at tick k, the controller's step refuses the state */
    if (l->ticks + 1 == BROKEN_ENCODER_AT) angles[0] = __builtin_nanf("");
#endif
    err = absf(l->c.x_hat[0] - l->plant[0]) + absf(l->c.x_hat[1] - l->plant[1]);
    if (err > l->worst) l->worst = err;
    ++l->ticks;
    return checked(l, controller_tick(&l->c, angles), "controller");
}

/* --- the report, without printf (no C library formatting on the board) --- */

static char *put_text(char *at, const char *text)
{
    while (*text) *at++ = *text++;
    return at;
}

static char *put_long(char *at, long v)
{
    char digits[24];
    int n = 0;
    unsigned long m = v < 0 ? 0ul - (unsigned long)v : (unsigned long)v;
    if (v < 0) *at++ = '-';
    do { digits[n++] = (char)('0' + m % 10u); m /= 10u; } while (m);
    while (n) *at++ = digits[--n];
    return at;
}

/* v in decimal, 6 significant digits (1.23456e-04: for reading; float arithmetic, so the last digit may be off
 * by one), then its IEEE bits in hex (exact: what the test compares) */
static char *put_float(char *at, float v)
{
    union { float f; uint32_t u; } bits;
    static const char hex[] = "0123456789abcdef";
    int e = 0, i;
    unsigned long mantissa;
    float a = absf(v);
    if (v != v) {
        at = put_text(at, "nan");
    } else if (a > 3.4e38f) {
        at = put_text(at, v < 0.0f ? "-inf" : "inf");
    } else {
        if (v < 0.0f) *at++ = '-';
        if (a > 0.0f) {
            while (a >= 10.0f) { a /= 10.0f; ++e; }
            while (a < 1.0f) { a *= 10.0f; --e; }
        }
        mantissa = (unsigned long)(a * 100000.0f + 0.5f);
        if (mantissa >= 1000000ul) { mantissa /= 10u; ++e; }
        *at++ = (char)('0' + mantissa / 100000u);
        *at++ = '.';
        for (i = 10000; i >= 1; i /= 10) *at++ = (char)('0' + (mantissa / (unsigned long)i) % 10u);
        *at++ = 'e';
        *at++ = e < 0 ? '-' : '+';
        if (e < 0) e = -e;
        *at++ = (char)('0' + e / 10);
        *at++ = (char)('0' + e % 10);
    }
    bits.f = v;
    at = put_text(at, " (0x");
    for (i = 28; i >= 0; i -= 4) *at++ = hex[(bits.u >> i) & 0xFu];
    return put_text(at, ")");
}

static void put_state(void (*out)(const char *), const char *name, const float x[4])
{
    char line[160], *at = put_text(line, name);
    int i;
    for (i = 0; i < 4; ++i) {
        *at++ = ' ';
        at = put_float(at, x[i]);
    }
    at = put_text(at, "\n");
    *at = '\0';
    out(line);
}

/* the report (the same text on every build); the exit status: 0 when no step faulted and the worst error is
 * below 1 mrad */
int loop_report(const loop *l, void (*out)(const char *))
{
    char line[200], *at;
    at = put_long(line, l->ticks);
    at = put_text(at, " ticks, ");
    at = put_long(at, l->impacts);
    at = put_text(at, " plant impacts, worst one-tick prediction error ");
    at = put_float(at, l->worst);
    at = put_text(at, " rad\n");
    *at = '\0';
    out(line);
    put_state(out, "plant", l->plant);
    put_state(out, "x_hat", l->c.x_hat);
    at = put_text(line, "warnings: ");
    at = put_long(at, l->capped);
    at = put_text(at, " capped, ");
    at = put_long(at, l->projected);
    at = put_text(at, " projected\n");
    *at = '\0';
    out(line);
    if (l->fault) {
        at = put_text(line, "fault in the ");
        at = put_text(at, l->fault_in);
        at = put_text(at, "'s step at tick ");
        at = put_long(at, l->ticks);
        at = put_text(at, ": ");
        at = put_long(at, l->fault);
#ifdef EMBEDDED_F32_STEP_ERR_NULL
        at = put_text(at, " ");
        at = put_text(at, embedded_f32_step_strerror(l->fault));
#endif
        at = put_text(at, "\n");
        *at = '\0';
        out(line);
    }
    return l->fault == 0 && l->worst < 1e-3f ? 0 : 1;
}

#ifdef HOST
#include <stdio.h>

static void out(const char *text) { fputs(text, stdout); }

int main(void)
{
    static loop l;
    loop_init(&l);
    while (l.ticks < TICKS && loop_tick(&l)) {}
    return loop_report(&l, out);
}
#else
#include "board.h"

/* SysTick (1 kHz, started by Reset_Handler) counts ticks; main runs one period per tick */
static volatile long systicks;
void SysTick_Handler(void);
void SysTick_Handler(void) { ++systicks; }

int main(void)
{
    static loop l;
    long late = 0;
    char line[64], *at;
    loop_init(&l);
    board_write("firmware: 1 kHz loop on SysTick\n");
    while (l.ticks < TICKS) {
        /* sleep until the next tick: interrupts masked between the test and wfi, which still wakes on a
         * pending interrupt, so that a tick arriving in between is not slept through */
        __asm__ volatile("cpsid i" : : : "memory");
        while (systicks <= l.ticks) __asm__ volatile("wfi\n\tcpsie i\n\tcpsid i" : : : "memory");
        __asm__ volatile("cpsie i" : : : "memory");
        if (systicks > l.ticks + 1) ++late;   /* a tick came while the last period was still computed */
        if (!loop_tick(&l)) break;
    }
    at = put_text(line, "late ticks: ");
    at = put_long(at, late);
    at = put_text(at, "\n");
    *at = '\0';
    board_write(line);
    return loop_report(&l, board_write);
}
#endif
