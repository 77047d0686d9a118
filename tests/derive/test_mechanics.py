"""Energies, Lagrange equations and angular momentum, checked independently."""

import random

import numpy as np
import pytest
import sympy as sp
from sympy.physics import mechanics as me

from selfimpact.derive import energies, lagrange
from selfimpact.derive import symbols as s
from selfimpact.derive.geometry import Geometry, Link


@pytest.fixture(scope="module")
def eom():
    return lagrange.double_pendulum()


def _mechanics_reference():
    """The same pendulum built with sympy.physics.mechanics (frames, points, rigid bodies) and its
    own LagrangesMethod - an independent route to M and the forcing."""
    q1, q2 = me.dynamicsymbols("q1 q2")
    u1d, u2d = me.dynamicsymbols("q1 q2", 1)
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [q1, N.z])
    B = N.orientnew("B", "Axis", [q2, N.z])
    O = me.Point("O")
    O.set_vel(N, 0)
    # angles from the downward vertical: the link direction is -y rotated by q
    P1 = O.locatenew("P1", -s.d1 * A.y)
    K = O.locatenew("K", -s.l1 * A.y)
    P2 = K.locatenew("P2", -s.d2 * B.y)
    for p in (P1, K, P2):
        p.v2pt_theory(O if p is not P2 else K, N, A if p is not P2 else B)
    b1 = me.RigidBody("b1", P1, A, s.m1, (me.inertia(A, 0, 0, s.J1), P1))
    b2 = me.RigidBody("b2", P2, B, s.m2, (me.inertia(B, 0, 0, s.J2), P2))
    b1.potential_energy = s.m1 * s.g * P1.pos_from(O).dot(N.y)
    b2.potential_energy = s.m2 * s.g * P2.pos_from(O).dot(N.y)
    L = me.Lagrangian(N, b1, b2)
    lm = me.LagrangesMethod(L, [q1, q2])
    lm.form_lagranges_equations()
    subs = {u1d: s.omega1, u2d: s.omega2, q1: s.theta1, q2: s.theta2}
    M = me.msubs(lm.mass_matrix, subs)
    forcing = me.msubs(lm.forcing, subs)
    return M, forcing


def _random_geometry(rng):
    l1, l2 = rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.0)
    return Geometry(
        Link(rng.uniform(0.01, 5), l1, rng.uniform(0, l1), rng.uniform(0, 0.3), "upper"),
        Link(rng.uniform(0.01, 5), l2, rng.uniform(0, l2), rng.uniform(0, 0.3), "lower"),
        gravity=rng.uniform(1, 20),
    )


def test_mass_matrix_and_forcing_match_sympy_mechanics(eom):
    """Three random non-uniform geometries, 20 random states each: |difference| <= 1e-12 relative
    (max norm over entries, scaled by the largest entry) - double rounding only."""
    M_ref, f_ref = _mechanics_reference()
    args = s.GEOMETRY + s.STATE
    ours_M = sp.lambdify(args, eom.mass_matrix)
    ours_f = sp.lambdify(args, -eom.bias)  # forcing = -h when Q = 0
    ref_M = sp.lambdify(args, M_ref)
    ref_f = sp.lambdify(args, f_ref)
    rng = random.Random(1)
    for _ in range(3):
        geo = _random_geometry(rng).values()
        for _ in range(20):
            x = [rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-50, 50), rng.uniform(-50, 50)]
            for ours, ref in ((ours_M, ref_M), (ours_f, ref_f)):
                a, b = np.asarray(ours(*geo, *x), float), np.asarray(ref(*geo, *x), float)
                assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b)))


def _textbook_lagrangian() -> sp.Expr:
    """T - V of the two links from the explicit position vectors (sines and cosines of each angle, no identity
    used): the textbook form, independent of ``energies`` (which writes cos(theta_i - theta_j) directly)."""
    def unit(th):
        return sp.Matrix([sp.sin(th), -sp.cos(th)])
    p1 = s.d1 * unit(s.theta1)
    p2 = s.l1 * unit(s.theta1) + s.d2 * unit(s.theta2)
    q, v = sp.Matrix(s.Q), sp.Matrix(s.V)
    v1, v2 = p1.jacobian(q) * v, p2.jacobian(q) * v
    T = (s.m1 * v1.dot(v1) + s.J1 * s.omega1**2 + s.m2 * v2.dot(v2) + s.J2 * s.omega2**2) / 2
    return T - s.g * (s.m1 * p1[1] + s.m2 * p2[1])


@pytest.mark.parametrize("simplify", [lagrange.trig_simplify, sp.simplify], ids=["trig_simplify", "simplify"])
def test_the_general_route_gives_what_the_textbook_route_gives(eom, simplify):
    """M and h of the general route (T in cos(theta_i - theta_j), expanded, common factors out) node for node as
    eq 4 applied to the textbook Lagrangian (explicit position vectors) and simplified, by ``trig_simplify`` or by
    ``sp.simplify``: the generated code does not depend on which route derived them."""
    L = sp.expand(_textbook_lagrangian())
    momenta = [sp.diff(L, v) for v in s.V]
    M = sp.Matrix(2, 2, lambda i, j: simplify(sp.diff(momenta[i], s.V[j])))
    h = sp.Matrix([simplify(sum(sp.diff(p, q) * v for q, v in zip(s.Q, s.V)) - sp.diff(L, qi))
                   for p, qi in zip(momenta, s.Q)])
    for ours, theirs in ((eom.mass_matrix, M), (eom.bias, h)):
        assert [sp.srepr(e) for e in ours] == [sp.srepr(e) for e in theirs]


