"""A chain's equations of motion against an independent derivation, and the generated ODE against a plain solve.

Reference: ``sympy.physics.mechanics`` (KanesMethod on rigid bodies with explicit frames), which shares nothing
with ``derive/`` but SymPy itself. Odd geometries: unequal links, centres of mass at a joint or at the far end,
a link without inertia of its own (a point mass), gravity off the usual value. Tolerances: 1e-12 of the largest
entry (double rounding of a handful of products).
"""

import numpy as np
import pytest
import sympy as sp
from sympy.physics import mechanics as me

from selfimpact.derive import energies, lagrange
from selfimpact.derive import symbols as s
from selfimpact.derive.geometry import Chain, Link

#: odd geometries: (mass, length, com, inertia) per link
GEOMETRIES = {
    3: [(2.3, 0.41, 0.0, 0.07), (0.7, 0.23, 0.23, 0.0), (1.9, 0.55, 0.31, 0.012)],
    4: [(0.4, 0.9, 0.45, 0.03), (3.1, 0.12, 0.02, 0.004), (0.05, 0.6, 0.6, 0.0), (1.2, 0.3, 0.1, 0.2)],
}
GRAVITY = 9.79


def _mechanics(links, g):
    """M(q) and the forcing of a planar chain by KanesMethod: frames rotated by q_i about z, each link along -y."""
    n = len(links)
    q = me.dynamicsymbols(f"q1:{n + 1}")
    u = me.dynamicsymbols(f"u1:{n + 1}")
    N = me.ReferenceFrame("N")
    hip = me.Point("O")
    hip.set_vel(N, 0)
    bodies, prev = [], hip
    for i, (m, length, com, inertia) in enumerate(links):
        F = N.orientnew(f"F{i}", "Axis", (q[i], N.z))
        F.set_ang_vel(N, u[i] * N.z)
        c = prev.locatenew(f"C{i}", -com * F.y)
        c.v2pt_theory(prev, N, F)
        end = prev.locatenew(f"E{i}", -length * F.y)
        end.v2pt_theory(prev, N, F)
        bodies.append(me.RigidBody(f"B{i}", c, F, m, (me.inertia(F, 0, 0, inertia), c)))
        prev = end
    loads = [(b.masscenter, -links[i][0] * g * N.y) for i, b in enumerate(bodies)]
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=[q[i].diff() - u[i] for i in range(n)])
    km.kanes_equations(bodies, loads)
    plain = dict(zip(q, s.chain_symbols(n).q)) | dict(zip(u, s.chain_symbols(n).v))
    return km.mass_matrix.subs(plain), km.forcing.subs(plain)


@pytest.mark.parametrize("n", sorted(GEOMETRIES))
def test_mass_matrix_and_forcing_match_sympy_mechanics(n):
    links = GEOMETRIES[n]
    cs = s.chain_symbols(n)
    eom = lagrange.chain(cs)
    values = dict(zip(cs.geometry, Chain(tuple(Link(*lk, name=f"l{i}") for i, lk in enumerate(links)),
                                         GRAVITY).values()))
    M_ref, f_ref = _mechanics(links, GRAVITY)
    state = cs.q + cs.v
    ours = sp.lambdify(state, [eom.mass_matrix.subs(values), (-eom.bias).subs(values)])
    ref = sp.lambdify(state, [M_ref, f_ref])
    rng = np.random.default_rng(n)
    for _ in range(40):
        x = np.concatenate([rng.uniform(-4, 4, n), rng.uniform(-20, 20, n)])
        (Ma, fa), (Mb, fb) = ours(*x), ref(*x)
        Ma, Mb = np.asarray(Ma, float), np.asarray(Mb, float)
        fa, fb = np.asarray(fa, float).ravel(), np.asarray(fb, float).ravel()
        assert np.max(np.abs(Ma - Mb)) <= 1e-12 * np.max(np.abs(Mb))
        assert np.max(np.abs(fa - fb)) <= 1e-12 * max(1.0, np.max(np.abs(fb)))


@pytest.mark.parametrize("n", sorted(GEOMETRIES))
def test_the_numeric_mass_matrix_is_the_derived_one(n):
    """``Chain.mass_matrix`` (the scene reader's regularity check and the restitution verb use it) equals M(q)."""
    chain = Chain(tuple(Link(*lk, name=f"l{i}") for i, lk in enumerate(GEOMETRIES[n])), GRAVITY)
    cs = s.chain_symbols(n)
    M = sp.lambdify(cs.q, lagrange.chain(cs).mass_matrix.subs(dict(zip(cs.geometry, chain.values()))))
    rng = np.random.default_rng(10 + n)
    for _ in range(20):
        q = rng.uniform(-4, 4, n)
        np.testing.assert_allclose(chain.mass_matrix(q), np.asarray(M(*q), float), rtol=1e-13, atol=1e-15)


def test_energy_is_conserved_along_the_chain_equations():
    """dE/dt = 0 along M a + h = 0 for N = 3, at random states (a = M^-1 (-h) by SymPy's own LU solve)."""
    n = 3
    cs = s.chain_symbols(n)
    eom = lagrange.chain(cs)
    E = energies.kinetic_energy(cs) + energies.potential_energy(cs)
    values = dict(zip(cs.geometry, Chain(tuple(Link(*lk, name=f"l{i}") for i, lk in enumerate(GEOMETRIES[3])),
                                         GRAVITY).values()))
    rate = sp.lambdify(cs.q + cs.v + cs.a, (sum(E.diff(q) * v for q, v in zip(cs.q, cs.v))
                                            + sum(E.diff(v) * a for v, a in zip(cs.v, cs.a))).subs(values))
    M = sp.lambdify(cs.q, eom.mass_matrix.subs(values))
    h = sp.lambdify(cs.q + cs.v, eom.bias.subs(values))
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, v = rng.uniform(-3, 3, n), rng.uniform(-5, 5, n)
        a = np.linalg.solve(np.asarray(M(*q), float), -np.asarray(h(*q, *v), float).ravel())
        power = float(np.asarray(M(*q), float) @ a @ v)
        assert abs(rate(*q, *v, *a)) <= 1e-12 * max(1.0, abs(power))


def test_angular_momentum_is_the_sum_of_the_conjugate_momenta():
    """For absolute angles H about the hip = sum_i dT/d omega_i (N = 4, symbolically)."""
    cs = s.chain_symbols(4)
    T = energies.kinetic_energy(cs)
    assert sp.expand(energies.angular_momentum(cs) - sum(lagrange.conjugate_momenta(T, cs.v))) == 0


def test_the_two_link_chain_is_the_paper_route():
    """The general route at N = 2 derives, node for node, what derive --check compares with eqs 5-6."""
    general = lagrange.chain(s.chain_symbols(2))
    assert general.q == s.Q and general.v == s.V
    for ours, theirs in ((general.mass_matrix, lagrange.double_pendulum().mass_matrix),
                         (general.bias, lagrange.double_pendulum().bias)):
        assert [sp.srepr(e) for e in ours] == [sp.srepr(e) for e in theirs]
