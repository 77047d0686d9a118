"""Kinematics, kinetic and potential energy, and angular momentum about the upper hinge.

Positions, with the upper hinge at the origin, x to the right and y up:

    COM1 = d1 (sin theta1, -cos theta1)
    knee = l1 (sin theta1, -cos theta1)
    COM2 = knee + d2 (sin theta2, -cos theta2)

T = sum_i (m_i |v_i|^2 + J_i omega_i^2) / 2,  V = sum_i m_i g y_i  (datum at the upper hinge, eq 1).
For uniform rods (d = l/2, J = m l^2/12) these reduce to the paper's eq 1.
"""

from __future__ import annotations

import sympy as sp

from . import symbols as s


def _unit(theta: sp.Expr) -> sp.Matrix:
    return sp.Matrix([sp.sin(theta), -sp.cos(theta)])


def com_positions(q: tuple = s.Q) -> tuple[sp.Matrix, sp.Matrix]:
    """Centres of mass of link 1 and link 2 as 2-vectors [m]."""
    th1, th2 = q
    p1 = s.d1 * _unit(th1)
    p2 = s.l1 * _unit(th1) + s.d2 * _unit(th2)
    return p1, p2


def com_velocities(q: tuple = s.Q, v: tuple = s.V) -> tuple[sp.Matrix, sp.Matrix]:
    """Velocities of the centres of mass [m/s]: the position Jacobians times (omega1, omega2)."""
    qv = sp.Matrix(q)
    vv = sp.Matrix(v)
    return tuple(p.jacobian(qv) * vv for p in com_positions(q))


def kinetic_energy(q: tuple = s.Q, v: tuple = s.V) -> sp.Expr:
    """T = sum (m |v_com|^2 + J omega^2) / 2 [J]."""
    v1, v2 = com_velocities(q, v)
    w1, w2 = v
    return (s.m1 * v1.dot(v1) + s.J1 * w1**2 + s.m2 * v2.dot(v2) + s.J2 * w2**2) / 2


def potential_energy(q: tuple = s.Q) -> sp.Expr:
    """V = sum m g y_com [J], datum at the upper hinge (eq 1)."""
    p1, p2 = com_positions(q)
    return s.g * (s.m1 * p1[1] + s.m2 * p2[1])


def angular_momentum(q: tuple = s.Q, v: tuple = s.V) -> sp.Expr:
    """H about the upper hinge [kg m^2/s]: sum (r_com x m v_com + J omega), z component."""
    (p1, p2), (v1, v2) = com_positions(q), com_velocities(q, v)

    def cross(a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
        return a[0] * b[1] - a[1] * b[0]

    w1, w2 = v
    return s.m1 * cross(p1, v1) + s.J1 * w1 + s.m2 * cross(p2, v2) + s.J2 * w2
