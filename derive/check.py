"""Compare what the toolkit derives with the paper's printed equations (``derive --check``).

Each row: equation number, what it is, verdict. Every comparison starts with a numeric pre-check:
derived - printed at ``POINTS`` seeded random points (sensible parameter ranges, states near and away
from contact), with 30 digits, relative to the size of the terms. A clear discrepancy is at once

- ``differs: ...`` with the largest discrepancy and the point where it occurs.

Only a form that passes the numeric check goes on to a symbolic proof, simplify(derived - printed) == 0,
under a wall budget of ``PROOF_BUDGET_S`` per row:

- ``identical``: proven;
- ``identical after fixing misprint: ...``: only the documented correction agrees, and is proven;
- ``identical numerically ...``: agrees at every point but the proof did not finish within the budget
  (or simplify did not reach 0): evidence, not a proof, and counted apart.

Rows whose numbers the toolkit computes by float code as well (restitution's chi, c, xi, I, duration,
which ``derive/model.py`` bakes into the scenes) also compare that code with the printed form.

The restitution rows (eqs 17-18, 30-31, 33) are printed for xi < 1 only, while the toolkit emits and uses every
branch: they are also checked at critical damping and in the overdamped range (``continuations``) against the
printed form's analytic continuation, for the emitted forms (chi, the duration, the inverse xi(chi)) and the
float code. The branches derived by dsolve (``restitution.critically_damped``, ``overdamped``), which nothing
emits, are compared with the emitted form in tests/derive/test_restitution.py instead: deriving them costs
~1.9 s, against a whole check of ~3 s.
"""

from __future__ import annotations

import math
import multiprocessing
import random
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import mpmath
import sympy as sp

from . import contact, energies, paper, restitution
from . import symbols as s
from .geometry import Geometry, Link
from .lagrange import EquationsOfMotion, double_pendulum

#: the paper's links: uniform rods (COM at l/2, inertia m l^2/12), stopper at theta2 = theta1
UNIFORM = {s.d1: s.l1 / 2, s.d2: s.l2 / 2, s.J1: s.m1 * s.l1**2 / 12, s.J2: s.m2 * s.l2**2 / 12,
           s.phi_s: 0}

IDENTICAL = "identical"
FIXED = "identical after fixing misprint"
NUMERIC = "identical numerically"
DIFFERS = "differs"

#: wall-clock budget of one row's symbolic proof [s]; the slowest proof of the correct derivation
#: takes ~1 s on an idle core, so 5 s leaves room for a loaded machine
PROOF_BUDGET_S = 5.0
#: sample points per comparison, half near contact (r delta, r T_ct in [-2, 2]), half away from it
POINTS = 16
SEED = 13
#: working precision of the numeric check [digits]: equal forms then agree to ~1e-25 of their terms
DIGITS = 30
#: |derived - printed| above this fraction of the terms' size is a difference. A wrong term changes
#: the sum by O(its size) ~ 1e-3..1 of the total at these points; rounding at 30 digits is ~1e-28
TOLERANCE = 1e-12
#: the float code (restitution.report, chi_of_xi, inertia_of) is double precision with a bisection
#: to 1e-15 in xi; 1e-9 relative is far above that and far below any wrong factor
FLOAT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Row:
    number: str
    what: str
    verdict: str
    detail: str = ""

    @property
    def ok(self) -> bool:
        return not self.verdict.startswith(DIFFERS)

    @property
    def numeric_only(self) -> bool:
        """Agrees numerically but the symbolic proof did not finish within the budget."""
        return self.verdict.startswith(NUMERIC)


# -- numeric pre-check ---------------------------------------------------------------------------

def _uniform(lo: float, hi: float) -> Callable[[random.Random], float]:
    return lambda rng: rng.uniform(lo, hi)


