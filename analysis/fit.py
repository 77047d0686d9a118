"""Least-squares fits of the paper's envelope laws, in numpy (Levenberg-Marquardt, analytic Jacobians).

- eq 22 (envelope of the angular momentum): H_env(t) = A exp(-(t / alpha)^beta)
- eq 23 (angular frequency): omega(t) = B - C exp(-t / tau)

Both are fitted to per-cycle points (peaks of H; 2 pi / period) by minimising the squared residuals in
the quantity itself, and R^2 = 1 - SS_res / SS_tot is reported on those points.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Fit:
    names: tuple[str, ...]
    values: tuple[float, ...]
    r2: float
    points: int
    converged: bool

    def as_dict(self) -> dict:
        return {**dict(zip(self.names, self.values)), "R2": self.r2, "points": self.points,
                "converged": self.converged}

    def __getitem__(self, name: str) -> float:
        return self.values[self.names.index(name)]


def levenberg_marquardt(residual: Callable[[np.ndarray], np.ndarray], jacobian: Callable[[np.ndarray], np.ndarray],
                        p0: np.ndarray, max_iter: int = 500, tol: float = 1e-13) -> tuple[np.ndarray, bool]:
    p = np.asarray(p0, dtype=float)
    lam = 1e-3
    r = residual(p)
    cost = r @ r
    for _ in range(max_iter):
        J = jacobian(p)
        A = J.T @ J
        g = J.T @ r
        step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-300), -g)
        trial = p + step
        rt = residual(trial)
        ct = rt @ rt
        if np.isfinite(ct) and ct < cost:
            small = abs(cost - ct) <= tol * max(cost, 1e-300) or np.linalg.norm(step) <= tol * (1 + np.linalg.norm(p))
            p, r, cost = trial, rt, ct
            lam = max(lam / 10, 1e-15)
            if small:
                return p, True
        else:
            lam *= 10
            if lam > 1e15:
                return p, True  # no downhill step left: at a minimum to machine precision
    return p, False


def _r2(y: np.ndarray, model: np.ndarray) -> float:
    ss_res = float(np.sum((y - model) ** 2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


def stretched_exponential(t: np.ndarray, y: np.ndarray) -> Fit:
    """A exp(-(t/alpha)^beta) through (t, y), y > 0, t > 0 (eq 22's envelope)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if len(t) < 4:
        return Fit(("A", "alpha", "beta"), (np.nan,) * 3, np.nan, len(t), False)
    slope, icpt = np.polyfit(t, np.log(y), 1)                     # beta = 1 start
    q0 = np.array([icpt, np.log(1.0 / max(-slope, 1e-6)), 0.0])   # (ln A, ln alpha, ln beta)

    def model(q):
        return np.exp(q[0] - (t / np.exp(q[1])) ** np.exp(q[2]))

    def res(q):
        return model(q) - y

    def jac(q):
        beta = np.exp(q[2])
        s = (t / np.exp(q[1])) ** beta
        f = model(q)
        return np.column_stack([f, f * s * beta, -f * s * np.log(np.maximum(t / np.exp(q[1]), 1e-300)) * beta])

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        q, ok = levenberg_marquardt(res, jac, q0)
        values = (float(np.exp(q[0])), float(np.exp(q[1])), float(np.exp(q[2])))
        r2 = _r2(y, model(q))
    # no decay (chi = 1) drives alpha to infinity: report that as not converged rather than overflow
    ok = ok and all(np.isfinite(values)) and np.isfinite(r2) and values[1] < 1e6 * max(t[-1], 1.0)
    return Fit(("A", "alpha", "beta"), values, r2, len(t), bool(ok))


def exponential_chirp(t: np.ndarray, w: np.ndarray) -> Fit:
    """B - C exp(-t/tau) through (t, w) (eq 23)."""
    t, w = np.asarray(t, float), np.asarray(w, float)
    if len(t) < 4:
        return Fit(("B", "C", "tau"), (np.nan,) * 3, np.nan, len(t), False)
    tail = w[len(w) // 2:]
    q0 = np.array([tail.mean(), tail.mean() - w[0], np.log(max(t[-1] / 4, 1e-3))])

    def model(q):
        return q[0] - q[1] * np.exp(-t / np.exp(q[2]))

    def res(q):
        return model(q) - w

    def jac(q):
        e = np.exp(-t / np.exp(q[2]))
        return np.column_stack([np.ones_like(t), -e, -q[1] * e * t / np.exp(q[2])])

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        q, ok = levenberg_marquardt(res, jac, q0)
        values = (float(q[0]), float(q[1]), float(np.exp(q[2])))
        r2 = _r2(w, model(q))
    ok = ok and all(np.isfinite(values)) and np.isfinite(r2)
    return Fit(("B", "C", "tau"), values, r2, len(t), bool(ok))
