/* Fuzz of a generated rigid-impact step (generated/<scene>/<prefix>_step.c) against the step's contract
 * (bench/CSTEP_RESULTS.md, "Fuzz and worst case"). Built by tests/cstep/test_fuzz.py for one build:
 *   -DSTEP_H='"paper_f32_step.h"' -DPREFIX=paper_f32 -DPREFIX_MACRO=PAPER_F32 -DSCALAR=float [-DSTEP_INPUTS=2]
 *   -DNX_=4 -DX0='{...}'      the scene's state size and initial state (manifest.json)
 *   -DHAVE_<NAME>             for each <P>_STEP_<NAME> macro the header defines (ERR_NULL, H_MAX, ...): the
 *                             harness checks what the header states and falls back to the contract's numbers
 * Usage: fuzz_step SEED CALLS [FIRST [LAST]]      random calls FIRST..LAST-1 of the seeded sequence (default all)
 *        fuzz_step null                          the NULL-argument cases, each in a child process
 *        fuzz_step nan SEED CALLS                calls whose x, u, h or a params field is NaN or infinite
 *        fuzz_step plausible SEED CALLS          a controller's calls (draw_plausible): the summary counts the ones
 *                                                refused with ERR_RESULT / ERR_ENERGY (given_up_*)
 * The verdict, per call: a return >= 0 (OK, or an OR of the warning bits) must come with a finite state, an energy
 * T + V that rose by no more than ENERGY_REL (T + |V|) + ENERGY_ABS (+ the held torques' work with inputs), and
 * finite, in-range inputs; a return < 0 must leave x_next = x (bit for bit) and info with no events; every return
 * must be a documented code. Each violation is printed with the call's inputs in hex floats (the call index
 * reproduces it: `fuzz_step SEED K K+1`; FUZZ_SHOW_RC=-7 in the environment prints a few calls returning -7); the
 * last line is the summary. Exit 0 when there is no violation. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <float.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#ifdef SANITIZE
#include <sanitizer/common_interface_defs.h>
#endif

#include STEP_H

#define GLUE_(a, b) a##b
#define GLUE(a, b) GLUE_(a, b)
#define FN(name) GLUE(PREFIX, name)
#define PM(name) GLUE(PREFIX_MACRO, name)

typedef SCALAR real;
typedef FN(_step_params) params_t;
typedef FN(_step_info) info_t;

#define NX NX_
#define NQ (NX / 2)
#ifdef STEP_INPUTS
#define NU STEP_INPUTS
#else
#define NU 0
#endif
#define MAX_EVENTS PM(_STEP_MAX_EVENTS)
#define IS_FLOAT (sizeof(real) == sizeof(float))

/* the contract's return codes; a header of the old API (no codes) returns -1 on every error and 1 at the cap */
#ifdef HAVE_ERR_NULL
#define RC_ERR_NULL PM(_STEP_ERR_NULL)
#else
#define RC_ERR_NULL (-1)
#endif
#ifdef HAVE_CAPPED
#define RC_WARNINGS (PM(_STEP_CAPPED) | PM(_STEP_PROJECTED))
#else
#define RC_WARNINGS 3
#endif
#define RC_LOWEST (-8)   /* ERR_ENERGY */

/* the bound of the energy check: the header's, else the contract's numbers (double 1e-6 and 1e-12 J; float
 * 64 ulps of T + |V| and 1e-9 J) */
#ifdef HAVE_ENERGY_REL
#define ENERGY_REL ((double)PM(_STEP_ENERGY_REL))
#else
#define ENERGY_REL (IS_FLOAT ? 64.0 * FLT_EPSILON : 1e-6)
#endif
#ifdef HAVE_ENERGY_ABS
#define ENERGY_ABS ((double)PM(_STEP_ENERGY_ABS))
#else
#define ENERGY_ABS (IS_FLOAT ? 1e-9 : 1e-12)
#endif
/* the header's allowance for the stored angles' rounding: ROUNDING (T + |V| + |V(0)|) sum_i |theta_i| */
#ifdef HAVE_ROUNDING
#define ROUNDING ((double)PM(_STEP_ROUNDING))
#else
#define ROUNDING 0.0
#endif
/* the judge's own rounding: the energies are evaluated at x and x_next by the step's energy function, whose
 * result carries a few ulps of T + |V| that the step's own check (on its internal values) need not share */