#: sample ranges by symbol name. Every term of the equations is then O(0.01..100): the spring and
#: switch terms are comparable with the inertial and gravity terms instead of swamping them (the
#: paper's k = 1e12 would), and the switches are evaluated in their transition as well as saturated.
RANGES: dict[str, Callable[[random.Random], float]] = {
    "m1": _uniform(0.05, 2.0), "m2": _uniform(0.05, 2.0), "l1": _uniform(0.1, 1.5),
    "l2": _uniform(0.1, 1.5), "l21": _uniform(0.1, 1.5), "g": _uniform(1.0, 20.0),
    "phi_s": _uniform(-0.5, 0.5), "k": _uniform(0.5, 5.0), "c": _uniform(0.1, 2.0), "r": _uniform(1.0, 3.0),
    "alpha1": _uniform(-3.0, 3.0), "alpha2": _uniform(-3.0, 3.0), "u1": _uniform(-1.0, 1.0),
    "u2": _uniform(-1.0, 1.0), "phi": _uniform(-0.5, 0.5), "phi_d": _uniform(-3.0, 3.0),
    "phi_dd": _uniform(-3.0, 3.0), "xi": _uniform(0.05, 0.95), "chi": _uniform(0.05, 0.95),
    "I_eff": _uniform(0.01, 2.0), "omega": _uniform(0.1, 5.0), "tau": _uniform(0.0, 3.0),
    "r_m": _uniform(0.2, 5.0), "r_l": _uniform(0.2, 5.0), "t_c": _uniform(0.1, 3.0),
    "phid_c": _uniform(0.1, 5.0),
}


@cache
def sample_points(n: int = POINTS, seed: int = SEED) -> tuple[dict[str, float], ...]:
    """n points with a value for every name in RANGES and the state (theta, omega, d, J).

    Even points are near contact: r delta and r T_ct uniform in [-2, 2] (both switches in their
    transition, either sign); odd points are away from it: delta in [-1.5, 1.5], d(delta)/dt in [-3, 3]."""
    rng = random.Random(seed)
    points = []
    for i in range(n):
        p = {name: draw(rng) for name, draw in sorted(RANGES.items())}
        for j in ("1", "2"):
            p["d" + j] = rng.uniform(0.2, 0.8) * p["l" + j]
            p["J" + j] = rng.uniform(0.0, 1 / 6) * p["m" + j] * p["l" + j] ** 2
        if i % 2 == 0:
            delta = rng.uniform(-2, 2) / p["r"]
            rate = (rng.uniform(-2, 2) / p["r"] - p["k"] * delta) / p["c"]
        else:
            delta, rate = rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)
        p["theta1"], p["omega1"] = rng.uniform(-math.pi, math.pi), rng.uniform(-3, 3)
        p["theta2"] = p["theta1"] + delta  # the paper's rows have phi_s = 0
        p["omega2"] = p["omega1"] + rate
        points.append(p)
    return tuple(points)


def _concrete(expr: sp.Expr) -> sp.Expr:
    """Undefined functions (the exact Heaviside U of eqs 7-8) become fixed generic functions: an
    identity in U holds for any U, and a smooth asymmetric one tells U(x) from U(-x) and from 1."""
    undefined = sorted({f.func for f in expr.atoms(sp.core.function.AppliedUndef)}, key=str)
    for index, func in enumerate(undefined):
        expr = expr.replace(func, lambda x, i=index: (1 + sp.tanh(x + sp.Rational(i, 3))) / 2)
    return expr


@dataclass(frozen=True)
class Discrepancy:
    """The largest |a - b| over the sample points, absolute and relative to the terms' size."""

    relative: float
    absolute: float
    point: dict[str, float]

    @property
    def clear(self) -> bool:
        return not self.relative <= TOLERANCE  # nan counts as clear

    def describe(self) -> str:
        where = ", ".join(f"{name}={value:.4g}" for name, value in self.point.items())
        return f"largest |derived - printed| = {self.absolute:.3g} ({self.relative:.3g} of the terms) at {where}"


def _fallback(symbol: sp.Symbol, index: int) -> float:
    """A value for a symbol outside RANGES (e.g. a test's x): seeded by its name and the point, in
    [0.1, 2] if it is declared positive, else in [-2, 2]."""
    rng = random.Random(f"{SEED}:{symbol.name}:{index}")
    return rng.uniform(0.1, 2.0) if symbol.is_positive else rng.uniform(-2.0, 2.0)


class _Evaluator:
    """value(point) and the sum of |terms| of one expression, lambdified for mpmath."""

    def __init__(self, expr: sp.Expr):
        expr = _concrete(sp.sympify(expr))
        self.symbols = tuple(sorted(expr.free_symbols, key=lambda x: x.name))
        self.names = tuple(x.name for x in self.symbols)
        self._f = sp.lambdify(self.symbols, [expr, *sp.Add.make_args(expr)], modules="mpmath",
                              docstring_limit=0)

    def __call__(self, point: dict[str, float], index: int = 0) -> tuple[object, object]:
        with mpmath.workdps(DIGITS):
            values = (point[x.name] if x.name in point else _fallback(x, index) for x in self.symbols)
            out = self._f(*(mpmath.mpf(v) for v in values))
            return out[0], sum(abs(t) for t in out[1:])


