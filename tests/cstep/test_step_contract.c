/* The generated rigid-impact step's contract, in plain C (built by tests/cstep/test_step_contract.py for one step
 * build, with and without -ffast-math):
 *   -DSTEP_H='"paper_step.h"' -DPREFIX=paper -DPREFIX_MACRO=PAPER -DSCALAR=double [-DSTEP_INPUTS=2]
 *   -DX_OPEN='{...}' -DOPEN_GAP=g   a state off the stopper (gap g < 0) to start the checks from
 *   -DGAP_PLUS='{...}'   a direction in x that moves the gap by +1 rad (the gap is linear in the angles)
 *   -DPERIOD_TOL=tol     [rad, rad/s] the angle reduction's check below; -DPERIODIC=0 leaves it out
 * Every return code is provoked and checked (x_next = x bit for bit and no events on an error), the NaN checks
 * are checked (they must hold under -ffast-math), and the angle reduction: the same call from theta + 2 pi k
 * (k up to THETA_MAX / 2 pi) lands 2 pi k from the k = 0 result within PERIOD_TOL [rad, rad/s], with the same
 * events, over STEPS = 400 calls of 1 ms from the open start (it must meet an impact). Prints one line per check, "name ok" or "name FAIL ..."; exit 0 when all pass. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include STEP_H

#define GLUE_(a, b) a##b
#define GLUE(a, b) GLUE_(a, b)
#define FN(name) GLUE(PREFIX, name)
#define PM(name) GLUE(PREFIX_MACRO, name)
#define NX PM(_STEP_NX)
#define NQ PM(_STEP_NQ)
#define STEPS 400
#ifndef PERIODIC
#define PERIODIC 1
#endif

typedef SCALAR real;
typedef FN(_step_params) params_t;
typedef FN(_step_info) info_t;

static int failures = 0;

static void report(const char *name, int ok, const char *detail)
{
    printf("%s %s%s%s\n", name, ok ? "ok" : "FAIL", ok ? "" : " ", ok ? "" : detail);
    if (!ok) ++failures;
}

static real nan_(void)
{
    /* a quiet NaN by its bits: the compiler cannot fold it away under -ffast-math */
    volatile uint32_t b = 0x7fc00000u;
    float f;
    uint32_t c = b;
    memcpy(&f, &c, sizeof f);
    return (real)f;
}

static int call(const params_t *p, const real *x, real h, real *xn, info_t *info)
{
#ifdef STEP_INPUTS
    static const real u[STEP_INPUTS] = {0};
    return FN(_step)(p, x, u, h, xn, info);
#else
    return FN(_step)(p, x, h, xn, info);
#endif
}

/* rc must be `want`, x_next the input bit for bit, info without events */
static void expect_error(const char *name, const params_t *p, const real *x, real h, int want)
{
    real xn[NX];
    info_t info;
    char detail[160];
    int rc, i, same;
    for (i = 0; i < NX; ++i) xn[i] = (real)12345;
    memset(&info, 0x5a, sizeof info);
    rc = call(p, x, h, xn, &info);
    same = memcmp(xn, x, sizeof xn) == 0;
    snprintf(detail, sizeof detail, "rc %d (want %d) x_next==x %d impacts %d separations %d capped %d projected %d",
             rc, want, same, info.impacts, info.separations, info.capped, info.projected);
    report(name, rc == want && same && info.impacts == 0 && info.separations == 0 && info.capped == 0
                 && info.projected == 0 && info.sticking == 0 && info.t_impact[0] == 0, detail);
}

