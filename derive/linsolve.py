"""Solving M(q) a = f in the generated code: an LDL^T factorisation written out as SymPy expressions.

No closed-form inverse (Cramer's rule, the adjugate) is ever formed: for N links that grows like N! terms.
``LDL`` builds the factor M = L D L^T (L unit lower triangular, D diagonal; no pivoting, M is symmetric
positive definite for a regular chain, see ``geometry.Chain.check_regular``) entry by entry, each entry an
expression of the entries before it, and solves by forward and back substitution. The entries are shared
subtrees, so that the printers' common-subexpression elimination evaluates each once: the generated code
computes the factor once per call, ~N^3/6 multiply-adds, and every solve with it (the accelerations, M^-1 e of
each contact, its effective inertia 1/(e^T M^-1 e)) costs ~N^2.
"""

from __future__ import annotations

import sympy as sp


class LDL:
    """M = L D L^T of a symmetric N x N SymPy matrix (only its lower triangle is read)."""

    def __init__(self, M: sp.Matrix):
        n = M.rows
        if M.cols != n:
            raise ValueError(f"LDL: a square matrix is needed, not {M.rows} x {M.cols}")
        self.n = n
        lower: list[list[sp.Expr]] = [[sp.Integer(0)] * n for _ in range(n)]
        pivots: list[sp.Expr] = []
        for j in range(n):
            pivots.append(M[j, j] - sp.Add(*(lower[j][k] ** 2 * pivots[k] for k in range(j))))
            for i in range(j + 1, n):
                lower[i][j] = (M[i, j] - sp.Add(*(lower[i][k] * lower[j][k] * pivots[k] for k in range(j)))) / pivots[j]
        self.lower, self.pivots = lower, pivots

    def forward(self, b) -> list[sp.Expr]:
        """y with L y = b."""
        y: list[sp.Expr] = []
        for i in range(self.n):
            y.append(b[i] - sp.Add(*(self.lower[i][k] * y[k] for k in range(i))))
        return y

    def solve(self, b) -> sp.Matrix:
        """x with M x = b (column)."""
        z = [yi / di for yi, di in zip(self.forward(b), self.pivots)]
        x: list[sp.Expr] = [sp.Integer(0)] * self.n
        for i in reversed(range(self.n)):
            x[i] = z[i] - sp.Add(*(self.lower[k][i] * x[k] for k in range(i + 1, self.n)))
        return sp.Matrix(x)

    def inverse_quadratic(self, e) -> sp.Expr:
        """e^T M^-1 e = sum_i y_i^2 / D_i with L y = e."""
        return sp.Add(*(yi**2 / di for yi, di in zip(self.forward(e), self.pivots)))
