"""Kinematics, kinetic and potential energy, and angular momentum about the hip of a planar chain.

Links 1..N, proximal to distal, the first hanging from a fixed hip at the origin (x to the right, y up);
theta_i absolute from the downward vertical, u(theta) = (sin theta, -cos theta) the link's direction:

    joint_{i+1} = joint_i + l_i u(theta_i),   COM_k = joint_k + d_k u(theta_k) = sum_i c_ki u(theta_i)

with c_ki = l_i (i < k), d_k (i = k), 0 (i > k). The velocity of COM_k is sum_i c_ki omega_i u'(theta_i),
u' = (cos, sin), and u'(a) . u'(b) = u(a) x u'(b) = cos(a - b), so that

    T = sum_k (m_k sum_ij c_ki c_kj omega_i omega_j cos(theta_i - theta_j) + J_k omega_k^2) / 2,
    V = -g sum_k m_k sum_i c_ki cos theta_i                      (datum at the hip, eq 1)
    H = sum_k (m_k sum_ij c_ki c_kj omega_j cos(theta_i - theta_j) + J_k omega_k)   (about the hip).

For two uniform rods (d = l/2, J = m l^2/12) these are the paper's eq 1 (``derive --check``).
"""

from __future__ import annotations

import sympy as sp

from . import symbols as s


def _chain(cs: s.ChainSymbols | None) -> s.ChainSymbols:
    return cs if cs is not None else s.chain_symbols(2)


def _arms(cs: s.ChainSymbols, k: int) -> dict[int, sp.Expr]:
    """c_ki for the links i <= k that carry link k's centre of mass."""
    arms = {i: cs.length[i] for i in range(k)}
    arms[k] = cs.com[k]
    return arms


def _unit(theta: sp.Expr) -> sp.Matrix:
    return sp.Matrix([sp.sin(theta), -sp.cos(theta)])


def com_positions(cs: s.ChainSymbols | None = None) -> tuple[sp.Matrix, ...]:
    """Centres of mass of links 1..N as 2-vectors [m]."""
    cs = _chain(cs)
    return tuple(sum((c * _unit(cs.q[i]) for i, c in _arms(cs, k).items()), sp.zeros(2, 1)) for k in range(cs.n))


def joint_positions(cs: s.ChainSymbols | None = None) -> tuple[sp.Matrix, ...]:
    """The distal end of each link (joint 2 .. N, then the chain's tip) as 2-vectors [m]."""
    cs = _chain(cs)
    out, p = [], sp.zeros(2, 1)
    for i in range(cs.n):
        p = p + cs.length[i] * _unit(cs.q[i])
        out.append(p)
    return tuple(out)


def com_velocities(cs: s.ChainSymbols | None = None) -> tuple[sp.Matrix, ...]:
    """Velocities of the centres of mass [m/s]: the position Jacobians times the rates."""
    cs = _chain(cs)
    qv, vv = sp.Matrix(cs.q), sp.Matrix(cs.v)
    return tuple(p.jacobian(qv) * vv for p in com_positions(cs))


def _speed_squared(cs: s.ChainSymbols, k: int) -> sp.Expr:
    """|v_COM_k|^2 = sum_ij c_ki c_kj omega_i omega_j cos(theta_i - theta_j)."""
    arms = _arms(cs, k)
    return sp.Add(*(ci * cj * cs.v[i] * cs.v[j] * sp.cos(cs.q[i] - cs.q[j])
                    for i, ci in arms.items() for j, cj in arms.items()))


def kinetic_energy(cs: s.ChainSymbols | None = None) -> sp.Expr:
    """T = sum (m |v_com|^2 + J omega^2) / 2 [J]."""
    cs = _chain(cs)
    return sp.Add(*((cs.mass[k] * _speed_squared(cs, k) + cs.inertia[k] * cs.v[k] ** 2) / 2 for k in range(cs.n)))


def potential_energy(cs: s.ChainSymbols | None = None) -> sp.Expr:
    """V = sum m g y_com [J], datum at the hip (eq 1)."""
    cs = _chain(cs)
    return cs.g * sp.Add(*(cs.mass[k] * p[1] for k, p in enumerate(com_positions(cs))))


def angular_momentum(cs: s.ChainSymbols | None = None) -> sp.Expr:
    """H about the hip [kg m^2/s]: sum (r_com x m v_com + J omega), z component."""
    cs = _chain(cs)
    terms = []
    for k in range(cs.n):
        arms = _arms(cs, k)
        terms.append(cs.mass[k] * sp.Add(*(ci * cj * cs.v[j] * sp.cos(cs.q[i] - cs.q[j])
                                           for i, ci in arms.items() for j, cj in arms.items())))
        terms.append(cs.inertia[k] * cs.v[k])
    return sp.Add(*terms)
