/* Cost of one 1 ms call of the generated step on this machine: every step of the golden cases (3 starts x
 * 4 chi x 2 s, repeated REPEAT times), each timed with clock_gettime; prints the median, the 99.9th
 * percentile and the worst in ns, and the worst with its event count. Built by bench/cstep.py. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include STEP_H

#define GLUE_(a, b) a##b
#define GLUE(a, b) GLUE_(a, b)
#define FN(name) GLUE(PREFIX, name)
typedef SCALAR real;

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(void)
{
    static const double starts[3][4] = {{-1, -1, 0, 0}, {-0.5, -1.2, 0, 0}, {0.3, -0.6, 3, 0}};
    static const double chis[4] = {1, 0.8, 0.3, 1e-3};
    enum { STEPS = 2000, REPEAT = 5, N = 3 * 4 * STEPS * REPEAT };
    double *ns = malloc(sizeof(double) * N);
    int n = 0, r, s, c, k, i, worst_events = 0;
    double worst = 0;
    const real u[2] = {0, 0};
    GLUE(PREFIX, _step_params) p;
    GLUE(PREFIX, _step_info) info;
    if (!ns) return 2;
    for (r = 0; r < REPEAT; ++r)
        for (s = 0; s < 3; ++s)
            for (c = 0; c < 4; ++c) {
                real x[4];
                FN(_step_params_default)(&p);
                p.chi = (real)chis[c];
                for (i = 0; i < 4; ++i) x[i] = (real)starts[s][i];
                for (k = 0; k < STEPS; ++k) {
                    struct timespec a, b;
                    clock_gettime(CLOCK_MONOTONIC, &a);
#ifdef STEP_INPUTS
                    FN(_step)(&p, x, u, (real)1e-3, x, &info);
#else
                    (void)u;
                    FN(_step)(&p, x, (real)1e-3, x, &info);
#endif
                    clock_gettime(CLOCK_MONOTONIC, &b);
                    ns[n] = (double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec);
                    if (ns[n] > worst) { worst = ns[n]; worst_events = info.impacts + info.separations; }
                    ++n;
                }
            }
    qsort(ns, (size_t)n, sizeof *ns, cmp);
    printf("steps %d median_ns %.0f p999_ns %.0f worst_ns %.0f worst_events %d\n", n, ns[n / 2],
           ns[(int)(0.999 * n)], ns[n - 1], worst_events);
    free(ns);
    return 0;
}
