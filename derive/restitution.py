"""The restitution appendix (eqs 17-21, 26-33), derived rather than transcribed.

1. Reduce the contact dynamics: during an impact the stopper force (~ k delta) dwarfs gravity and the
   velocity-product terms, and the knee angle stays at the stopper, so M is frozen at
   theta2 - theta1 = phi_s (eqs 26-27):  M a + (k phi + c dphi/dt) e = 0,  e = (1, -1), phi = -delta.
2. Project on e: d^2 phi/dt^2 = e^T a = -(e^T M^-1 e)(k phi + c dphi/dt), so I = 1 / (e^T M^-1 e)
   (eq 20/29) and I phi'' + c phi' + k phi = 0 (eq 28).
3. In the time tau = omega0 t (omega0 = sqrt(k/I)), with xi = c / (2 sqrt(k I)) (eq 19/32) and
   phi = (omega/omega0) psi:  psi'' + 2 xi psi' + psi = 0,  psi(0) = 0,  psi'(0) = -1.
4. Contact ends when the contact force k phi + c phi' = k (omega/omega0)(psi + 2 xi psi') returns to 0
   (not when phi returns to 0): the first root tau_c > 0. Then delta_t = tau_c / omega0 (eq 18/30) and
   chi = psi'(tau_c) (eq 17/33, 31).

Every damping branch is derived: under- (xi < 1, the paper's), critically (xi = 1) and overdamped
(xi > 1). All three collapse to one analytic function of u = xi^2 - 1:

    tau_c(u) = 2 asinh(sqrt(u)) / sqrt(u),   chi = exp(-xi tau_c),

which the emitted code evaluates through a series near u = 0 so that no branch loses precision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import sympy as sp

from selfimpact.numeric import bisect_decreasing

from . import contact
from . import symbols as s
from .geometry import Geometry
from .lagrange import EquationsOfMotion, double_pendulum

#: the relative-angle direction of the appendix: phi = theta1 - theta2 = -delta, so d(phi)/dq is minus
#: the contact's direction d(delta)/dq (derived once, in ``contact.direction``): (1, -1)
E = -contact.direction()

_sig = sp.Symbol("sigma", positive=True)  # sqrt(xi^2 - 1), overdamped
_s = sp.Symbol("s", positive=True)  # sqrt(1 - xi^2), underdamped
_u = sp.Symbol("u", real=True)  # xi^2 - 1
SERIES_HALF_WIDTH = sp.Rational(1, 1000)  # |xi^2 - 1| below this uses the series
SERIES_ORDER = 8  # terms in u; the remainder is < 1e-3^8, far below double precision


def reduced_equations(eom: EquationsOfMotion | None = None) -> sp.Matrix:
    """Eqs 26-27: M(theta2 - theta1 = phi_s) a + (k phi + c phi') e, phi = theta1 - theta2 + phi_s."""
    eom = eom or double_pendulum()
    at_stopper = {s.theta2: s.theta1 + s.phi_s}
    M = eom.mass_matrix.subs(at_stopper)
    phi = s.theta1 - s.theta2 + s.phi_s
    phid = s.omega1 - s.omega2
    return M * sp.Matrix(s.A) + (s.k * phi + s.c * phid) * E


_cs = sp.Symbol("cos_phi_s", real=True)  # cos(phi_s), kept atomic so the algebra stays rational


def _mass_at_stopper(eom: EquationsOfMotion) -> sp.Matrix:
    """M with theta2 - theta1 = phi_s, and cos(phi_s) as the atom ``_cs``."""
    return eom.mass_matrix.subs({s.theta2: s.theta1 + s.phi_s}).subs(sp.cos(s.phi_s), _cs)


def _inverse_inertia(eom: EquationsOfMotion) -> sp.Expr:
    """e^T M^-1 e as one cancelled rational function (in ``_cs``), with M^-1 = adj(M) / det(M) of the 2x2
    (``cancel`` gives the same canonical form as from ``M.inv()``, in a third of the time)."""
    M = _mass_at_stopper(eom)
    adjugate = sp.Matrix([[M[1, 1], -M[0, 1]], [-M[1, 0], M[0, 0]]])
    return sp.cancel((E.T * adjugate * E)[0, 0] / (M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]))