def discrepancy(a: sp.Expr, b: sp.Expr) -> Discrepancy:
    """The largest discrepancy between a and b over ``sample_points()``, both evaluated with
    ``DIGITS`` digits; relative to |terms of a| + |terms of b| at the same point."""
    fa, fb = _Evaluator(a), _Evaluator(b)
    used = sorted(set(fa.symbols) | set(fb.symbols), key=lambda x: x.name)
    worst = Discrepancy(0.0, 0.0, {})
    for index, point in enumerate(sample_points()):
        where = {x.name: point.get(x.name, _fallback(x, index)) for x in used}
        try:
            va, sa = fa(point, index)
        except (ZeroDivisionError, ValueError):
            va = None
        try:
            vb, sb = fb(point, index)
        except (ZeroDivisionError, ValueError):
            vb = None
        if va is None and vb is None:
            continue
        if va is None or vb is None:
            return Discrepancy(math.inf, math.inf, where)
        absolute = float(abs(va - vb))
        scale = float(sa + sb)
        relative = absolute / scale if scale > 0 else absolute
        if not relative <= worst.relative:
            worst = Discrepancy(relative, absolute, where)
    return worst


# -- symbolic proof under a budget ---------------------------------------------------------------

def _exp_as_tanh(expr: sp.Expr) -> sp.Expr:
    """exp(z) = (1 + tanh(z/2)) / (1 - tanh(z/2)), tanh arguments expanded: the logistic and the
    tanh forms of a switch become the same rational function of one tanh atom."""
    expr = expr.replace(sp.exp, lambda z: (1 + sp.tanh(z / 2)) / (1 - sp.tanh(z / 2)))
    return expr.replace(sp.tanh, lambda z: sp.tanh(sp.expand(z)))


def _canonical_acos(expr: sp.Expr) -> sp.Expr:
    """acos(y) = pi - acos(-y): keep whichever of y, -y sorts first, so both sides agree."""
    def pick(y: sp.Expr) -> sp.Expr:
        y, neg = sp.expand(y), sp.expand(-y)
        return sp.acos(y) if sp.default_sort_key(y) <= sp.default_sort_key(neg) else sp.pi - sp.acos(neg)
    return expr.replace(sp.acos, pick)


def _is_zero(diff: sp.Expr) -> bool:
    """simplify(diff) == 0, helped by two exact identities (logistic = tanh form, acos reflection)
    so that the cheap steps decide most rows."""
    if sp.expand(diff) == 0:
        return True
    if diff.has(sp.tanh):
        rational = _exp_as_tanh(diff)
        atoms = {a: sp.Dummy() for a in rational.atoms(sp.tanh, sp.sin, sp.cos)}
        numerator, _ = sp.fraction(sp.together(rational.xreplace(atoms)))
        if sp.expand(numerator) == 0:
            return True
    elif diff.has(sp.sin, sp.cos) and _trig_polynomial_zero(diff):
        return True
    return sp.simplify(_canonical_acos(diff)) == 0


def _trig_polynomial_zero(diff: sp.Expr) -> bool:
    """Angle sums expanded and sin^2 = 1 - cos^2: decides the energy and Lagrangian rows (eqs 1-3)
    in milliseconds, where simplify takes ~1 s each."""
    def reduce(power: sp.Pow) -> sp.Expr:
        n = int(power.exp)
        return (1 - sp.cos(power.base.args[0]) ** 2) ** (n // 2) * power.base ** (n % 2)

    expanded = sp.expand(sp.expand_trig(diff))
    expanded = expanded.replace(
        lambda e: e.is_Pow and isinstance(e.base, sp.sin) and e.exp.is_Integer and e.exp > 1, reduce)
    return sp.expand(expanded) == 0


class _OutOfBudget(BaseException):
    """Raised by the alarm; a BaseException so that SymPy's ``except Exception`` does not eat it."""


def _with_alarm(fn: Callable[[], bool], seconds: float) -> bool | None:
    """fn() in the main thread, interrupted by SIGALRM after ``seconds``; None if interrupted.
    The timer repeats every 0.25 s until disarmed, in case a bare ``except`` swallows one alarm;
    an outer timer (e.g. a test runner's) is restored with its remaining time."""
    state = {"armed": True}

    def alarm(signum, frame):
        if state["armed"]:
            raise _OutOfBudget

    previous = signal.signal(signal.SIGALRM, alarm)
    outer, _ = signal.setitimer(signal.ITIMER_REAL, seconds, 0.25)
    start = time.monotonic()
    try:
        try:
            return fn()
        finally:
            state["armed"] = False
    except _OutOfBudget:
        return None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if outer:
            signal.setitimer(signal.ITIMER_REAL, max(outer - (time.monotonic() - start), 1e-3))


def _in_child(fn: Callable[[], bool], seconds: float) -> bool | None:
    """fn() in a forked child, killed after ``seconds`` (off the main thread, where no alarm can be
    delivered); None if killed or crashed."""
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=lambda: send.send(bool(fn())), daemon=True)
    child.start()
    send.close()
    try:
        return receive.recv() if receive.poll(seconds) else None
    except EOFError:
        return None
    finally:
        if child.is_alive():
            child.kill()
        child.join()


