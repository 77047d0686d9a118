"""Euler-Lagrange equations (eq 4) in mass-matrix form, for a chain of any number of links.

    d/dt (dL/d omega_i) - dL/d theta_i = Q_i,   L = T - V

is rearranged as

    M(q) a + h(q, v) = Q(q, v, u),

with M = d^2 T / d v^2 (symmetric, positive definite), h the Coriolis, centripetal and gravity terms,
and Q the generalised forces (contact torques, joint inputs). For two links with Q = 0 this is eqs 5-6.
No closed-form inverse of M is formed: the generated code solves M a = f (``derive.linsolve``).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.simplify.fu import TR5, TR10i

from . import energies
from . import symbols as s


@dataclass(frozen=True)
class EquationsOfMotion:
    """M(q) a + h(q, v) = Q in the chain's symbols (``q``, ``v``, ``a``: theta, omega, alpha)."""

    mass_matrix: sp.Matrix  # N x N, depends on q only
    bias: sp.Matrix  # N x 1 h(q, v)
    lagrangian: sp.Expr
    q: tuple[sp.Symbol, ...] = s.Q
    v: tuple[sp.Symbol, ...] = s.V
    a: tuple[sp.Symbol, ...] = s.A

    def residual(self, forces: sp.Matrix | None = None) -> sp.Matrix:
        """M a + h - Q: the left-hand side of eqs 5-6 (Q = 0) or 7-8, 15-16 (Q = contact)."""
        res = self.mass_matrix * sp.Matrix(self.a) + self.bias
        return res if forces is None else res - forces


def trig_simplify(expr: sp.Expr) -> sp.Expr:
    """The simplification an Euler-Lagrange equation written with cos(theta_i) cos(theta_j) + sin sin needs:
    expand, sin^2 -> 1 - cos^2 (TR5), expand again (the squares cancel), sums of products of sines and cosines
    -> sines and cosines of differences (TR10i), common factors out. On the two-link M and h this is exactly
    what ``sp.simplify`` returns (tests/derive/test_mechanics.py compares them). ``energies`` writes T with
    cos(theta_i - theta_j) already, so the derivation below needs only the last step."""
    return sp.factor_terms(TR10i(sp.expand(TR5(sp.expand(expr)))))


def euler_lagrange(T: sp.Expr, V: sp.Expr, q: tuple = s.Q, v: tuple = s.V, a: tuple = s.A) -> EquationsOfMotion:
    """Apply eq 4 to L = T - V given in the plain state symbols; return the mass-matrix form.

    d/dt (dL/d omega_i) is taken by the chain rule in the plain symbols (L does not depend on t):
    sum_j d^2L/(d omega_i d theta_j) omega_j + d^2L/(d omega_i d omega_j) alpha_j, so that
    M_ij = d^2L/(d omega_i d omega_j) and h_i = sum_j d^2L/(d omega_i d theta_j) omega_j - dL/d theta_i
    (tests/derive/test_mechanics.py compares this with differentiating theta_i(t) in time). With T in
    cos(theta_i - theta_j) (``energies``) every term is already a product of the chain's parameters, rates and
    sines and cosines of angle differences: expanding and taking common factors out is the whole
    simplification (no trigonometric identity is needed, so the cost grows like N^4 terms, not worse)."""
    L = sp.expand(T - V)
    momenta = [sp.diff(L, w) for w in v]
    n = len(v)
    M = sp.Matrix(n, n, lambda i, j: sp.factor_terms(sp.expand(sp.diff(momenta[i], v[j]))))
    h = sp.Matrix([sp.factor_terms(sp.expand(sum((sp.diff(p, qj) * vj for qj, vj in zip(q, v)), sp.Integer(0))
                                             - sp.diff(L, qi))) for p, qi in zip(momenta, q)])
    return EquationsOfMotion(mass_matrix=M, bias=h, lagrangian=(T - V), q=tuple(q), v=tuple(v), a=tuple(a))


def chain(cs: s.ChainSymbols) -> EquationsOfMotion:
    """The unrestrained chain of ``cs``'s links (for two links: section 2.1, eqs 1-6)."""
    return euler_lagrange(energies.kinetic_energy(cs), energies.potential_energy(cs), cs.q, cs.v, cs.a)


def double_pendulum() -> EquationsOfMotion:
    """The unrestrained double pendulum of section 2.1 for general links (eqs 1-6): the chain of two links
    derived by the general route."""
    return chain(s.chain_symbols(2))


def conjugate_momenta(T: sp.Expr, v: tuple = s.V) -> tuple[sp.Expr, ...]:
    """p_i = dL/d omega_i = dT/d omega_i (V does not depend on the velocities)."""
    return tuple(sp.diff(T, w) for w in v)