def effective_inertia(eom: EquationsOfMotion | None = None) -> sp.Expr:
    """I = 1 / (e^T M^-1 e) at the stopper (eq 20/29) [kg m^2], for general links (default: of ``_eom``,
    derived once)."""
    if eom is None:
        return _effective_inertia()
    return sp.factor(sp.cancel(1 / _inverse_inertia(eom))).subs(_cs, sp.cos(s.phi_s))


@cache
def _eom() -> EquationsOfMotion:
    """The double pendulum, derived once per process for every user of the default (code generation
    and the numeric restitution report share it)."""
    return double_pendulum()


@cache
def _effective_inertia() -> sp.Expr:
    return effective_inertia(_eom())


def reduced_oscillator(eom: EquationsOfMotion | None = None) -> sp.Expr:
    """Eq 28 as derived: solve eqs 26-27 for a, project phi'' = e^T a, multiply by I.

    Returns I phi'' + c phi' + k phi - with phi, phi', phi'' as the symbols phi, phi_d, phi_dd and
    I as the symbol I_eff - which the check compares with the paper's eq 28."""
    eom = eom or double_pendulum()
    M = _mass_at_stopper(eom)
    phid, phidd = sp.symbols("phi_d phi_dd", real=True)
    force = s.k * s.phi + s.c * phid
    unit = M.LUsolve(E)  # eqs 26-27 give a = -(k phi + c phi') M^-1 e
    phidd_per_force = -sp.cancel((E.T * unit)[0, 0])  # phi'' / (k phi + c phi')
    inertia = 1 / _inverse_inertia(eom)
    # I (phi'' - e^T a) = I phi'' - I (phi''/force) force
    return s.I_eff * phidd - sp.cancel(inertia * phidd_per_force) * force


@dataclass(frozen=True)
class Branch:
    """One damping branch of the unit impact psi'' + 2 xi psi' + psi = 0, psi(0) = 0, psi'(0) = -1.

    ``psi``, ``tau_c`` (first zero of the contact force after tau = 0) and ``chi`` = psi'(tau_c) are
    expressions in ``symbols.xi`` (and tau for psi)."""

    name: str
    psi: sp.Expr
    tau_c: sp.Expr
    chi: sp.Expr


def _unit_impact(xi: sp.Expr, omega0_sq: sp.Expr) -> sp.Expr:
    """Solve psi'' + 2 xi psi' + omega0^2 psi = 0, psi(0) = 0, psi'(0) = -1 with dsolve; omega0^2
    (== 1) is written as xi^2 + s^2 or xi^2 - sigma^2 so that the characteristic roots come out
    explicitly as -xi +- i s or -xi +- sigma."""
    f = sp.Function("psi")
    ode = f(s.tau).diff(s.tau, 2) + 2 * xi * f(s.tau).diff(s.tau) + omega0_sq * f(s.tau)
    ics = {f(0): 0, f(s.tau).diff(s.tau).subs(s.tau, 0): -1}
    return sp.simplify(sp.dsolve(ode, f(s.tau), ics=ics).rhs)


def _force(psi: sp.Expr, xi: sp.Expr) -> sp.Expr:
    """(k phi + c phi') in units of k omega / omega0."""
    return psi + 2 * xi * psi.diff(s.tau)