def prove(a: sp.Expr, b: sp.Expr, budget: float | None = PROOF_BUDGET_S) -> bool | None:
    """True if simplify(a - b) == 0 within ``budget`` seconds (None: no limit), False if simplify
    finished with something else, None if the budget ran out."""
    diff = sp.sympify(a) - sp.sympify(b)
    if budget is None:
        return _is_zero(diff)
    can_alarm = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    return (_with_alarm if can_alarm else _in_child)(lambda: _is_zero(diff), budget)


@dataclass(frozen=True)
class Comparison:
    """status: IDENTICAL (proven), NUMERIC (agrees at every point, not proven) or DIFFERS."""

    status: str
    discrepancy: Discrepancy
    note: str = ""


def compare(a: sp.Expr, b: sp.Expr, budget: float | None = PROOF_BUDGET_S) -> Comparison:
    """Numeric pre-check, then (only if it passes) the symbolic proof under ``budget``."""
    found = discrepancy(a, b)
    if found.clear:
        return Comparison(DIFFERS, found)
    proof = prove(a, b, budget)
    if proof:
        return Comparison(IDENTICAL, found)
    note = (f"symbolic proof not completed within {budget:g} s" if proof is None
            else "simplify did not reduce the difference to 0")
    return Comparison(NUMERIC, found, f"{note}; largest relative discrepancy {found.relative:.1e} "
                                      f"at {POINTS} points")


def same(a: sp.Expr, b: sp.Expr, budget: float | None = PROOF_BUDGET_S) -> bool:
    """a and b are proven identical (a numeric difference answers False at once)."""
    return compare(a, b, budget).status == IDENTICAL


@cache
def _eom() -> EquationsOfMotion:
    return double_pendulum()


def _emitted(expr: sp.Expr) -> sp.Expr:
    """An expression in the gap atoms DELTA, DELTA_RATE (the form code generation emits) with the
    gap put back, in the paper's setting."""
    return expr.subs(dict(contact.gap_definitions())).subs(UNIFORM)


def _residual(blocks: contact.ContactBlocks | None, step: contact.Step, atoms: bool = False) -> sp.Matrix:
    """M a + h - Q_ct; with ``atoms`` Q_ct is built as it is emitted (gap atoms), then expanded."""
    forces = None if blocks is None else contact.contact_forces(blocks, step, atoms=atoms)
    if forces is not None and atoms:
        forces = forces.subs(dict(contact.gap_definitions()))
    return _eom().residual(forces).subs(UNIFORM)


NO_CUT = contact.ContactBlocks(switch=True, damping=True, adhesion_cut=False)
FULL = contact.ContactBlocks(switch=True, damping=True, adhesion_cut=True)
CUT_ONLY = contact.ContactBlocks(switch=False, damping=True, adhesion_cut=True)


def _xi_from_scaling() -> sp.Expr:
    """Eq 19 from the nondimensionalisation: c/I = 2 xi omega0 with omega0 = sqrt(k/I)."""
    return sp.solve(sp.Eq(s.c / s.I_eff, 2 * s.xi * sp.sqrt(s.k / s.I_eff)), s.xi)[0]


def _inertia_in_ratios() -> sp.Expr:
    """I / (m2 l1^2) with m1 = r_m m2, l1 = r_l l2: must depend on r_m, r_l alone (eq 21)."""
    inertia = restitution.effective_inertia(_eom()).subs(UNIFORM)
    scaled = inertia.subs({s.m1: paper.r_m * s.m2, s.l1: paper.r_l * s.l2})
    return sp.simplify(scaled / (s.m2 * (paper.r_l * s.l2) ** 2))


