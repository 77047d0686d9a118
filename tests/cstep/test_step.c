/* Plain-C test of a generated rigid-impact step against golden vectors written by the Python runtime
 * (tests/cstep/vectors.py). Built by tests/cstep/Makefile for one step build:
 *   -DSTEP_H='"embedded_step.h"' -DPREFIX=embedded -DSCALAR=double
 * Usage: test_step VECTORS H TOL_T TOL_E VMIN
 *   every reference impact closing faster than VMIN [rad/s] must have a step impact within TOL_T [s]
 *   whose energy after it is within TOL_E [J] of the reference's, and the step must have no other impact
 *   closing faster than 2 VMIN; the energy at the end of every step must never rise above the start by
 *   more than TOL_E; every call must return a non-negative code (no error) and every impact the step reports
 *   must close (v_before > 0: no zero-impulse impacts) and stay within the header's bound on model evaluations
 *   per call. Prints one line per case with the worst errors; exit 0
 *   when all pass.
 * The comparison stops at the reference's first impact with a closing speed <= 0: the Python rigid mode
 * records such non-physical impacts at the end of some chatter cascades and after some separations (the
 * gap found positive by rounding right after an event), and its trajectory is not a reference after it. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include STEP_H

#define GLUE_(a, b) a##b
#define GLUE(a, b) GLUE_(a, b)
#define FN(name) GLUE(PREFIX, name)
#define STEP_MAX GLUE(PREFIX_MACRO, _STEP_MAX_EVENTS)
#define STEP_MAX_EVALS GLUE(PREFIX_MACRO, _STEP_MAX_EVALUATIONS)

typedef SCALAR real;

enum { MAX_IMPACTS = 512 };

typedef struct {
    char name[32];
    double chi, t_end, x0[4], e0;
    int n;
    double t[MAX_IMPACTS], vb[MAX_IMPACTS], va[MAX_IMPACTS], e[MAX_IMPACTS];
} ref_case;

static int read_case(FILE *f, ref_case *c)
{
    char word[32];
    int i;
    for (;;) {
        if (fscanf(f, "%31s", word) != 1) return 0;
        if (word[0] == '#') {
            int ch;
            while ((ch = fgetc(f)) != '\n' && ch != EOF) {}
            continue;
        }
        break;
    }
    if (strcmp(word, "case") != 0) return -1;
    if (fscanf(f, "%31s %lf %lf %d", c->name, &c->chi, &c->t_end, &c->n) != 4 || c->n > MAX_IMPACTS) return -1;
    if (fscanf(f, " x0 %lf %lf %lf %lf", &c->x0[0], &c->x0[1], &c->x0[2], &c->x0[3]) != 4) return -1;
    if (fscanf(f, " energy0 %lf", &c->e0) != 1) return -1;
    for (i = 0; i < c->n; ++i)
        if (fscanf(f, " impact %lf %lf %lf %lf", &c->t[i], &c->vb[i], &c->va[i], &c->e[i]) != 4) return -1;
    if (fscanf(f, " %31s", word) != 1 || strcmp(word, "end") != 0) return -1;
    return 1;
}

typedef struct {
    int n;
    double t[4 * MAX_IMPACTS], vb[4 * MAX_IMPACTS], e[4 * MAX_IMPACTS];
    int capped, sticking_steps, projected, max_events, errors, first_error, not_closing, max_evals;
    double energy_rise;
} run_out;

static void run(const ref_case *c, double h, run_out *o)
{
    GLUE(PREFIX, _step_params) p;
    GLUE(PREFIX, _step_info) info;
    real x[4];
#ifdef STEP_INPUTS
    const real u[STEP_INPUTS] = {0};
#endif
    long k, steps = lround(c->t_end / h);
    int i;
    double e0;
    FN(_step_params_default)(&p);
    p.chi = (real)c->chi;
    for (i = 0; i < 4; ++i) x[i] = (real)c->x0[i];
    e0 = (double)FN(_step_energy)(&p, x);
    memset(o, 0, sizeof *o);
    for (k = 0; k < steps; ++k) {
        const double t0 = (double)k * h;
        double e;
        int rc;
#ifdef STEP_INPUTS
        rc = FN(_step)(&p, x, u, (real)h, x, &info);
#else
        rc = FN(_step)(&p, x, (real)h, x, &info);
#endif
        if (rc < 0) {
            if (!o->errors) o->first_error = rc;
            o->errors++;
        }
        for (i = 0; i < info.impacts && i < STEP_MAX; ++i) {
            if (!(info.v_before[i] > 0)) o->not_closing++;
            if (o->n < 4 * MAX_IMPACTS) {
                o->t[o->n] = t0 + (double)info.t_impact[i];
                o->vb[o->n] = (double)info.v_before[i];
                o->e[o->n] = (double)info.energy_after[i];
                o->n++;
            }
        }
        if (info.impacts + info.separations > o->max_events) o->max_events = info.impacts + info.separations;
        if (info.evaluations > o->max_evals) o->max_evals = info.evaluations;
        o->capped += info.capped;
        o->projected += info.projected;
        o->sticking_steps += info.sticking;
        e = (double)FN(_step_energy)(&p, x) - e0;
        if (e > o->energy_rise) o->energy_rise = e;
    }
}

int main(int argc, char **argv)
{
    FILE *f;
    ref_case *c = malloc(sizeof *c);
    run_out *o = malloc(sizeof *o);
    double h, tol_t, tol_e, vmin;
    int status = 0, cases = 0, r;
    if (argc != 6 || !c || !o) {
        fprintf(stderr, "usage: %s VECTORS H TOL_T TOL_E VMIN\n", argv[0]);
        return 2;
    }
    h = atof(argv[2]);
    tol_t = atof(argv[3]);
    tol_e = atof(argv[4]);
    vmin = atof(argv[5]);
    f = fopen(argv[1], "r");
    if (!f) {
        perror(argv[1]);
        return 2;
    }
    while ((r = read_case(f, c)) == 1) {
        double worst_t = 0, worst_e = 0, horizon = c->t_end;
        int i, j, matched = 0, wanted = 0, extra = 0, ok;
        run(c, h, o);
        for (i = 0; i < c->n; ++i)
            if (c->vb[i] <= 0) { horizon = c->t[i] - 1e-9; break; }
        for (i = 0; i < c->n; ++i) {
            double best = INFINITY;
            int at = -1;
            if (c->vb[i] <= vmin || c->t[i] > horizon) continue;
            ++wanted;
            for (j = 0; j < o->n; ++j)
                if (fabs(o->t[j] - c->t[i]) < best) { best = fabs(o->t[j] - c->t[i]); at = j; }
            if (at >= 0 && best <= tol_t) {
                const double de = fabs(o->e[at] - c->e[i]);
                ++matched;
                if (de > worst_e) worst_e = de;
            }
            if (best > worst_t) worst_t = best;
        }
        for (j = 0; j < o->n; ++j) {
            double best = INFINITY;
            if (o->vb[j] <= 2 * vmin || o->t[j] > horizon) continue;
            for (i = 0; i < c->n; ++i)
                if (fabs(o->t[j] - c->t[i]) < best) best = fabs(o->t[j] - c->t[i]);
            if (best > tol_t) ++extra;
        }
        ok = matched == wanted && extra == 0 && worst_t <= tol_t && worst_e <= tol_e && o->energy_rise <= tol_e
             && o->errors == 0 && o->not_closing == 0 && o->max_evals <= STEP_MAX_EVALS;
        printf("%-6s chi=%-6g h=%g impacts ref %d (>%g rad/s: %d) step %d matched %d extra %d "
               "max|dt| %.3e s max|dE| %.3e J rise %.3e J up to %.4f s capped %d stick-steps %d projected %d max-events %d "
               "errors %d (first %d) not-closing %d evaluations <= %d (bound %d) %s\n",
               c->name, c->chi, h, c->n, vmin, wanted, o->n, matched, extra, worst_t, worst_e, o->energy_rise, horizon,
               o->capped, o->sticking_steps, o->projected, o->max_events, o->errors, o->first_error, o->not_closing,
               o->max_evals, STEP_MAX_EVALS, ok ? "ok" : "FAIL");
        if (!ok) status = 1;
        ++cases;
    }
    fclose(f);
    free(c);
    free(o);
    if (r < 0) {
        fprintf(stderr, "%s: malformed vectors after case %d\n", argv[1], cases);
        return 2;
    }
    if (cases == 0) {
        fprintf(stderr, "%s: no cases\n", argv[1]);
        return 2;
    }
    return status;
}