@cache
def underdamped() -> Branch:
    """xi = sqrt(1 - s^2) < 1. The force is exp(-xi tau)(A sin(s tau) + B cos(s tau)), B = -2 xi,
    so -force ~ sin(s tau + gamma) with gamma = acos(-A/R) in [0, pi]; first zero s tau_c = pi - gamma."""
    xi_s = sp.Symbol("xi", positive=True)
    psi = _unit_impact(xi_s, xi_s**2 + _s**2).subs(xi_s, sp.sqrt(1 - _s**2))
    xi = sp.sqrt(1 - _s**2)
    bracket = sp.expand(sp.simplify(_force(psi, xi) * sp.exp(xi * s.tau)))
    x = _s * s.tau
    A, B = bracket.coeff(sp.sin(x)), bracket.coeff(sp.cos(x))
    assert sp.simplify(bracket - A * sp.sin(x) - B * sp.cos(x)) == 0
    R = sp.sqrt(sp.factor(sp.simplify(A**2 + B**2)))
    gamma = sp.acos(sp.simplify(-A / R))
    tau_c = (sp.pi - gamma) / _s
    chi = sp.simplify(sp.factor(sp.simplify(psi.diff(s.tau).subs(s.tau, tau_c))))
    public = {_s: sp.sqrt(1 - s.xi**2)}
    return Branch("underdamped", psi.subs(public), tau_c.subs(public), chi.subs(public))


@cache
def critically_damped() -> Branch:
    """xi = 1: psi = -tau exp(-tau); the force is a polynomial times exp(-tau)."""
    one = sp.Integer(1)
    psi = _unit_impact(one, one)
    roots = sp.solve(sp.simplify(_force(psi, one) * sp.exp(s.tau)), s.tau)
    tau_c = min(r for r in roots if r > 0)
    chi = sp.simplify(psi.diff(s.tau).subs(s.tau, tau_c))
    return Branch("critically damped", psi, tau_c, chi)


@cache
def overdamped() -> Branch:
    """xi = sqrt(1 + sigma^2) > 1. The force is exp(-xi tau)(P exp(sigma tau) + N exp(-sigma tau));
    it vanishes once, at tau_c = log(-N/P) / (2 sigma)."""
    xi_s = sp.Symbol("xi", positive=True)
    psi = _unit_impact(xi_s, xi_s**2 - _sig**2).subs(xi_s, sp.sqrt(1 + _sig**2))
    xi = sp.sqrt(1 + _sig**2)
    w = sp.Symbol("w", positive=True)  # exp(sigma tau)
    scaled = sp.expand(sp.powsimp(sp.expand(_force(psi, xi) * sp.exp(xi * s.tau))))
    scaled = sp.expand(scaled.subs(sp.exp(_sig * s.tau), w).subs(sp.exp(-_sig * s.tau), 1 / w))
    P, N = scaled.coeff(w, 1), scaled.coeff(w, -1)
    assert sp.simplify(scaled - P * w - N / w) == 0
    tau_c = sp.log(sp.factor(sp.simplify(-N / P))) / (2 * _sig)
    chi = sp.simplify(psi.diff(s.tau).subs(s.tau, tau_c))
    public = {_sig: sp.sqrt(s.xi**2 - 1)}
    return Branch("overdamped", psi.subs(public), tau_c.subs(public), chi.subs(public))


def branches() -> tuple[Branch, Branch, Branch]:
    return underdamped(), critically_damped(), overdamped()


# -- the form that is emitted: one smooth function of u = xi^2 - 1 -----------------------------

_x = sp.Symbol("x")


def asinh_series(order: int = SERIES_ORDER) -> sp.Expr:
    """2 asinh(x)/x to O(x^(2 order)) from the Maclaurin coefficients of asinh,
    asinh x = sum_n (-1)^n (2n)! / (4^n (n!)^2 (2n + 1)) x^(2n + 1): the same polynomial as
    ``sp.series(2 asinh(x)/x, x, 0, 2 order).removeO()`` (test_restitution compares them), in ~1/300 of
    its time (the series was ~0.17 s of every cold ``generate``)."""
    f = math.factorial
    return sp.Add(*(sp.Rational(2 * (-1) ** n * f(2 * n), 4**n * f(n) ** 2 * (2 * n + 1)) * _x ** (2 * n)
                    for n in range(order)))