def derived_expressions() -> dict[str, Callable[[], sp.Expr]]:
    """Our derivation of each printed equation, in the paper's setting (uniform rods, phi_s = 0)."""
    heav = paper.U
    dt = lambda: sp.sqrt(s.I_eff / s.k) * restitution.underdamped().tau_c
    chi = lambda: restitution.underdamped().chi
    inertia = lambda: restitution.effective_inertia(_eom()).subs(UNIFORM)
    return {
        "1a": lambda: energies.kinetic_energy().subs(UNIFORM),
        "1b": lambda: energies.potential_energy().subs(UNIFORM),
        "2": lambda: _eom().lagrangian.subs(UNIFORM),
        "3": lambda: _eom().lagrangian.subs(UNIFORM),
        "5": lambda: _residual(None, heav)[0],
        "6": lambda: _residual(None, heav)[1],
        "7": lambda: _residual(NO_CUT, heav)[0],
        "8": lambda: _residual(NO_CUT, heav)[1],
        "9": lambda: _emitted(contact.contact_switch(NO_CUT, atoms=True)),
        "10": lambda: _residual(NO_CUT, contact.smooth_heaviside)[0],
        "11": lambda: _residual(NO_CUT, contact.smooth_heaviside)[1],
        # eqs 12-16 in the form that is emitted (gap atoms), so a slip there shows here
        "12": lambda: _emitted(contact.contact_torque(FULL, atoms=True)),
        "13": lambda: -_emitted(contact.contact_torque(FULL, atoms=True)),
        "14": lambda: _emitted(contact.contact_switch(CUT_ONLY, atoms=True)),
        "15": lambda: _residual(FULL, contact.smooth_heaviside, atoms=True)[0],
        "16": lambda: _residual(FULL, contact.smooth_heaviside, atoms=True)[1],
        "17": chi,
        "18": dt,
        "19": restitution.damping_ratio,
        "20": inertia,
        "21": _inertia_in_ratios,
        "26": lambda: restitution.reduced_equations(_eom()).subs(UNIFORM)[0],
        "27": lambda: restitution.reduced_equations(_eom()).subs(UNIFORM)[1],
        "28": lambda: restitution.reduced_oscillator(_eom()).subs(sp.Symbol("phi_d", real=True), paper.phi_d)
        .subs(sp.Symbol("phi_dd", real=True), paper.phi_dd),
        "29": inertia,
        "30": dt,
        "31": lambda: s.omega_in * chi(),
        "32": _xi_from_scaling,
        "33": chi,
    }


def _paper_rods(point: dict[str, float]) -> Geometry:
    return Geometry(Link.uniform_rod(point["m1"], point["l1"], "upper"),
                    Link.uniform_rod(point["m2"], point["l2"], "lower"))


def _chi_value(point: dict[str, float]) -> tuple[float, dict[str, float]]:
    return restitution.chi_of_xi(point["xi"]), {"xi": point["xi"]}


def _duration_value(point: dict[str, float]) -> tuple[float, dict[str, float]]:
    rep = restitution.report(_paper_rods(point), point["k"], chi=restitution.chi_of_xi(point["xi"]))
    return rep.duration, {"I_eff": rep.inertia, "k": point["k"], "xi": rep.xi}


def _xi_from_c_value(point: dict[str, float]) -> tuple[float, dict[str, float]]:
    rep = restitution.report(_paper_rods(point), point["k"], c=point["c"])
    return rep.xi, {"c": point["c"], "k": point["k"], "I_eff": rep.inertia}


def _c_from_chi_value(point: dict[str, float]) -> tuple[float, dict[str, float]]:
    """The c that derive/model.py bakes for a scene given by chi: the printed xi at that c must be
    the xi that gives chi."""
    xi = point["xi"]
    rep = restitution.report(_paper_rods(point), point["k"], chi=restitution.chi_of_xi(xi))
    return xi, {"c": rep.c, "k": point["k"], "I_eff": rep.inertia}


def _inertia_value(point: dict[str, float]) -> tuple[float, dict[str, float]]:
    return restitution.inertia_of(_paper_rods(point)), {n: point[n] for n in ("m1", "m2", "l1", "l2")}


