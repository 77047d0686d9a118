"""Euler-Lagrange equations (eq 4) in mass-matrix form.

    d/dt (dL/d omega_i) - dL/d theta_i = Q_i,   L = T - V

is rearranged as

    M(q) a + h(q, v) = Q(q, v, u),

with M = d^2 T / d v^2 (symmetric, positive definite), h the Coriolis, centripetal and gravity terms,
and Q the generalised forces (contact torque, joint inputs). With Q = 0 this is eqs 5-6.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.simplify.fu import TR5, TR10i

from . import energies
from . import symbols as s


@dataclass(frozen=True)
class EquationsOfMotion:
    """M(q) a + h(q, v) = Q, with the state symbols of ``symbols`` (theta, omega, alpha)."""

    mass_matrix: sp.Matrix  # 2x2, depends on q only
    bias: sp.Matrix  # 2x1 h(q, v)
    lagrangian: sp.Expr

    def residual(self, forces: sp.Matrix | None = None) -> sp.Matrix:
        """M a + h - Q: the left-hand side of eqs 5-6 (Q = 0) or 7-8, 15-16 (Q = contact)."""
        res = self.mass_matrix * sp.Matrix(s.A) + self.bias
        return res if forces is None else res - forces

    def accelerations(self, forces: sp.Matrix) -> sp.Matrix:
        """a = M^-1 (Q - h) by Cramer's rule on the 2x2 system (compact for CSE)."""
        M = self.mass_matrix
        rhs = forces - self.bias
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        return sp.Matrix([
            (M[1, 1] * rhs[0] - M[0, 1] * rhs[1]) / det,
            (M[0, 0] * rhs[1] - M[1, 0] * rhs[0]) / det,
        ])


def trig_simplify(expr: sp.Expr) -> sp.Expr:
    """The simplification the Euler-Lagrange equations need, as the few identities it takes: expand,
    sin^2 -> 1 - cos^2 (TR5), expand again (the squares cancel), sums of products of sines and cosines ->
    sines and cosines of theta1 - theta2 (TR10i), common factors out. On M and h this is exactly what
    ``sp.simplify`` returns (tests/derive/test_mechanics.py compares them), in ~1/20 of the time
    (simplify tries every strategy and keeps the shortest: ~0.5-1 s of every cold ``generate``)."""
    return sp.factor_terms(TR10i(sp.expand(TR5(sp.expand(expr)))))


def euler_lagrange(T: sp.Expr, V: sp.Expr) -> EquationsOfMotion:
    """Apply eq 4 to L = T - V given in the plain state symbols; return the mass-matrix form.

    d/dt (dL/d omega_i) is taken by the chain rule in the plain symbols (L does not depend on t):
    sum_j d^2L/(d omega_i d theta_j) omega_j + d^2L/(d omega_i d omega_j) alpha_j, so that
    M_ij = d^2L/(d omega_i d omega_j) and h_i = sum_j d^2L/(d omega_i d theta_j) omega_j - dL/d theta_i.
    The same polynomials in sines, cosines and rates as differentiating theta_i(t) in time, hence the same
    M and h after ``trig_simplify`` (which expands first; tests/derive/test_mechanics.py compares the two
    routes), in half the time (SymPy differentiates by a Derivative slowly)."""
    # expanded: a sum of monomials differentiates in 2/3 of the time of the nested products, and
    # trig_simplify expands first anyway
    L = sp.expand(T - V)
    momenta = [sp.diff(L, v) for v in s.V]
    M = sp.Matrix(len(s.V), len(s.V), lambda i, j: trig_simplify(sp.diff(momenta[i], s.V[j])))
    h = sp.Matrix([trig_simplify(sum((sp.diff(p, q) * v for q, v in zip(s.Q, s.V)), sp.Integer(0))
                                 - sp.diff(L, q_i)) for p, q_i in zip(momenta, s.Q)])
    return EquationsOfMotion(mass_matrix=M, bias=h, lagrangian=(T - V))


def double_pendulum() -> EquationsOfMotion:
    """The unrestrained double pendulum of section 2.1 for general links (eqs 1-6)."""
    return euler_lagrange(energies.kinetic_energy(), energies.potential_energy())


def conjugate_momenta(T: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """p_i = dL/d omega_i = dT/d omega_i (V does not depend on the velocities)."""
    return tuple(sp.diff(T, v) for v in s.V)