def test_chain_rule_gives_what_time_functions_give(eom):
    """Eq 4 with theta_i(t) differentiated in time (the textbook route) gives M and h node for node as the
    chain rule in the plain symbols that ``euler_lagrange`` takes."""
    q_t, back = s.time_functions()
    to_t = {**dict(zip(s.Q, q_t)), **{v: qt.diff(s.t) for v, qt in zip(s.V, q_t)}}
    L = sp.expand((energies.kinetic_energy() - energies.potential_energy()).subs(to_t, simultaneous=True))
    eqs = sp.Matrix([sp.diff(sp.diff(L, qt.diff(s.t)), s.t) - sp.diff(L, qt) for qt in q_t]).subs(back)
    M = eqs.jacobian(sp.Matrix(s.A)).applyfunc(lagrange.trig_simplify)
    h = eqs.subs({a: 0 for a in s.A}).applyfunc(lagrange.trig_simplify)
    for ours, theirs in ((eom.mass_matrix, M), (eom.bias, h)):
        assert [sp.srepr(e) for e in ours] == [sp.srepr(e) for e in theirs]


def test_mass_matrix_symmetric_positive_definite(eom):
    M = eom.mass_matrix
    assert sp.simplify(M - M.T) == sp.zeros(2, 2)
    det = sp.simplify(M.det())
    # det = (J1 + d1^2 m1 + l1^2 m2)(J2 + d2^2 m2) - (d2 l1 m2 cos)^2 > 0 since J1 + d1^2 m1 >= 0
    bound = sp.expand(det - (s.J1 + s.d1**2 * s.m1) * (s.J2 + s.d2**2 * s.m2)
                      - s.l1**2 * s.m2 * s.J2 - s.l1**2 * s.d2**2 * s.m2**2 * sp.sin(s.theta1 - s.theta2) ** 2)
    assert sp.simplify(bound) == 0


def test_energy_conserved_symbolically(eom):
    """dE/dt = 0 along M a + h = 0 (c = 0, no contact)."""
    E = energies.kinetic_energy() + energies.potential_energy()
    acc = eom.mass_matrix.LUsolve(-eom.bias)   # SymPy's own solve, not the generated code's LDL^T
    dE = sum(sp.diff(E, q) * v for q, v in zip(s.Q, s.V)) + sum(sp.diff(E, v) * a for v, a in zip(s.V, acc))
    assert sp.simplify(dE) == 0


def test_energy_rate_equals_contact_power(eom):
    """With the full contact model, dE/dt = v . Q_ct (the stopper only removes or stores energy
    through its own torque); E here excludes the stopper's elastic energy."""
    from selfimpact.derive import contact

    Q = contact.contact_forces(contact.ContactBlocks())
    E = energies.kinetic_energy() + energies.potential_energy()
    acc = eom.mass_matrix.LUsolve(Q - eom.bias)
    dE = sum(sp.diff(E, q) * v for q, v in zip(s.Q, s.V)) + sum(sp.diff(E, v) * a for v, a in zip(s.V, acc))
    power = s.omega1 * Q[0] + s.omega2 * Q[1]
    f = sp.lambdify(s.PARAMETERS + s.STATE, dE - power)
    rng = random.Random(2)
    for _ in range(50):
        p = [rng.uniform(0.1, 2) for _ in range(8)] + [9.81, 0.0, 1e3, 0.5, 30.0]
        x = [rng.uniform(-1, 1) for _ in range(4)]
        scale = abs(sp.lambdify(s.PARAMETERS + s.STATE, power)(*p, *x)) + 1
        assert abs(f(*p, *x)) <= 1e-9 * scale


def test_angular_momentum_is_sum_of_conjugate_momenta(eom):
    """H about the upper hinge (cross products) = p_theta1 + p_theta2 for absolute angles."""
    T = energies.kinetic_energy()
    p1, p2 = lagrange.conjugate_momenta(T)
    assert sp.simplify(energies.angular_momentum() - (p1 + p2)) == 0


def test_angular_momentum_rate_is_gravity_torque(eom):
    """dH/dt = external torque about the hinge = -g (m1 x1 + m2 x2): the contact torques are
    internal, so H is continuous through impacts. Numeric at 50 random states with the full contact
    model (stiff k, sharp r); relative error <= 1e-9 of the largest term (round-off of k-sized terms)."""
    from selfimpact.derive import contact

    H = energies.angular_momentum()
    Q = contact.contact_forces(contact.ContactBlocks())
    acc = eom.mass_matrix.LUsolve(Q - eom.bias)
    dH = sum(sp.diff(H, q) * v for q, v in zip(s.Q, s.V)) + sum(sp.diff(H, v) * a for v, a in zip(s.V, acc))
    p1, p2 = energies.com_positions()
    torque = -s.g * (s.m1 * p1[0] + s.m2 * p2[0])
    args = s.PARAMETERS + s.STATE
    f_dH, f_tq, f_Q = (sp.lambdify(args, e) for e in (dH, torque, Q[0]))
    rng = random.Random(3)
    for _ in range(50):
        p = [rng.uniform(0.1, 2) for _ in range(8)] + [9.81, 0.0, 1e6, 0.5, 1e3]
        x = [rng.uniform(-1, 1), 0.0, rng.uniform(-5, 5), rng.uniform(-5, 5)]
        x[1] = x[0] + rng.uniform(-1e-3, 1e-3)  # near and inside contact
        scale = abs(f_tq(*p, *x)) + abs(f_Q(*p, *x)) + 1
        assert abs(f_dH(*p, *x) - f_tq(*p, *x)) <= 1e-9 * scale