def implementations() -> dict[str, Callable[[dict[str, float]], tuple[float, dict[str, float]]]]:
    """The float code behind some rows: point -> (its value, the values at which the printed form
    must give the same). Only physically valid points are used (xi < 1 where the print assumes it)."""
    return {"17": _chi_value, "33": _chi_value, "18": _duration_value, "30": _duration_value,
            "19": _xi_from_c_value, "32": _c_from_chi_value, "20": _inertia_value, "29": _inertia_value}


def float_discrepancy(form: sp.Expr, value: Callable[[dict[str, float]], tuple[float, dict[str, float]]],
                      ) -> Discrepancy:
    """The largest relative difference between float code and a printed form over the sample points."""
    evaluate = _Evaluator(form)
    worst = Discrepancy(0.0, 0.0, {})
    for point in sample_points():
        ours, at = value(point)
        printed, _ = evaluate({**point, **at})
        absolute = abs(ours - float(printed))
        relative = absolute / max(abs(ours), abs(float(printed)), 1e-300)
        if not relative <= worst.relative:
            worst = Discrepancy(relative, absolute, at)
    return worst


# -- beyond the printed range: the critically and overdamped continuations of eqs 17-18 --------------

#: damping ratios of the continuation check: both sides of the emitted series band |xi^2 - 1| <= 1e-3 and inside
#: it, critical damping, and the overdamped branch past chi = 1e-3 (xi = 15.7, the reproduction's "chi = 0")
CONTINUATION_XI = (0.9996, 0.99995, 1.0, 1.00005, 1.0004, 1.0006, 1.01, 1.2, 2.0, 5.0, 15.7, 40.0)
#: the emitted inverse xi(chi) is checked in the printed range too (nothing else compares it with the paper)
INVERSE_XI = (0.02, 0.3, 0.7, *CONTINUATION_XI)
#: the printed forms are evaluated at xi + i CONTINUATION_EPS (``continued``); their real part is then off by
#: O(eps^2) ~ 1e-24 relative, far below ``TOLERANCE``
CONTINUATION_EPS = 1e-12
#: the values of the other symbols of the printed forms (I_eff, k, omega_in by name): generic, O(1), not special
CONTINUATION_AT = {"I_eff": 0.37, "k": 2.9, "omega": 1.7}


def continued(form: sp.Expr, xi: float, at: dict[str, float] = CONTINUATION_AT) -> mpmath.mpf:
    """A printed restitution form (written for xi < 1) at any xi >= 0, as its analytic continuation.

    Eqs 17-18 depend on xi through F(u) = acos(1 + 2u) / sqrt(-u), u = xi^2 - 1 (times xi or sqrt(I/k)): F is
    analytic for |u| < 1 (the zero of sqrt(-u) at u = 0 cancels acos's) and along u > 0, where it is
    acosh(1 + 2u) / sqrt(u) = 2 asinh(sqrt u) / sqrt u. The printed expression, with the principal branches of
    acos and sqrt, is analytic in the upper half u-plane (both cuts lie on the real axis at u > 0) and equal to
    F on -1 < u < 0, so it equals F there; at xi + i eps (u + 2 i xi eps) its real part is F(u) + O(eps^2).
    Physically the same holds: the contact force's first zero is a simple root that moves analytically with xi
    through xi = 1, so chi and tau_c continue analytically into the overdamped range (the continuation is
    checked against an integration of psi'' + 2 xi psi' + psi = 0 in tests/derive)."""
    symbols = sorted(form.free_symbols, key=lambda x: x.name)
    f = sp.lambdify(symbols, form, modules="mpmath")
    with mpmath.workdps(DIGITS):
        args = [mpmath.mpc(xi, CONTINUATION_EPS) if x.name == "xi" else mpmath.mpf(at[x.name]) for x in symbols]
        return mpmath.re(f(*args))


@dataclass(frozen=True)
class Continuation:
    """The worst disagreement of the forms the toolkit uses beyond xi < 1 with the printed form continued."""

    relative: float
    absolute: float = 0.0
    form: str = ""
    xi: float = math.nan
    tolerance: float = TOLERANCE

    @property
    def ok(self) -> bool:
        return self.relative <= self.tolerance  # nan is not ok

    def describe(self) -> str:
        return (f"{self.form} disagrees with the printed form (continued analytically to xi >= 1): "
                f"largest |ours - printed| = {self.absolute:.3g} ({self.relative:.3g} relative) at "
                f"xi={self.xi:.6g}")


