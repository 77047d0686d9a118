"""The derivation against independent ones: nothing here reuses derive/ to build the reference.

- eqs 4-6, 15-16: mass matrix and forcing from sympy.physics.mechanics (KanesMethod, bodies placed
  from the geometry, the contact torque applied as a pair of torques on the two links);
- eqs 20/29: the effective inertia from a direct reduction of the appendix's eqs 26-27;
- eqs 17/33, 18/30, 19/32: chi, the contact duration and c = 2 xi sqrt(k I) from a numerical
  integration of I phi'' + c phi' + k phi = 0 to the zero of the contact force;
- eqs 12-16: the contact torque and its switches written from the paper.

A test fails when the derivation and the reference disagree beyond rounding; each states its tolerance.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from sympy.physics import mechanics as me

from selfimpact.derive import contact, lagrange, restitution
from selfimpact.derive import symbols as s
from selfimpact.derive.geometry import Geometry, Link, paper_geometry

th1, th2, w1, w2 = s.theta1, s.theta2, s.omega1, s.omega2
m1, m2, l1, l2, k, c, r = s.m1, s.m2, s.l1, s.l2, s.k, s.c, s.r


@pytest.fixture(scope="module")
def eom():
    return lagrange.double_pendulum()


# -- eqs 12-16 as printed (written here, not taken from derive/paper.py) --------------------------

def _paper_contact(phi_s: sp.Expr = 0) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """T_ct^1 (eq 12), T_ct^2 (eq 13) with the stopper moved to theta2 - theta1 = phi_s, and the
    switch product of eqs 15-16 in the paper's logistic form 1/(1 + e^(-2 r x)) (eq 9, 14)."""
    t1 = k * (th2 - th1 - phi_s) + c * (w2 - w1)
    t2 = k * (th1 - th2 + phi_s) + c * (w1 - w2)
    switches = 1 / ((1 + sp.exp(-2 * r * (th2 - th1 - phi_s))) * (1 + sp.exp(-2 * r * t1)))
    return t1, t2, switches


@pytest.mark.parametrize("phi_s", [sp.Integer(0), s.phi_s])
def test_contact_torque_eq12_13_written_from_the_paper(phi_s):
    """Eq 12-13: T_ct^1 = k(theta2 - theta1) + c(dtheta2 - dtheta1) = -T_ct^2, both in the plain form
    and in the emitted one (gap atoms DELTA, DELTA_RATE put back). Exact: expand(difference) == 0."""
    t1, t2, _ = _paper_contact(phi_s)
    gaps = dict(contact.gap_definitions())
    full = contact.ContactBlocks()
    for torque in (contact.contact_torque(full), contact.contact_torque(full, atoms=True).subs(gaps)):
        torque = torque.subs(s.phi_s, phi_s)
        assert sp.expand(torque - t1) == 0
        assert sp.expand(-torque - t2) == 0
    elastic = contact.contact_torque(contact.ContactBlocks(damping=False)).subs(s.phi_s, phi_s)
    assert sp.expand(elastic - t1.subs(c, 0)) == 0


def _near_contact_states(rng: random.Random, n: int, kv: float, cv: float, rv: float, ps: float):
    """States with r delta and r T_ct in [-3, 3] (both switches in their transition) and away from it."""
    for i in range(n):
        t1, v1 = rng.uniform(-math.pi, math.pi), rng.uniform(-3, 3)
        if i % 2:
            delta, rate = rng.uniform(-1, 1), rng.uniform(-3, 3)
        else:
            delta = rng.uniform(-3, 3) / rv
            rate = (rng.uniform(-3, 3) / rv - kv * delta) / cv
        yield [t1, t1 + ps + delta, v1, v1 + rate]