int main(void)
{
    const real x_open[NX] = X_OPEN, gap_dir[NX] = GAP_PLUS;
    params_t p, q;
    real x[NX], xn[NX], base[NX];
    info_t info, binfo;
    char detail[200];
    int rc, i, k;
    const real h = (real)1e-3;
    FN(_step_params_default)(&p);

    /* a valid call */
    rc = call(&p, x_open, h, xn, &info);
    report("ok", rc == PM(_STEP_OK), "a call from the open start did not return OK");
    /* NULL arguments */
    rc = call(0, x_open, h, xn, &info);
    report("null_p", rc == PM(_STEP_ERR_NULL), "");
    rc = call(&p, 0, h, xn, &info);
    report("null_x", rc == PM(_STEP_ERR_NULL), "");
    rc = call(&p, x_open, h, 0, &info);
    report("null_x_next", rc == PM(_STEP_ERR_NULL), "");
    rc = call(&p, x_open, h, xn, 0);
    report("null_info_allowed", rc == PM(_STEP_OK), "info NULL must be allowed");
#ifdef STEP_INPUTS
    rc = FN(_step)(&p, x_open, 0, h, xn, &info);
    report("null_u", rc == PM(_STEP_ERR_NULL), "");
    {
        real u[STEP_INPUTS] = {0};
        u[0] = nan_();
        for (i = 0; i < NX; ++i) xn[i] = 7;
        rc = FN(_step)(&p, x_open, u, h, xn, &info);
        report("u_nan", rc == PM(_STEP_ERR_INPUT) && memcmp(xn, x_open, sizeof xn) == 0, "");
        u[0] = (real)(2 * (double)PM(_STEP_U_MAX));
        rc = FN(_step)(&p, x_open, u, h, xn, &info);
        report("u_range", rc == PM(_STEP_ERR_INPUT), "");
    }
#endif
    /* h */
    expect_error("h_zero", &p, x_open, 0, PM(_STEP_ERR_H));
    expect_error("h_negative", &p, x_open, -h, PM(_STEP_ERR_H));
    expect_error("h_nan", &p, x_open, nan_(), PM(_STEP_ERR_H));
    expect_error("h_inf", &p, x_open, (real)HUGE_VAL, PM(_STEP_ERR_H));
    expect_error("h_above_max", &p, x_open, (real)(2 * (double)PM(_STEP_H_MAX)), PM(_STEP_ERR_H));
    /* the state */
    for (i = 0; i < NX; ++i) x[i] = x_open[i];
    x[0] = nan_();
    expect_error("x_nan", &p, x, h, PM(_STEP_ERR_STATE));
    x[0] = (real)HUGE_VAL;
    expect_error("x_inf", &p, x, h, PM(_STEP_ERR_STATE));
    x[0] = (real)(1.5 * (double)PM(_STEP_THETA_MAX));
    expect_error("theta_range", &p, x, h, PM(_STEP_ERR_STATE));
    x[0] = x_open[0];
    x[NQ] = (real)(1.5 * (double)PM(_STEP_OMEGA_MAX));
    expect_error("omega_range", &p, x, h, PM(_STEP_ERR_STATE));
    /* params: every field NaN, and the documented ranges */
    {
        const int n = FN(_step_param_count)();
        report("param_count", (unsigned long)n * sizeof(real) == FN(_step_params_size)(), "params struct not n reals");
        const char *first = FN(_step_param_name)(0);
        report("param_names", first && strlen(first) >= 3 && strcmp(first + strlen(first) - 3, "chi") == 0
                              && FN(_step_param_name)(n) == 0 && FN(_step_param_name)(-1) == 0, "");
        report("info_size", FN(_step_info_size)() == sizeof(info_t), "");
        for (i = 0; i < n; ++i) {
            char name[64];
            q = p;
            ((real *)&q)[i] = nan_();
            snprintf(name, sizeof name, "param_nan_%s", FN(_step_param_name)(i));
            expect_error(name, &q, x_open, h, PM(_STEP_ERR_PARAMS));
        }
    }
    /* the struct opens with the restitutions (chi, or <stopper>_chi each): every one out of [0, 1] */
    for (i = 0; i < PM(_STEP_NC); ++i) {
        q = p; ((real *)&q)[i] = (real)1.5;
        expect_error("chi_above_1", &q, x_open, h, PM(_STEP_ERR_PARAMS));
        q = p; ((real *)&q)[i] = (real)-0.1;
        expect_error("chi_negative", &q, x_open, h, PM(_STEP_ERR_PARAMS));
    }
    q = p; q.resting_speed = 0;
    expect_error("resting_speed_zero", &q, x_open, h, PM(_STEP_ERR_PARAMS));
    q = p; q.contact_tolerance = (real)(2 * (double)PM(_STEP_PROJECTION_LIMIT));
    expect_error("tolerance_above_limit", &q, x_open, h, PM(_STEP_ERR_PARAMS));
    /* penetration: on the stopper (the open start moved along gap_dir by its gap), then inside it */
    {
        const real g0 = (real)OPEN_GAP;   /* gap(x_open + s gap_dir) = g0 + s */
        real xs[NX];
        for (i = 0; i < NX; ++i) xs[i] = x_open[i] + (-g0 + (real)(4 * (double)PM(_STEP_PROJECTION_LIMIT))) * gap_dir[i];
        expect_error("penetration_refused", &p, xs, h, PM(_STEP_ERR_PENETRATION));
        for (i = 0; i < NX; ++i) xs[i] = x_open[i] + (-g0 + (real)(0.5 * (double)PM(_STEP_PROJECTION_LIMIT))) * gap_dir[i];
        rc = call(&p, xs, h, xn, &info);
        snprintf(detail, sizeof detail, "rc %d projected %d", rc, info.projected);
        report("penetration_projected", rc >= 0 && (rc & PM(_STEP_PROJECTED)) && info.projected, detail);
    }
    /* an energy gain or a blow-up is an error: RK4 at h = H_MAX with omega h = 3 */
    for (i = 0; i < NX; ++i) x[i] = x_open[i];
    x[NQ] = (real)(3 / (double)PM(_STEP_H_MAX));
    for (i = 0; i < NX; ++i) xn[i] = x[i];
    rc = call(&p, x, (real)PM(_STEP_H_MAX), xn, &info);
    snprintf(detail, sizeof detail, "rc %d", rc);
    report("energy_gain_refused", (rc == PM(_STEP_ERR_ENERGY) || rc == PM(_STEP_ERR_RESULT))
                                  && memcmp(xn, x, sizeof xn) == 0, detail);
    /* strerror names every code */
    {
        static const int codes[] = {0, 1, 2, 3, -1, -2, -3, -4, -5, -6, -7, -8};
        const char *seen[12];
        int distinct = 1, j;
        for (i = 0; i < 12; ++i) {
            seen[i] = FN(_step_strerror)(codes[i]);
            if (!seen[i] || !*seen[i]) distinct = 0;
            for (j = 0; j < i && distinct; ++j) if (strcmp(seen[i], seen[j]) == 0) distinct = 0;
        }
        report("strerror", distinct && strcmp(FN(_step_strerror)(-99), "unknown return code") == 0, "");
    }
    /* the angles reduced: the same calls from theta + 2 pi k land 2 pi k away, with the same events (only where
     * turning every link by 2 pi k leaves every gap as it was: a stopper on the first joint, against the ground,
     * has a gap in theta_1 itself; -DPERIODIC=0 then) */
#if PERIODIC
    for (i = 0; i < NX; ++i) base[i] = x_open[i];
    memset(&binfo, 0, sizeof binfo);
    {
        int impacts = 0, kk;
        for (kk = 0; kk < STEPS; ++kk) {
            rc = call(&p, base, h, base, &binfo);
            impacts += binfo.impacts;
        }
        for (k = 1; k <= (int)((double)PM(_STEP_THETA_MAX) / 6.283185307179586) - 1; k *= 2) {
            const double shift = 6.283185307179586 * k;
            double worst = 0;
            int imp = 0;
            for (i = 0; i < NX; ++i) x[i] = x_open[i] + (i < NQ ? (real)shift : 0);
            for (kk = 0; kk < STEPS; ++kk) {
                rc = call(&p, x, h, x, &info);
                imp += info.impacts;
                if (rc < 0) break;
            }
            for (i = 0; i < NX; ++i) {
                const double d = fabs((double)x[i] - (i < NQ ? shift : 0) - (double)base[i]);
                if (d > worst) worst = d;
            }
            snprintf(detail, sizeof detail, "k %d: rc %d impacts %d (k = 0: %d) worst %.3g (tol %.3g)", k, rc, imp,
                     impacts, worst, (double)PERIOD_TOL);
            if (!(rc >= 0 && imp == impacts && worst <= PERIOD_TOL)) {
                report("periodic", 0, detail);
                break;
            }
        }
        if (k > (int)((double)PM(_STEP_THETA_MAX) / 6.283185307179586) - 1) {
            snprintf(detail, sizeof detail, "impacts %d", impacts);
            report("periodic", impacts > 0, detail);
        }
    }
#else
    (void)base;
    (void)binfo;
    (void)k;
    printf("periodic skipped\n");
#endif
    printf("%d failure(s)\n", failures);
    return failures != 0;
}