def _symbolic(expr: sp.Expr, at: dict[str, float] = CONTINUATION_AT) -> Callable[[float], object]:
    """xi -> expr at xi (real, ``DIGITS`` digits), the other symbols at ``at``."""
    symbols = sorted(expr.free_symbols, key=lambda x: x.name)
    f = sp.lambdify(symbols, expr, modules="mpmath")

    def value(xi: float):
        with mpmath.workdps(DIGITS):
            return f(*(mpmath.mpf(xi) if x.name == "xi" else mpmath.mpf(at[x.name]) for x in symbols))
    return value


def _float_chi(xi: float) -> float:
    return restitution.chi_of_xi(xi)


def _float_duration(xi: float) -> float:
    """The duration ``restitution.report_at`` gives at I_eff, k and the chi of xi (the bisection to xi included)."""
    at = CONTINUATION_AT
    return restitution.report_at(at["I_eff"], at["k"], chi=restitution.chi_of_xi(xi)).duration


def _emitted_inverse(chi: object) -> object:
    """xi from chi by the emitted Newton steps (``restitution.damping_ratio_steps``), with ``DIGITS`` digits."""
    with mpmath.workdps(DIGITS):
        return _inverse()(mpmath.mpf(chi))


@cache
def _inverse() -> Callable:
    """The emitted definitions as one mpmath function of chi: lambdify prints them as its own common
    subexpressions, in their order, so the steps are neither expanded into each other nor printed one by one."""
    steps = restitution.damping_ratio_steps()
    return sp.lambdify([s.chi], steps[-1][0], modules="mpmath", cse=lambda expr: (list(steps), expr))


def _worst(printed: sp.Expr, forms: dict[str, tuple[Callable[[float], object], float]]) -> Continuation:
    """The largest relative difference of each form (name -> (xi -> value, tolerance)) from ``printed`` continued,
    over ``CONTINUATION_XI``; the first form out of its tolerance, else the worst relative to its tolerance."""
    worst = Continuation(0.0)
    for name, (value, tolerance) in forms.items():
        for xi in CONTINUATION_XI:
            reference = continued(printed, xi)
            try:
                with mpmath.workdps(DIGITS):
                    ours = value(xi)
                    absolute = float(abs(ours - reference))
            except (ZeroDivisionError, ValueError, TypeError, OverflowError):
                absolute = math.inf
            relative = absolute / float(abs(reference)) if reference != 0 else absolute
            found = Continuation(relative, absolute, name, xi, tolerance)
            if not found.ok:
                return found
            if found.relative / tolerance > worst.relative / worst.tolerance:
                worst = found
    return worst


def chi_continuation(printed: sp.Expr) -> Continuation:
    """Eqs 17/33 continued: the emitted chi(xi) and the float code; the emitted inverse xi(chi), at the continued
    chi, must give back xi."""
    found = _worst(printed, {
        "the emitted chi(xi) (restitution.restitution)": (_symbolic(restitution.restitution()), TOLERANCE),
        "the float code (restitution.chi_of_xi)": (_float_chi, FLOAT_TOLERANCE)})
    if not found.ok:
        return found
    inverse = Continuation(0.0)
    for xi in INVERSE_XI:
        try:
            back = _emitted_inverse(continued(printed, xi))
            relative = float(abs(back - xi)) / xi
        except (ZeroDivisionError, ValueError, TypeError, OverflowError):
            relative = math.inf
        inverse = max(inverse, Continuation(relative, relative * xi, "the emitted inverse xi(chi) "
                                            "(restitution.damping_ratio_steps) at the printed chi(xi)", xi,
                                            FLOAT_TOLERANCE), key=lambda c: c.relative)
    return found if inverse.ok else inverse


def duration_continuation(printed: sp.Expr) -> Continuation:
    """Eqs 18/30 continued: the emitted sqrt(I/k) tau_c(xi) and the float code's duration."""
    return _worst(printed, {
        "the emitted impact duration (restitution.impact_duration)": (_symbolic(restitution.impact_duration()),
                                                                     TOLERANCE),
        "the float code (restitution.report_at)": (_float_duration, FLOAT_TOLERANCE)})


def separation_continuation(printed: sp.Expr) -> Continuation:
    """Eq 31 continued: omega_in times the emitted chi."""
    return _worst(printed, {
        "the emitted separation speed omega_in chi(xi)": (_symbolic(s.omega_in * restitution.restitution()),
                                                          TOLERANCE)})