def test_contact_forces_eq15_16_written_from_the_paper():
    """Eqs 15-16: Q_ct = (T_ct^1, T_ct^2) U(theta2 - theta1) U(T_ct^1), the switches in the paper's
    logistic form, against contact_forces (tanh form) in both the plain and the emitted form, at 40
    states with the switches in transition and saturated. Relative 1e-13: double rounding of O(10)
    terms (the logistic form is evaluated where it does not overflow)."""
    rng = random.Random(12)
    ps = 0.3
    t1, t2, switches = _paper_contact(ps)
    ref = sp.lambdify(s.STATE + (k, c, r), [t1 * switches, t2 * switches])
    gaps = dict(contact.gap_definitions())
    full = contact.ContactBlocks()
    for forces in (contact.contact_forces(full), contact.contact_forces(full, atoms=True).subs(gaps)):
        ours = sp.lambdify(s.STATE + (k, c, r), list(forces.subs(s.phi_s, ps)))
        for kv, cv, rv in ((2.0, 0.5, 1.5), (40.0, 3.0, 0.2)):
            for x in _near_contact_states(rng, 20, kv, cv, rv, ps):
                a, b = np.array(ours(*x, kv, cv, rv)), np.array(ref(*x, kv, cv, rv))
                assert np.max(np.abs(a - b)) <= 1e-13 * (1 + np.max(np.abs(b))), (x, a, b)


# -- eqs 4-6, 15-16 from sympy.physics.mechanics -----------------------------------------------

def _kane_reference():
    """The pendulum built with KanesMethod: bodies placed from the geometry (COM d_i along each link,
    link direction -y rotated by the absolute angle), gravity on the COMs, and the switched contact
    torque of eqs 12-16 as T on link 1 and -T on link 2 (action and reaction at the knee)."""
    q1, q2, u1, u2 = me.dynamicsymbols("q1 q2 u1 u2")
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [q1, N.z])
    B = N.orientnew("B", "Axis", [q2, N.z])
    A.set_ang_vel(N, u1 * N.z)
    B.set_ang_vel(N, u2 * N.z)
    O = me.Point("O")
    O.set_vel(N, 0)
    P1 = O.locatenew("P1", -s.d1 * A.y)
    K = O.locatenew("K", -s.l1 * A.y)
    P2 = K.locatenew("P2", -s.d2 * B.y)
    P1.v2pt_theory(O, N, A)
    K.v2pt_theory(O, N, A)
    P2.v2pt_theory(K, N, B)
    b1 = me.RigidBody("b1", P1, A, s.m1, (me.inertia(A, 0, 0, s.J1), P1))
    b2 = me.RigidBody("b2", P2, B, s.m2, (me.inertia(B, 0, 0, s.J2), P2))
    delta = q2 - q1 - s.phi_s
    torque = s.k * delta + s.c * (u2 - u1)
    switched = torque * (1 + sp.tanh(s.r * delta)) / 2 * (1 + sp.tanh(s.r * torque)) / 2
    loads = [(P1, -s.m1 * s.g * N.y), (P2, -s.m2 * s.g * N.y), (A, switched * N.z), (B, -switched * N.z)]
    km = me.KanesMethod(N, q_ind=[q1, q2], u_ind=[u1, u2], kd_eqs=[q1.diff() - u1, q2.diff() - u2])
    km.kanes_equations([b1, b2], loads)
    plain = {q1: s.theta1, q2: s.theta2, u1: s.omega1, u2: s.omega2}
    return me.msubs(km.mass_matrix, plain), me.msubs(km.forcing, plain)


def test_mass_matrix_equals_kanes_method_symbolically(eom):
    """Eqs 5-6 (general links): M(q) from Euler-Lagrange equals Kane's mass matrix exactly."""
    M_kane, _ = _kane_reference()
    assert sp.simplify(eom.mass_matrix - M_kane) == sp.zeros(2, 2)


