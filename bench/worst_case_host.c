/* Host side of bench/worst_case.py for one generated step build:
 *   cc -O2 -DSTEP_H='"paper_f32_step.h"' -DPREFIX=paper_f32 -DPREFIX_MACRO=PAPER_F32 -DSCALAR=float
 *      worst_case_host.c <step>.c -lm
 * worst_case_host search H CALLS KEEP < runs     one run per input line "chi x_1 .. x_NX" (u = 0): CALLS calls of H
 *     from x; prints "call RUN K RC EVENTS x.. " (hex floats) for the KEEP calls with the most events (first
 *     ones on ties) and every (CALLS / KEEP)-th call, "refused RUN K RC x.." for a call that ended the run, and
 *     "run RUN CALLS_DONE
 *     MAX_EVENTS LAST_RC" per run
 * worst_case_host time REPEATS < states          one state per line "chi h x_1 .. x_NX": the median over REPEATS
 *     blocks of the time of one call [ns], and of a baseline measured in the same process (a call of the same
 *     state refused at once: h = -1), printed as "time NS BASELINE_NS" per state */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include STEP_H

#ifndef CHI_SLOTS
#define CHI_SLOTS {0}   /* the params fields set to the record's chi: every stopper's restitution (worst_case.py) */
#endif

#define GLUE_(a, b) a##b
#define GLUE(a, b) GLUE_(a, b)
#define FN(name) GLUE(PREFIX, name)
#define PM(name) GLUE(PREFIX_MACRO, name)

typedef SCALAR real;
#define NX PM(_STEP_NX)
#define NU PM(_STEP_NU)

static int call(const FN(_step_params) *p, const real x[NX], real h, real xn[NX], FN(_step_info) *info)
{
#if NU > 0
    static const real u[NU];
    return FN(_step)(p, x, u, h, xn, info);
#else
    return FN(_step)(p, x, h, xn, info);
#endif
}

static void set_chi(FN(_step_params) *p, double chi)
{
    static const int slots[] = CHI_SLOTS;
    unsigned i;
    for (i = 0; i < sizeof slots / sizeof slots[0]; ++i) ((real *)p)[slots[i]] = (real)chi;
}

static int read_line(int n, double *v)
{
    int i;
    for (i = 0; i < n; ++i)
        if (scanf("%lf", &v[i]) != 1) return 0;
    return 1;
}

static void print_state(const real x[NX])
{
    int i;
    for (i = 0; i < NX; ++i) printf(" %a", (double)x[i]);
    printf("\n");
}

typedef struct {
    long k;
    int rc, events;
    real x[NX];
} kept_t;

static int search(double h, long calls, int keep)
{
    double v[1 + NX];
    kept_t *top = malloc(sizeof *top * (size_t)keep);
    long run = 0;
    while (read_line(1 + NX, v)) {
        FN(_step_params) p;
        FN(_step_info) info;
        real x[NX], xn[NX];
        long k, every = calls / keep > 0 ? calls / keep : 1;
        int i, n = 0, most = 0, last = 0;
        FN(_step_params_default)(&p);
        set_chi(&p, v[0]);
        for (i = 0; i < NX; ++i) x[i] = (real)v[1 + i];
        for (k = 0; k < calls; ++k) {
            const int rc = call(&p, x, (real)h, xn, &info);
            const int ev = rc >= 0 ? info.impacts + info.separations : 0;
            if (ev > most) most = ev;
            if (k % every == 0) {
                printf("call %ld %ld %d %d", run, k, rc, ev);
                print_state(x);
            }
            /* the KEEP calls with the most events, by insertion */
            if (n < keep || ev > top[n - 1].events) {
                int j = n < keep ? n++ : n - 1;
                while (j > 0 && top[j - 1].events < ev) { top[j] = top[j - 1]; --j; }
                top[j].k = k;
                top[j].rc = rc;
                top[j].events = ev;
                memcpy(top[j].x, x, sizeof x);
            }
            last = rc;
            if (rc < 0) {
                printf("refused %ld %ld %d", run, k, rc);
                print_state(x);
                break;
            }
            memcpy(x, xn, sizeof x);
        }
        for (i = 0; i < n; ++i) {
            if (top[i].k % every == 0) continue;   /* printed above */
            printf("call %ld %ld %d %d", run, top[i].k, top[i].rc, top[i].events);
            print_state(top[i].x);
        }
        printf("run %ld %ld %d %d\n", run, k, most, last);
        ++run;
    }
    free(top);
    return 0;
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static volatile real sink;

/* the median over repeats of blocks of `inner` calls, per call [ns] */
static double timed(const FN(_step_params) *p, const real x[NX], real h, int repeats, int inner)
{
    double *t = malloc(sizeof *t * (size_t)repeats), med;
    FN(_step_info) info;
    real xn[NX];
    int r, j;
    for (r = 0; r < repeats; ++r) {
        const double t0 = now();
        for (j = 0; j < inner; ++j) {
            call(p, x, h, xn, &info);
            sink = xn[0];
        }
        t[r] = (now() - t0) / inner;
    }
    qsort(t, (size_t)repeats, sizeof *t, cmp);
    med = t[repeats / 2];
    free(t);
    return med;
}

static int time_states(int repeats)
{
    double v[2 + NX];
    while (read_line(2 + NX, v)) {
        FN(_step_params) p;
        real x[NX];
        int i;
        FN(_step_params_default)(&p);
        set_chi(&p, v[0]);
        for (i = 0; i < NX; ++i) x[i] = (real)v[2 + i];
        timed(&p, x, (real)v[1], 3, 50);   /* warm the caches and the branch predictors */
        {
            const double t = timed(&p, x, (real)v[1], repeats, 50);
            const double base = timed(&p, x, (real)-1.0, repeats, 50);
            printf("time %.2f %.2f\n", t, base);
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 5 && strcmp(argv[1], "search") == 0)
        return search(atof(argv[2]), atol(argv[3]), atoi(argv[4]));
    if (argc == 3 && strcmp(argv[1], "time") == 0) return time_states(atoi(argv[2]));
    fprintf(stderr, "usage: %s search H CALLS KEEP | time REPEATS\n", argv[0]);
    return 2;
}