#define JUDGE_SLACK (4.0 * (IS_FLOAT ? FLT_EPSILON : DBL_EPSILON))

/* the ranges the inputs are drawn around (the header's, else the contract's numbers) */
#ifdef HAVE_THETA_MAX
#define THETA_MAX ((double)PM(_STEP_THETA_MAX))
#else
#define THETA_MAX (IS_FLOAT ? 256.0 : 1024.0)
#endif
#ifdef HAVE_OMEGA_MAX
#define OMEGA_MAX ((double)PM(_STEP_OMEGA_MAX))
#else
#define OMEGA_MAX 1000.0
#endif
#ifdef HAVE_U_MAX
#define U_MAX ((double)PM(_STEP_U_MAX))
#else
#define U_MAX 1e4
#endif
#ifdef HAVE_H_MAX
#define H_MAX ((double)PM(_STEP_H_MAX))
#else
#define H_MAX 0.01
#endif

#define NP (sizeof(params_t) / sizeof(real))   /* params fields, as scalars (every field is a real) */
typedef char params_are_reals[(sizeof(params_t) % sizeof(real)) == 0 ? 1 : -1];

static const double x0_scene[NX] = X0;

/* ---------------------------------------------------------------- deterministic random numbers (splitmix64) */
static uint64_t rng_state;