def test_forcing_with_contact_equals_kanes_method(eom):
    """Eqs 15-16 (general links, stopper at 0.3 rad): Q_ct - h equals Kane's forcing with the torque
    pair applied to the bodies, at 3 geometries x 20 states near and away from contact. Relative
    1e-12 of the largest term: double rounding only (k = 40 keeps every term O(1..100))."""
    _, f_kane = _kane_reference()
    ours = contact.contact_forces(contact.ContactBlocks()) - eom.bias
    args = s.PARAMETERS + s.STATE
    f_ours, f_ref = sp.lambdify(args, list(ours)), sp.lambdify(args, list(f_kane))
    rng = random.Random(4)
    for _ in range(3):
        la, lb = rng.uniform(0.1, 1.0), rng.uniform(0.1, 1.0)
        geo = Geometry(Link(rng.uniform(0.05, 3), la, rng.uniform(0, la), rng.uniform(0, 0.2)),
                       Link(rng.uniform(0.05, 3), lb, rng.uniform(0, lb), rng.uniform(0, 0.2)),
                       stopper_angle=0.3)
        kv, cv, rv = 40.0, 2.0, 0.5
        for x in _near_contact_states(rng, 20, kv, cv, rv, 0.3):
            p = (*geo.values(), kv, cv, rv)
            a, b = np.array(f_ours(*p, *x), float), np.array(f_ref(*p, *x), float)
            assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), (x, a, b)


# -- eqs 20/29 from the appendix's eqs 26-27 ---------------------------------------------------

def _inertia_from_eqs_26_27() -> sp.Expr:
    """Eqs 26-27 as printed, with F = k phi + c dphi/dt:
        (m1 + 3 m2)/3 l1^2 a1 + m2 l1 l2 a2 / 2 + F = 0,   m2 l2^2 a2 / 3 + m2 l1 l2 a1 / 2 - F = 0.
    Solve for a1, a2; phi'' = a1 - a2 = -F / I (eq 28) gives I."""
    a1, a2, F = sp.symbols("a1 a2 F")
    sol = sp.solve([(m1 + 3 * m2) / 3 * l1**2 * a1 + m2 * l1 * l2 * a2 / 2 + F,
                    m2 * l2**2 * a2 / 3 + m2 * l1 * l2 * a1 / 2 - F], [a1, a2], dict=True)[0]
    inertia = sp.cancel(-F / (sol[a1] - sol[a2]))
    assert not inertia.has(F)
    return inertia


UNIFORM = {s.d1: l1 / 2, s.d2: l2 / 2, s.J1: m1 * l1**2 / 12, s.J2: m2 * l2**2 / 12, s.phi_s: 0}


def test_effective_inertia_eq20_from_eqs_26_27():
    """Eq 20/29: restitution.effective_inertia (the projection 1/(e^T M^-1 e) on the derived M, uniform
    rods, phi_s = 0) equals the reduction of eqs 26-27 and eq 20 as printed. Exact (cancel == 0)."""
    direct = _inertia_from_eqs_26_27()
    ours = restitution.effective_inertia().subs(UNIFORM)
    assert sp.cancel(ours - direct) == 0
    r_m, r_l = m1 / m2, l1 / l2
    eq20 = (4 * r_m + 3) * m2 * l1**2 / (6 * (6 * r_l**2 + 6 * r_l + 2 * r_m * r_l**2 + 2))
    assert sp.cancel(direct - eq20) == 0


def test_effective_inertia_float_code_eq20():
    """inertia_of (the float code the scenes use) against the reduction, for the paper's rods
    (I = 7.2917e-5 kg m^2, printed to 4 digits in NUMERICS) and two others. Relative 1e-14: one
    rational function evaluated in doubles."""
    direct = sp.lambdify((m1, m2, l1, l2), _inertia_from_eqs_26_27())
    for a, b, la, lb in ((0.1, 0.1, 0.1, 0.1), (0.3, 0.1, 0.2, 0.15), (2.0, 0.5, 0.4, 0.9)):
        geo = Geometry(Link.uniform_rod(a, la), Link.uniform_rod(b, lb))
        assert restitution.inertia_of(geo) == pytest.approx(direct(a, b, la, lb), rel=1e-14)
    assert restitution.inertia_of(paper_geometry()) == pytest.approx(7.2917e-5, rel=1e-4)