@cache
def _series_tau_c() -> sp.Expr:
    """tau_c(u) = 2 asinh(sqrt u)/sqrt u as a polynomial in u (it is even in sqrt u), Horner form."""
    return sp.horner(sp.expand(asinh_series().subs(_x, sp.sqrt(_u))), _u)


def contact_end(xi: sp.Expr = s.xi) -> sp.Expr:
    """tau_c = omega0 * (impact duration) for every xi >= 0, as a Piecewise in the stable form:
    2 asin(s)/s (s = sqrt((1-xi)(1+xi))), a series in xi^2-1 near xi = 1, 2 asinh(sig)/sig."""
    u = (xi - 1) * (xi + 1)
    under = 2 * sp.asin(sp.sqrt(-u)) / sp.sqrt(-u)
    over = 2 * sp.asinh(sp.sqrt(u)) / sp.sqrt(u)
    near = _series_tau_c().subs(_u, xi**2 - 1)  # |xi^2 - 1| <= 1e-3: no cancellation to fear
    return sp.Piecewise((under, u < -SERIES_HALF_WIDTH), (near, u <= SERIES_HALF_WIDTH), (over, True))


def restitution(xi: sp.Expr = s.xi) -> sp.Expr:
    """chi(xi) = exp(-xi tau_c(xi)) for every xi >= 0 (eq 17/33 and its continuation)."""
    return sp.exp(-xi * contact_end(xi))


def contact_end_rate(xi: sp.Expr = s.xi, tau_c: sp.Expr | None = None) -> sp.Expr:
    """d tau_c / d xi for every xi >= 0. Off xi = 1 both closed forms obey (1 - xi^2) tau_c' = xi tau_c - 2
    (``check_contact_end_rate`` verifies it on each branch), which stays finite at xi = 0 where the
    chain rule through asin(sqrt(1 - xi^2)) is 0 * inf; near xi = 1 the series is differentiated.
    ``tau_c`` may be given as an already computed value (a symbol) to avoid evaluating it twice."""
    u = (xi - 1) * (xi + 1)
    tau = contact_end(xi) if tau_c is None else tau_c
    closed = (xi * tau - 2) / (1 - xi**2)
    near = sp.diff(_series_tau_c().subs(_u, xi**2 - 1), xi) if xi.is_Symbol else \
        sp.diff(_series_tau_c().subs(_u, s.xi**2 - 1), s.xi).subs(s.xi, xi)
    return sp.Piecewise((closed, u < -SERIES_HALF_WIDTH), (near, u <= SERIES_HALF_WIDTH), (closed, True))


def check_contact_end_rate() -> bool:
    """(1 - xi^2) d tau_c/d xi = xi tau_c - 2 holds identically on the under- and overdamped closed forms."""
    u = (s.xi - 1) * (s.xi + 1)
    q = sp.Symbol("q", positive=True)
    ok = []
    # in q = sqrt(1 - xi^2) (under) and q = sqrt(xi^2 - 1) (over), where the square roots resolve
    for f, xi_of_q in ((2 * sp.asin(sp.sqrt(-u)) / sp.sqrt(-u), sp.sqrt(1 - q**2)),
                       (2 * sp.asinh(sp.sqrt(u)) / sp.sqrt(u), sp.sqrt(1 + q**2))):
        residual = sp.simplify(((1 - s.xi**2) * sp.diff(f, s.xi) - (s.xi * f - 2)).subs(s.xi, xi_of_q))
        residual = residual.replace(lambda a: isinstance(a, sp.Pow) and a.exp == sp.Rational(1, 2),
                                    lambda a: sp.sqrt(sp.factor(a.base)))
        ok.append(sp.simplify(residual) == 0)
    return all(ok)


#: Newton steps of the emitted inverse xi(chi); from the start below 4 reach double precision for
#: 1e-15 <= chi <= 1 (measured against bisection: <= 2.3e-15 relative), 6 leave a margin
NEWTON_STEPS = 6


