"""Locating an event (a scalar function of the state crossing zero) between two samples of an integrator.

Shared by the rigid mode (gap closing, sticking torque falling through zero) and the sticking mode of the
compliant runs. ``f(x) -> (g, dg/dt)`` is a CasADi Function of the state; time in s.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

EVENT_TOL = 1e-14     # |g| at a located event: rad for a gap, N m for a torque
MAX_ITER = 40         # secant/Newton iterations; bisection keeps the bracket, so this bounds the cost


def locate(f: ca.Function, integ, ta: float, xa: np.ndarray, tb: float, rising: bool) -> tuple[float, np.ndarray]:
    """Time and state in (ta, tb] where g = f(x)[0] crosses zero, by Newton steps on g' safeguarded by
    bisection, each a re-integration from (ta, xa) with ``integ.sample``.

    ``rising``: the event is g going from <= 0 to > 0 (a gap closing); else from >= 0 to < 0. For a rising
    event the returned state is on the near side (g <= EVENT_TOL), so that the caller applies its jump to
    a state that has not yet crossed.
    """
    g0, d0 = (float(v) for v in f(xa))
    if rising:
        # the caller's start is before the event by construction (a sample, or the state an impact left on the
        # stopper); a gap a few ulps above zero there is rounding, not a crossing already passed
        g0 = min(g0, 0.0)
    lo, hi = ta, tb
    newton = ta - g0 / d0 if d0 != 0 else None
    te = newton if newton is not None and lo < newton < hi else 0.5 * (lo + hi)
    xe = xa
    for _ in range(MAX_ITER):
        xe = integ.sample(xa, te - ta, 1)[0][-1] if te > ta else xa
        g, d = (float(v) for v in f(xe))
        before = (g <= 0) if rising else (g >= 0)
        if before:
            lo = te
        else:
            hi = te
        if abs(g) < EVENT_TOL or hi - lo < 1e-15 * max(1.0, abs(hi)):
            break
        step = te - g / d if d != 0 else None
        te = step if step is not None and lo < step < hi else 0.5 * (lo + hi)
    if rising and float(f(xe)[0]) > EVENT_TOL:
        # the last iterate overshot: step back to the bracket's low end
        xe = integ.sample(xa, lo - ta, 1)[0][-1] if lo > ta else xa
        te = lo
    return te, xe