static uint64_t next_u64(void)
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double uniform(void) { return (double)(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
static double between(double lo, double hi) { return lo + (hi - lo) * uniform(); }
static int chance(double p) { return uniform() < p; }
static double sign(void) { return chance(0.5) ? -1.0 : 1.0; }
static double decade(double lo, double hi) { return pow(10.0, between(lo, hi)); }

static int finite_bits(real v)
{
    /* bit test: stays a test under -ffast-math, where isfinite may be folded to 1 */
    if (IS_FLOAT) {
        uint32_t b;
        float f = (float)v;
        memcpy(&b, &f, sizeof b);
        return (b & 0x7f800000u) != 0x7f800000u;
    } else {
        uint64_t b;
        double d = (double)v;
        memcpy(&b, &d, sizeof b);
        return (b & 0x7ff0000000000000ull) != 0x7ff0000000000000ull;
    }
}

static real nan_value(void) { return (real)(IS_FLOAT ? (double)nanf("") : nan("")); }

/* an entry that breaks something: non-finite, extreme, subnormal, or just past a range */
static real special(double range)
{
    const double big = IS_FLOAT ? (double)FLT_MAX : DBL_MAX;
    const double tiny = IS_FLOAT ? 0x1p-149 : 4.9406564584124654e-324;
    switch ((int)(uniform() * 14.0)) {
    case 0: return nan_value();
    case 1: return -nan_value();
    case 2: return (real)(sign() * (double)INFINITY);
    case 3: return (real)(sign() * big);
    case 4: return (real)(sign() * tiny);
    case 5: return (real)0.0;
    case 6: return (real)-0.0;
    case 7: return (real)(sign() * range);
    case 8: return (real)(sign() * range * (1.0 + 4.0 * (IS_FLOAT ? FLT_EPSILON : DBL_EPSILON)));
    case 9: return (real)(sign() * 201.5);
    case 10: return (real)(sign() * decade(20.0, IS_FLOAT ? 38.0 : 300.0));
    case 11: return (real)(sign() * 1e30);
    case 12: return (real)(sign() * range * decade(0.0, 3.0));
    default: return (real)(sign() * decade(-40.0, -5.0));
    }
}

/* ---------------------------------------------------------------- one call's inputs */
typedef struct {
    real x[NX], u[NU > 0 ? NU : 1], h;
    params_t p;
    int info_null, alias, params_default;
} call_t;

static double rel_offset(void)
{
    /* a relative angle at, just off, or across a stopper (the scene's start is on its stoppers) */
    switch ((int)(uniform() * 5.0)) {
    case 0: return 0.0;
    case 1: return sign() * decade(-14.0, -7.0);
    case 2: return sign() * decade(-7.0, -3.0);
    case 3: return sign() * decade(-3.0, 0.5);
    default: return between(-3.2, 3.2);
    }
}

/* a call a controller makes: the chain near its start, turned by up to THETA_MAX, on or open from its stoppers
 * (at most 1e-6 rad in), rates up to 50 rad/s, h = 1 ms, default params */
static void draw_plausible(call_t *c)
{
    int i;
    const double shift = sign() * between(0.0, THETA_MAX - 4.0);
    FN(_step_params_default)(&c->p);
    c->params_default = 1;
    for (i = 0; i < NQ; ++i) {
        const double off = chance(0.4) ? 0.0 : chance(0.2) ? decade(-9.0, -6.0) : -decade(-9.0, 0.0);
        c->x[i] = (real)(i == 0 ? x0_scene[0] + shift + between(-3.2, 3.2)
                                : (double)c->x[i - 1] + (x0_scene[i] - x0_scene[i - 1]) + off);
    }
    for (i = 0; i < NQ; ++i)
        c->x[NQ + i] = (real)((i > 0 && chance(0.3)) ? (double)c->x[NQ + i - 1] : between(-50.0, 50.0));
    for (i = 0; i < NU; ++i) c->u[i] = (real)0.0;
    c->h = (real)1e-3;
    c->info_null = chance(0.2);
    c->alias = chance(0.2);
}

static void draw(call_t *c, int nan_only)
{
    int i;
    const int form = (int)(uniform() * 10.0);
    FN(_step_params_default)(&c->p);
    c->params_default = 1;
    /* the state */
    if (form < 6) {   /* physical: near the scene's start, on and around the stoppers, rates up to extremes */
        double shift = chance(0.6) ? 0.0 : sign() * decade(0.0, log10(1.25 * THETA_MAX));
        if (chance(0.3)) shift = 2.0 * 3.141592653589793 * floor(shift / (2.0 * 3.141592653589793));
        for (i = 0; i < NQ; ++i) {
            const double base = x0_scene[i] + shift + (i == 0 ? between(-3.2, 3.2) : 0.0);
            c->x[i] = (real)(i == 0 ? base : (double)c->x[i - 1] + (x0_scene[i] - x0_scene[i - 1]) + rel_offset());
        }
        for (i = 0; i < NQ; ++i) {
            const double w = chance(0.15) ? 0.0 : sign() * decade(-3.0, log10(1.25 * OMEGA_MAX));
            c->x[NQ + i] = (real)((i > 0 && chance(0.3)) ? (double)c->x[NQ + i - 1] + sign() * decade(-12.0, -2.0) : w);
        }
    } else if (form < 8) {   /* the scene's start, a little off */
        for (i = 0; i < NX; ++i) c->x[i] = (real)(x0_scene[i] + (chance(0.5) ? 0.0 : sign() * decade(-10.0, 0.0)));
    } else if (form < 9) {   /* magnitudes over the type's range */
        for (i = 0; i < NX; ++i) c->x[i] = (real)(sign() * decade(-30.0, IS_FLOAT ? 38.0 : 300.0));
    } else {                 /* every entry a special value */
        for (i = 0; i < NX; ++i) c->x[i] = special(i < NQ ? THETA_MAX : OMEGA_MAX);
    }
    if (chance(0.1)) c->x[(int)(uniform() * NX)] = special(THETA_MAX);
    /* the held torques */
    for (i = 0; i < NU; ++i) {
        const double r = uniform();
        c->u[i] = (real)(r < 0.5 ? 0.0 : r < 0.85 ? sign() * decade(-3.0, log10(2.0 * U_MAX)) : (double)special(U_MAX));
    }
    /* h across decades, H_MAX and past it, and bad ones */
    {
        const double r = uniform();
        c->h = (real)(r < 0.55 ? decade(-8.0, log10(3.0 * H_MAX)) : r < 0.7 ? 1e-3 : r < 0.8 ? H_MAX
                      : r < 0.85 ? H_MAX * (1.0 + 4.0 * (IS_FLOAT ? FLT_EPSILON : DBL_EPSILON))
                      : (double)special(H_MAX));
    }
    /* params: a field (or all) made bad, out of range, or merely unusual */
    if (chance(0.25)) {
        real *slot = (real *)&c->p;
        const int all = chance(0.1);
        const size_t one = (size_t)(uniform() * (double)NP) % NP;
        c->params_default = 0;
        size_t k;
        for (k = 0; k < NP; ++k) {
            if (!all && k != one) continue;
            switch ((int)(uniform() * 4.0)) {
            case 0: slot[k] = special(1.0); break;
            case 1: slot[k] = (real)(k == 0 ? between(-0.5, 1.5) : -(double)slot[k]); break;
            case 2: slot[k] = (real)((double)slot[k] * decade(-6.0, 6.0)); break;
            default: slot[k] = (real)(k == 0 ? between(0.0, 1.0) : sign() * decade(-20.0, 20.0)); break;
            }
            if (!all) break;
        }
    }
    if (nan_only) {   /* one entry of x, u, h or params non-finite */
        real *where[4];
        size_t sizes[4], n = 0, k;
        where[n] = c->x; sizes[n++] = NX;
        where[n] = &c->h; sizes[n++] = 1;
        where[n] = (real *)&c->p; sizes[n++] = NP;
        if (NU > 0) { where[n] = c->u; sizes[n++] = NU; }
        k = (size_t)(uniform() * (double)n) % n;
        where[k][(size_t)(uniform() * (double)sizes[k]) % sizes[k]] =
            chance(0.6) ? (chance(0.5) ? nan_value() : -nan_value()) : (real)(sign() * (double)INFINITY);
    }
    c->info_null = chance(0.2);
    c->alias = chance(0.2);
}

/* ---------------------------------------------------------------- the judge */
enum { V_NONFINITE, V_ENERGY, V_ACCEPTED, V_XNEXT, V_INFO, V_RC, V_KINDS };
static const char *const v_name[V_KINDS] = {"non-finite state returned >= 0", "energy gain beyond the bound",
                                             "bad input accepted (>= 0)", "x_next != x on error",
                                             "info reports events on error", "undocumented return code"};
static long v_count[V_KINDS];
static long printed;
static const call_t *current;
static long current_index = -1;

static void print_call(FILE *f, long k, const call_t *c)
{
    size_t i;
    int j;
    fprintf(f, "  call %ld: h = %a (%.9g)  info %s, x_next %s\n", k, (double)c->h, (double)c->h,
            c->info_null ? "NULL" : "given", c->alias ? "aliases x" : "separate");
    fprintf(f, "    x =");
    for (i = 0; i < NX; ++i) fprintf(f, " %a", (double)c->x[i]);
    fprintf(f, "   (");
    for (i = 0; i < NX; ++i) fprintf(f, " %.9g", (double)c->x[i]);
    fprintf(f, " )\n");
    if (NU > 0) {
        fprintf(f, "    u =");
        for (j = 0; j < NU; ++j) fprintf(f, " %a", (double)c->u[j]);
        fprintf(f, "\n");
    }
    fprintf(f, "    params =");
    for (i = 0; i < NP; ++i) fprintf(f, " %a", (double)((const real *)&c->p)[i]);
    fprintf(f, "\n");
}

#ifdef SANITIZE
static void on_death(void)
{
    if (current) {
        fprintf(stderr, "fuzz_step: the sanitizer stopped the run at this call:\n");
        print_call(stderr, current_index, current);
    }
}
#endif

static double energy(const params_t *p, const real x[NX]) { return (double)FN(_step_energy)(p, x); }

/* T + |V| at x: T = E(x) - E(q, 0), V = E(q, 0) */
static double energy_scale(const params_t *p, const real x[NX])
{
    real q[NX];
    int i;
    double v;
    for (i = 0; i < NX; ++i) q[i] = i < NQ ? x[i] : (real)0.0;
    v = energy(p, q);
    return fabs(energy(p, x) - v) + fabs(v);
}

static int inputs_bad(const call_t *c)
{
    size_t i;
    int j;
    for (i = 0; i < NX; ++i) if (!finite_bits(c->x[i])) return 1;
    for (j = 0; j < NU; ++j) if (!finite_bits(c->u[j])) return 1;
    for (i = 0; i < NP; ++i) if (!finite_bits(((const real *)&c->p)[i])) return 1;
    if (!finite_bits(c->h) || !(c->h > 0)) return 1;
#ifdef HAVE_H_MAX
    if ((double)c->h > H_MAX) return 1;
#endif
#ifdef HAVE_THETA_MAX
    for (i = 0; i < NQ; ++i) if (fabs((double)c->x[i]) > THETA_MAX) return 1;
#endif
#ifdef HAVE_OMEGA_MAX
    for (i = NQ; i < NX; ++i) if (fabs((double)c->x[i]) > OMEGA_MAX) return 1;
#endif
#ifdef HAVE_U_MAX
    for (j = 0; j < NU; ++j) if (fabs((double)c->u[j]) > U_MAX) return 1;
#endif
    return 0;
}

static int rc_documented(int rc)
{
    return (rc < 0 && rc >= RC_LOWEST) || (rc >= 0 && (rc & ~RC_WARNINGS) == 0);
}

static void violation(int kind, long k, const call_t *c, int rc, const real *xn, const char *detail)
{
    size_t i;
    ++v_count[kind];
    if (printed >= 40 || v_count[kind] > 8) return;
    ++printed;
    printf("VIOLATION %s: rc = %d%s%s\n", v_name[kind], rc, detail ? "; " : "", detail ? detail : "");
    print_call(stdout, k, c);
    printf("    x_next =");
    for (i = 0; i < NX; ++i) printf(" %a", (double)xn[i]);
    printf("   (");
    for (i = 0; i < NX; ++i) printf(" %.9g", (double)xn[i]);
    printf(" )\n");
}

static long calls, accepted, refused, shown, rc_count[16], given_up[2];   /* ERR_RESULT, ERR_ENERGY on valid input */
static const char *show_rc;   /* rc_count[rc + 8]: -8 .. 7 */

static void run_call(long k, call_t *c)
{
    real *x = malloc(sizeof(real) * NX), *xn, *u = NU > 0 ? malloc(sizeof(real) * NU) : NULL;
    params_t *p = malloc(sizeof *p);
    info_t *info = c->info_null ? NULL : malloc(sizeof *info);
    real xs[NX];
    int rc, j;
    size_t i;
    memcpy(x, c->x, sizeof(real) * NX);
    if (u) memcpy(u, c->u, sizeof(real) * NU);
    memcpy(p, &c->p, sizeof *p);
    xn = c->alias ? x : malloc(sizeof(real) * NX);
    if (!c->alias) memset(xn, 0x5a, sizeof(real) * NX);
    if (info) memset(info, 0x5a, sizeof *info);   /* whatever the caller left there */
    current = c;
    current_index = k;
#ifdef STEP_INPUTS
    rc = FN(_step)(p, x, u, c->h, xn, info);
#else
    rc = FN(_step)(p, x, c->h, xn, info);
#endif
    current = NULL;
    ++calls;
    if (rc >= -8 && rc <= 7) ++rc_count[rc + 8];
    if (show_rc && rc == atoi(show_rc) && shown < 6) {   /* FUZZ_SHOW_RC=-7: a few calls that returned -7 */
        ++shown;
        printf("rc %d:\n", rc);
        print_call(stdout, k, c);
    }
    for (i = 0; i < NX; ++i) xs[i] = xn[i];
    if (!rc_documented(rc)) violation(V_RC, k, c, rc, xs, NULL);
    if (rc >= 0) {
        int finite = 1;
        ++accepted;
        for (i = 0; i < NX; ++i) finite &= finite_bits(xs[i]);
        if (inputs_bad(c)) violation(V_ACCEPTED, k, c, rc, xs, "a non-finite or out-of-range input was accepted");
        if (!finite) {
            violation(V_NONFINITE, k, c, rc, xs, NULL);
        } else {
            const double e0 = energy(&c->p, c->x), e1 = energy(&c->p, xs);
            double scale = energy_scale(&c->p, c->x), s1 = energy_scale(&c->p, xs), work = 0.0, usum = 0.0, dq = 0.0;
            double bound;
            if (s1 > scale) scale = s1;
            for (j = 0; j < NU; ++j) usum += fabs((double)c->u[j]);
            for (i = 0; i < NQ; ++i) dq += fabs((double)xs[i] - (double)c->x[i]);
            work = usum * dq;   /* |sum_i Q_i dq_i| <= sum_j |u_j| sum_i |dq_i| for joint torques (|B_ij| <= 1) */
            bound = (ENERGY_REL + JUDGE_SLACK) * scale + ENERGY_ABS + work * (1.0 + 1e-6);
            if (ROUNDING > 0.0) {
                real z[NX];
                double turned = 0.0;
                for (i = 0; i < NX; ++i) z[i] = (real)0.0;
                for (i = 0; i < NQ; ++i) {
                    const double a = fabs((double)c->x[i]), b = fabs((double)xs[i]);
                    turned += a > b ? a : b;
                }
                bound += ROUNDING * (scale + fabs(energy(&c->p, z))) * turned;
            }
            if (finite_bits((real)e0) && finite_bits((real)e1) && e1 - e0 > bound) {
                char detail[160];
                snprintf(detail, sizeof detail, "E %.9g -> %.9g J: gain %.3g J > bound %.3g J", e0, e1, e1 - e0, bound);
                violation(V_ENERGY, k, c, rc, xs, detail);
            } else if (!finite_bits((real)e1) && finite_bits((real)e0)) {
                violation(V_ENERGY, k, c, rc, xs, "the energy of the result is not finite");
            }
        }
    } else {
        ++refused;
        if ((rc == -7 || rc == -8) && c->params_default && !inputs_bad(c)) {
            /* not a violation (the contract allows both), but a call a controller cannot advance */
            if (given_up[rc + 8]++ < 3) {
                printf("NOTE rc %d on in-range inputs and default params:\n", rc);
                print_call(stdout, k, c);
            }
        }
        if (memcmp(xs, c->x, sizeof(real) * NX) != 0) violation(V_XNEXT, k, c, rc, xs, NULL);
        if (info && (info->impacts != 0 || info->separations != 0)) {
            char detail[96];
            snprintf(detail, sizeof detail, "info: %d impacts, %d separations", info->impacts, info->separations);
            violation(V_INFO, k, c, rc, xs, detail);
        }
    }
    free(x);
    if (!c->alias) free(xn);
    free(u);
    free(p);
    free(info);
}

static int summary(const char *what)
{
    long total = 0;
    int i;
    for (i = 0; i < V_KINDS; ++i) total += v_count[i];
    for (i = 0; i < 16; ++i) {
        if (!rc_count[i]) continue;
#ifdef HAVE_STRERROR
        printf("  rc %d (%s): %ld calls\n", i - 8, FN(_step_strerror)(i - 8), rc_count[i]);
#else
        printf("  rc %d: %ld calls\n", i - 8, rc_count[i]);
#endif
    }
    for (i = 0; i < V_KINDS; ++i)
        if (v_count[i]) printf("  %ld calls: %s\n", v_count[i], v_name[i]);
    printf("  in-range inputs with default params refused: %ld with ERR_RESULT (-7), %ld with ERR_ENERGY (-8)\n",
           given_up[1], given_up[0]);
    printf("SUMMARY %s: calls=%ld accepted=%ld refused=%ld violations=%ld nonfinite=%ld energy=%ld accepted_bad=%ld "
           "xnext=%ld info=%ld rc=%ld given_up_result=%ld given_up_energy=%ld\n", what, calls, accepted, refused, total,
           v_count[V_NONFINITE], v_count[V_ENERGY], v_count[V_ACCEPTED], v_count[V_XNEXT], v_count[V_INFO], v_count[V_RC],
           given_up[1], given_up[0]);
    return total ? 1 : 0;
}

/* ---------------------------------------------------------------- NULL arguments, each in a child */
static int null_case(int which)
{
    /* which: bit 0 p, bit 1 x, bit 2 x_next, bit 3 u NULL */
    params_t p;
    real x[NX], xn[NX];
    real u[NU > 0 ? NU : 1];
    info_t info;
    int i, rc;
    FN(_step_params_default)(&p);
    for (i = 0; i < NX; ++i) xn[i] = x[i] = (real)x0_scene[i];
    for (i = 0; i < (NU > 0 ? NU : 1); ++i) u[i] = (real)0.0;
    info.impacts = 7;
#ifdef STEP_INPUTS
    rc = FN(_step)((which & 1) ? NULL : &p, (which & 2) ? NULL : x, (which & 8) ? NULL : u, (real)1e-3,
                   (which & 4) ? NULL : xn, &info);
#else
    rc = FN(_step)((which & 1) ? NULL : &p, (which & 2) ? NULL : x, (real)1e-3, (which & 4) ? NULL : xn, &info);
#endif
    (void)u;
    if (rc != RC_ERR_NULL) return 3;
    if (!(which & 2) && !(which & 4) && memcmp(x, xn, sizeof x) != 0) return 4;
    if (info.impacts != 0) return 5;
    return 0;
}

static int run_null(void)
{
    const int last = NU > 0 ? 16 : 8;
    int which, bad = 0;
    for (which = 1; which < last; ++which) {
        pid_t pid;
        int status = 0;
        fflush(stdout);
        pid = fork();
        if (pid == 0) _exit(null_case(which));
        waitpid(pid, &status, 0);
        ++calls;
        {
            const char *what = WIFSIGNALED(status) ? "crashed (signal)"
                               : WEXITSTATUS(status) == 0 ? "ok"
                               : WEXITSTATUS(status) == 3 ? "wrong return code (not ERR_NULL)"
                               : WEXITSTATUS(status) == 4 ? "x_next != x"
                               : WEXITSTATUS(status) == 5 ? "info reports events"
                               : "crashed (sanitizer report above)";
            printf("NULL %s%s%s%s: %s\n", (which & 1) ? "p " : "", (which & 2) ? "x " : "",
                   (which & 4) ? "x_next " : "", (which & 8) ? "u " : "", what);
            if (WIFSIGNALED(status) || WEXITSTATUS(status) != 0) ++bad;
        }
    }
    printf("SUMMARY null: calls=%ld violations=%d\n", calls, bad);
    return bad ? 1 : 0;
}

int main(int argc, char **argv)
{
    long n, k, first = 0, last;
    uint64_t seed;
    int nan_only = 0, plausible = 0, a = 1;
    call_t c;
#ifdef SANITIZE
    __sanitizer_set_death_callback(on_death);
#endif
    setvbuf(stdout, NULL, _IOLBF, 0);
    show_rc = getenv("FUZZ_SHOW_RC");
    if (argc >= 2 && strcmp(argv[1], "null") == 0) return run_null();
    if (argc >= 2 && strcmp(argv[1], "nan") == 0) { nan_only = 1; a = 2; }
    if (argc >= 2 && strcmp(argv[1], "plausible") == 0) { plausible = 1; a = 2; }
    if (argc < a + 2) {
        fprintf(stderr, "usage: %s [nan] SEED CALLS [FIRST [LAST]] | %s null\n", argv[0], argv[0]);
        return 2;
    }
    seed = strtoull(argv[a], NULL, 10);
    n = strtol(argv[a + 1], NULL, 10);
    last = n;
    if (argc > a + 2) first = strtol(argv[a + 2], NULL, 10);
    if (argc > a + 3) last = strtol(argv[a + 3], NULL, 10);
    rng_state = seed;
    for (k = 0; k < n && k < last; ++k) {
        if (plausible) draw_plausible(&c); else draw(&c, nan_only);   /* the sequence is the seed's whatever is run: call k is the same in every run */
        if (k >= first) run_call(k, &c);
    }
    printf("build %s (%s, nx %d, nu %d, %d params fields, max_events %d), seed %llu%s%s\n", STEP_H, IS_FLOAT ? "float" : "double",
           NX, NU, (int)NP, MAX_EVENTS, (unsigned long long)seed, nan_only ? ", non-finite inputs only" : "",
           plausible ? ", a controller's calls only" : "");
    return summary(nan_only ? "nan" : plausible ? "plausible" : "random");
}