def damping_ratio_steps(chi: sp.Expr = s.chi, prefix: str = "newton",
                        steps: int = NEWTON_STEPS) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """xi(chi), the inverse of eq 17 for 0 < chi <= 1, as ordered definitions (symbol, expression) whose
    last symbol is xi; differentiable in chi (each is a smooth expression or a CasADi if_else).

    With y = -log chi = g(xi) = xi tau_c(xi), increasing from g ~ pi xi (xi -> 0) to g ~ 2 log(2 xi)
    (xi -> inf), Newton runs in w with xi = (2/pi) sinh w, in which g is close to 2 w over the whole
    range, from w0 = y/2. Unrolled Newton steps give the implicit-function derivative
    d xi / d chi = -1 / (chi g'(xi)) once converged, so gradients through it are those of the exact
    inverse.

    The first step is built; every later one is the first with its symbols renamed (``_renamed``: the
    same tree as building it, since only the step's index in the names differs, which leaves their
    order unchanged; test_restitution compares the two), ~0.3 s less of every cold ``generate``."""
    y = -sp.log(chi)
    defs: list[tuple[sp.Symbol, sp.Expr]] = []
    w = sp.Symbol(f"{prefix}_w0", real=True)
    defs.append((w, y / 2))
    scale = 2 / sp.pi
    first: tuple[tuple[sp.Symbol, ...], sp.Expr, sp.Expr] | None = None  # the first step's symbols, tau, w
    for n in range(steps + 1):
        # sinh w = tanh(w) cosh(w): relative precision for every w with whitelisted functions only
        # ((e^w - e^-w)/2 would lose xi to cancellation as chi -> 1)
        ch = sp.Symbol(f"{prefix}_cosh{n}", real=True)
        x = sp.Symbol(f"{prefix}_xi{n}" if n < steps else f"{prefix}_xi", real=True)
        defs += [(ch, (sp.exp(w) + sp.exp(-w)) / 2), (x, scale * sp.tanh(w) * ch)]
        if n == steps:
            break
        t = sp.Symbol(f"{prefix}_tau{n}", real=True)
        if first is None:
            tau = contact_end(x)
            slope = (t + x * contact_end_rate(x, t)) * scale * ch
            step = w - (x * t - y) / slope
            first = ((w, ch, x, t), tau, step)
        else:
            rename, memo = dict(zip(first[0], (w, ch, x, t))), {}
            tau, step = _renamed(first[1], rename, memo), _renamed(first[2], rename, memo)
        defs.append((t, tau))
        w_next = sp.Symbol(f"{prefix}_w{n + 1}", real=True)
        defs.append((w_next, step))
        w = w_next
    return tuple(defs)


def _renamed(node: sp.Basic, rename: dict, memo: dict) -> sp.Basic:
    """``node.xreplace(rename)`` for a renaming of symbols that keeps their order, without evaluating the
    rebuilt nodes again (``xreplace`` re-runs every constructor: ~0.1 s of assumption queries per step):
    the tree is already canonical, and renaming leaves it so."""
    done = memo.get(node)
    if done is not None:
        return done
    out = rename.get(node, node)
    if out is node and node.args:
        args = tuple(_renamed(a, rename, memo) for a in node.args)
        if any(a is not b for a, b in zip(args, node.args)):
            try:
                out = node.func(*args, evaluate=False)
            except TypeError:  # a constructor without the option (ExprCondPair) evaluates nothing
                out = node.func(*args)
    memo[node] = out
    return out


def damping_ratio(c: sp.Expr = s.c, k: sp.Expr = s.k, inertia: sp.Expr = s.I_eff) -> sp.Expr:
    """xi = c / (2 sqrt(k I)) (eq 19/32)."""
    return c / (2 * sp.sqrt(k * inertia))


def impact_duration(xi: sp.Expr = s.xi, k: sp.Expr = s.k, inertia: sp.Expr = s.I_eff) -> sp.Expr:
    """delta t = sqrt(I/k) tau_c(xi) [s] (eq 18/30)."""
    return sp.sqrt(inertia / k) * contact_end(xi)