# -- eqs 17-19, 30-33 from the reduced oscillator -----------------------------------------------

def _integrate_impact(inertia: float, kv: float, cv: float, approach: float) -> tuple[float, float]:
    """I phi'' + c phi' + k phi = 0 (eq 28), phi(0) = 0, phi'(0) = -omega, integrated (DOP853, rtol
    1e-13) to the first zero of the contact force k phi + c phi' after it turned negative (the
    appendix's end of contact). Returns (t_c, phi'(t_c) / omega)."""
    omega0 = math.sqrt(kv / inertia)

    def force(t, y):
        return kv * y[0] + cv * y[1]
    force.direction, force.terminal = 1, True
    scale = approach / omega0  # phi's amplitude
    sol = solve_ivp(lambda t, y: [y[1], -(cv * y[1] + kv * y[0]) / inertia], (0, 60 / omega0),
                    [0.0, -approach], method="DOP853", rtol=1e-13, atol=1e-16 * scale, events=force)
    (t_c,), ((_, rate),) = sol.t_events[0], sol.y_events[0]
    return float(t_c), float(rate / approach)


GEOMETRIES = [paper_geometry(), Geometry(Link.uniform_rod(0.3, 0.2), Link.uniform_rod(0.1, 0.15))]


@pytest.mark.parametrize("geo", GEOMETRIES, ids=["paper", "heavy-upper"])
@pytest.mark.parametrize("kv", [1e12, 50.0])
@pytest.mark.parametrize("chi", [0.95, 0.8, 0.5, 0.2, 0.05])
def test_c_from_chi_gives_chi_in_the_reduced_oscillator(geo, kv, chi):
    """Eq 19/32 and 17/33: the c that restitution.report gives for a target chi (the value
    derive/model.py bakes into a scene) makes the reduced oscillator, with I from eqs 26-27, leave
    contact at phi'/omega = chi after the duration report states (eq 18/30). Relative 1e-9: the
    integration is good to ~1e-12, the bisection for xi to 1e-15; a wrong factor in c, in I or in
    chi(xi) is off by percent."""
    u, lo = geo.upper, geo.lower
    inertia = float(_inertia_from_eqs_26_27().subs({m1: u.mass, m2: lo.mass, l1: u.length, l2: lo.length}))
    rep = restitution.report(geo, kv, chi=chi)
    t_c, measured = _integrate_impact(inertia, kv, rep.c, approach=13.0)
    assert measured == pytest.approx(chi, rel=1e-9)
    assert rep.duration == pytest.approx(t_c, rel=1e-9)


@pytest.mark.parametrize("xi", [0.02, 0.3, 0.6, 0.9, 0.99])
def test_printed_chi_and_duration_eq17_18_against_the_oscillator(xi):
    """Eqs 17-19 as printed (xi < 1): with c = 2 xi sqrt(k I) the integrated oscillator leaves contact
    at chi = exp(-xi acos(2 xi^2 - 1) / sqrt(1 - xi^2)) after sqrt(I/k) acos(2 xi^2 - 1)/sqrt(1 - xi^2);
    restitution.chi_of_xi and damping_ratio agree. Relative 1e-9 (integration ~1e-12)."""
    inertia, kv = 7.2916666e-5, 1e12
    cv = 2 * xi * math.sqrt(kv * inertia)  # eq 19 solved for c
    t_c, measured = _integrate_impact(inertia, kv, cv, approach=1.0)
    root = math.sqrt(1 - xi**2)
    assert measured == pytest.approx(math.exp(-xi / root * math.acos(2 * xi**2 - 1)), rel=1e-9)
    assert t_c == pytest.approx(math.sqrt(inertia / kv) * math.acos(2 * xi**2 - 1) / root, rel=1e-9)
    assert restitution.chi_of_xi(xi) == pytest.approx(measured, rel=1e-9)
    ratio = float(restitution.damping_ratio().subs({s.c: cv, s.k: kv, s.I_eff: inertia}))
    assert ratio == pytest.approx(xi, rel=1e-14)