def continuations() -> dict[str, Callable[[sp.Expr], Continuation]]:
    """The rows printed for xi < 1 whose forms the toolkit also uses at xi >= 1."""
    return {"17": chi_continuation, "18": duration_continuation, "30": duration_continuation,
            "31": separation_continuation, "33": chi_continuation}


def check_equation(eq: paper.PaperEquation, derived: sp.Expr, budget: float | None = PROOF_BUDGET_S,
                   implementation: Callable | None = None,
                   continuation: Callable[[sp.Expr], Continuation] | None = None) -> Row:
    """One row: the numeric pre-check decides 'differs' at once; the symbolic proof only runs on a
    form that agrees at every sample point. ``implementation`` (see ``implementations``) is float code
    that must agree with the matching form too; ``continuation`` (see ``continuations``) compares what the
    toolkit uses beyond the printed range with the printed form's analytic continuation."""
    printed = compare(derived, eq.printed, budget)
    target, result, prefix = eq.printed, printed, ""
    if printed.status == DIFFERS and eq.corrected is not None:
        corrected = compare(derived, eq.corrected, budget)
        if corrected.status != DIFFERS:
            target, result, prefix = eq.corrected, corrected, f"after fixing misprint: {eq.misprint}"
    if result.status == DIFFERS:
        detail = printed.discrepancy.describe()
        return Row(eq.number, eq.what, f"{DIFFERS}: derived {sp.sstr(derived)[:120]} vs printed "
                                       f"{sp.sstr(eq.printed)[:120]}; {detail}", detail)
    if implementation is not None:
        found = float_discrepancy(target, implementation)
        if not found.relative <= FLOAT_TOLERANCE:
            detail = found.describe().replace("derived", "float code")
            return Row(eq.number, eq.what, f"{DIFFERS}: the float code ({implementation.__name__}) "
                                           f"disagrees with the {'corrected' if prefix else 'printed'} "
                                           f"form; {detail}", detail)
    if continuation is not None:
        found = continuation(target)
        if not found.ok:
            return Row(eq.number, eq.what, f"{DIFFERS}: {found.describe()}", found.describe())
    if result.status == IDENTICAL:
        verdict = f"{FIXED}: {eq.misprint}" if prefix else IDENTICAL
    else:
        verdict = f"{NUMERIC} {prefix}: {result.note}" if prefix else f"{NUMERIC}: {result.note}"
    return Row(eq.number, eq.what, verdict, result.note)


def check_all(budget: float | None = PROOF_BUDGET_S) -> list[Row]:
    derived, floats, beyond = derived_expressions(), implementations(), continuations()
    return [check_equation(eq, derived[eq.number](), budget, floats.get(eq.number), beyond.get(eq.number))
            for eq in paper.equations()]


def summary(rows: list[Row], seconds: float) -> str:
    """The count line of ``derive --check``: proven, proven after a misprint, numeric only, differing."""
    bad = [r for r in rows if not r.ok]
    fixed = [r for r in rows if r.verdict.startswith(FIXED)]
    numeric = [r for r in rows if r.numeric_only]
    text = (f"{len(rows)} equations checked in {seconds:.1f} s: "
            f"{len(rows) - len(bad) - len(fixed) - len(numeric)} identical, "
            f"{len(fixed)} identical after fixing a misprint, ")
    if numeric:
        text += (f"{len(numeric)} identical numerically only (symbolic proof not completed within "
                 f"{PROOF_BUDGET_S:g} s: {', '.join(r.number for r in numeric)}), ")
    return text + f"{len(bad)} differ"


def format_table(rows: list[Row]) -> str:
    width = max(len(r.what) for r in rows)
    lines = [f"{'eq':>4}  {'what':<{width}}  verdict", f"{'-' * 4}  {'-' * width}  {'-' * 7}"]
    lines += [f"{r.number:>4}  {r.what:<{width}}  {r.verdict}" for r in rows]
    lines += ["", "Misprints outside the equations:"] + [f"  - {m}" for m in paper.TEXT_MISPRINTS]
    lines += ["", f"Beyond the printed xi < 1: eqs {', '.join(continuations())} also at xi = "
              f"{', '.join(f'{x:g}' for x in CONTINUATION_XI)} (critically and overdamped, the emitted series "
              "band): the emitted forms and the float code against the analytic continuation of the printed "
              "forms."]
    return "\n".join(lines)