# -- numbers for a given geometry ---------------------------------------------------------------

@dataclass(frozen=True)
class RestitutionReport:
    inertia: float  # kg m^2
    k: float  # N m/rad
    c: float  # N m s/rad
    xi: float
    chi: float
    duration: float  # s
    branch: str

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@cache
def _numeric() -> tuple:
    inertia = sp.lambdify(s.GEOMETRY, effective_inertia(), "math")
    chi = sp.lambdify(s.xi, restitution(), "math")
    tau_c = sp.lambdify(s.xi, contact_end(), "math")
    return inertia, chi, tau_c


def inertia_of(geometry: Geometry) -> float:
    """Effective knee inertia I [kg m^2] of a concrete geometry (eq 20)."""
    return float(_numeric()[0](*geometry.values()))


def branch_name(xi: float) -> str:
    if xi == 0:
        return "undamped (elastic)"
    if xi < 1:
        return "underdamped"
    return "critically damped" if xi == 1 else "overdamped"


def chi_of_xi(xi: float) -> float:
    return float(_numeric()[1](xi))


def xi_for_chi(chi: float) -> float:
    """The damping ratio giving restitution chi in (0, 1]; chi is strictly decreasing in xi."""
    if not (isinstance(chi, (int, float)) and math.isfinite(chi)) or not 0 < chi <= 1:
        hint = ""
        if chi == 0:
            hint = (f" (chi = 0 has no finite damping: chi -> 0 only as c -> infinity; chi = 1e-3 "
                    f"needs xi = {xi_for_chi(1e-3):.6g})")
        raise ValueError(f"chi = {chi!r}: allowed range is 0 < chi <= 1{hint}")
    if chi == 1:
        return 0.0
    return bisect_decreasing(chi_of_xi, chi, lo=0.0)


def report(geometry: Geometry, k: float, c: float | None = None, chi: float | None = None) -> RestitutionReport:
    """I, xi, c, chi, duration and branch for a geometry and a stiffness, from c or from a target chi."""
    if not (math.isfinite(k) and k > 0):
        raise ValueError(f"k = {k!r}: allowed range is k > 0 N m/rad")
    if (c is None) == (chi is None):
        raise ValueError("give exactly one of c and chi")
    return report_at(inertia_of(geometry), k, c=c, chi=chi)


def report_at(inertia: float, k: float, c: float | None = None, chi: float | None = None) -> RestitutionReport:
    """The same for a given effective inertia I [kg m^2]: a chain's stopper at one configuration (eqs 17-21 hold
    per impact with I = 1/(e^T M(q)^-1 e) where it happens)."""
    if not (math.isfinite(k) and k > 0):
        raise ValueError(f"k = {k!r}: allowed range is k > 0 N m/rad")
    if (c is None) == (chi is None):
        raise ValueError("give exactly one of c and chi")
    if not (math.isfinite(inertia) and inertia > 0):
        raise ValueError(f"effective inertia I = {inertia!r}: must be a finite positive number [kg m^2]")
    if c is None:
        if chi == 0:
            c_small = 2 * xi_for_chi(1e-3) * math.sqrt(k * inertia)
            raise ValueError(f"chi = 0: allowed range is 0 < chi <= 1; chi = 0 has no finite damping "
                             f"(chi -> 0 only as c -> infinity); chi = 1e-3 needs c = {c_small:.6g} "
                             f"N m s/rad at k = {k:.6g} N m/rad")
        xi = xi_for_chi(chi)
        c = 2 * xi * math.sqrt(k * inertia)
    else:
        if not (math.isfinite(c) and c >= 0):
            raise ValueError(f"c = {c!r}: allowed range is c >= 0 N m s/rad")
        xi = c / (2 * math.sqrt(k * inertia))
    chi_value = chi_of_xi(xi)
    duration = math.sqrt(inertia / k) * float(_numeric()[2](xi))
    return RestitutionReport(inertia, k, c, xi, chi_value, duration, branch_name(xi))
