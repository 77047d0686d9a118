"""Events (a scalar function of the state crossing zero: a gap closing, a sticking torque falling through zero)
between an integrator's samples, for the rigid and sticking modes: ``first_event`` finds the first crossing among a
locked set's components, ``earliest`` locates it. ``f(x) -> (g, dg/dt)`` is a CasADi Function; time in s.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

EVENT_TOL = 1e-14     # |g| at a located event: rad for a gap, N m for a torque
MAX_ITER = 40         # secant/Newton iterations; bisection keeps the bracket, so this bounds the cost


def _hermite_root(g0: float, d0: float, g1: float, d1: float, h: float, rising: bool) -> float | None:
    """The first s in (0, 1) where the cubic Hermite with end values g0, g1 and end rates d0, d1 (per second,
    over h seconds) crosses zero the event's way, or None."""
    a, b = 2 * g0 - 2 * g1 + h * (d0 + d1), -3 * g0 + 3 * g1 - h * (2 * d0 + d1)
    roots = np.roots([a, b, h * d0, g0])
    for s in sorted(r.real for r in roots if abs(r.imag) < 1e-12 and 0 < r.real < 1):
        slope = (3 * a * s + 2 * b) * s + h * d0
        if (slope > 0) == rising:
            return float(s)
    return None


def locate(f: ca.Function, integ, ta: float, xa: np.ndarray, tb: float, rising: bool,
           end: tuple[float, float] | None = None) -> tuple[float, np.ndarray]:
    """Time and state in (ta, tb] where g = f(x)[0] crosses zero: Newton on g' safeguarded by bisection, each
    step a re-integration from (ta, xa) (``integ.sample``). ``end``: (g, dg/dt) at tb where known; the first guess
    is then the cubic Hermite's root (a Newton step from ta crawls by halving when the state leaves the stopper
    slowly). Across the zero from the last iterate the secant is taken: there g carries the integrator's error
    (~1e-13 rad at rtol 1e-10), across which Newton's analytic slope ping-pongs.

    ``rising``: g from <= 0 to > 0 (a gap closing), else from >= 0 to < 0. A rising event's state is on the near
    side (g <= EVENT_TOL): the caller's jump applies to a state not yet across.
    """
    g0, d0 = (float(v) for v in f(xa))
    if rising:      # the start is before the event by construction: a gap a few ulps above zero is rounding
        g0 = min(g0, 0.0)
    lo, hi = ta, tb
    guess = None
    # only across a clear crossing: at rest on the stopper (gaps of a few ulps at both ends) a guess next to ta
    # would creep along it instead of bisecting through the interval
    if end is not None and abs(end[0]) > EVENT_TOL:
        s = _hermite_root(g0, d0, end[0], end[1], tb - ta, rising)
        guess = None if s is None else ta + s * (tb - ta)
    if guess is None and d0 != 0:
        guess = ta - g0 / d0
    te = guess if guess is not None and lo < guess < hi else 0.5 * (lo + hi)
    xe, last = xa, None
    for _ in range(MAX_ITER):
        xe = integ.sample(xa, te - ta, 1)[0][-1] if te > ta else xa
        g, d = (float(v) for v in f(xe))
        if (g <= 0) if rising else (g >= 0):
            lo = te
        else:
            hi = te
        if abs(g) < EVENT_TOL or hi - lo < 1e-15 * max(1.0, abs(hi)):
            break
        if last is not None and (last[1] > 0) != (g > 0) and last[1] != g:
            step = te - g * (te - last[0]) / (g - last[1])
        else:
            step = te - g / d if d != 0 else None
        last = (te, g)
        te = step if step is not None and lo < step < hi else 0.5 * (lo + hi)
    if rising and float(f(xe)[0]) > EVENT_TOL:     # the last iterate overshot: back to the bracket's low end
        xe = integ.sample(xa, lo - ta, 1)[0][-1] if lo > ta else xa
        te = lo
    return te, xe


def earliest(locked, integ, ta: float, xa: np.ndarray, tb: float, which) -> tuple[float, np.ndarray, int]:
    """The earliest in (ta, tb] of the components ``which`` ((index, ends) from ``first_event``) of a locked set,
    each located by ``locate``: (time, state, index)."""
    best = None
    for k, ends in which:
        te, xe = locate(locked.event(k), integ, ta, xa, tb, rising=locked.rising[k], end=ends)
        if best is None or te < best[0]:
            best = (te, xe, k)
    return best


def first_event(locked, x: np.ndarray, xf: np.ndarray, h: float):
    """The first event (a free gap turning positive, a locked torque negative) of a locked set's components
    (``mechanics.LockedSet``) on the samples xf of a call from x, h apart: (k, [(index, ends)]), k the index of the
    first sample past it, the components crossing there with (g, dg/dt) at that sample (None for a graze: a gap
    above zero and back between two samples, from the cubic through their gaps and rates); None without one."""
    if locked.events is None:
        return None
    both = np.vstack([x, xf])
    g, d = (np.array(v).reshape(-1, len(both)) for v in locked.mapped(len(both))(both.T))
    first: dict[int, list] = {}
    for j, rising in enumerate(locked.rising):
        hit = _crossing(g[j], d[j], rising, h)
        if hit is not None:
            first.setdefault(hit[0], []).append((j, hit[1]))
    if not first:
        return None
    k = min(first)
    return k, first[k]


def _crossing(g: np.ndarray, d: np.ndarray, rising: bool, h: float):
    """(k, ends) of one event function on the samples (index 0 the call's start), or None."""
    if not rising:
        below = np.nonzero(g[1:] < 0)[0]
        if not len(below):
            return None
        k = int(below[0])
        return k, (float(g[k + 1]), float(d[k + 1]))
    up = np.nonzero(g[1:] > 0)[0]
    last = int(up[0]) + 1 if len(up) else len(g)
    for k in np.nonzero((d[:last - 1] > 0) & (d[1:last] < 0))[0] + 1:
        if _cubic_max(g[k - 1], g[k], d[k - 1] * h, d[k] * h) > 0:
            return int(k) - 1, None     # a graze: the sample past it is not across the zero
    if not len(up):
        return None
    k = last - 1
    return k, (float(g[k + 1]), float(d[k + 1]))


def _cubic_max(g0: float, g1: float, d0: float, d1: float, n: int = 64) -> float:
    """Largest value on [0, 1] of the cubic Hermite with end values g0, g1 and end slopes d0, d1
    (slopes per unit interval: rates times the interval length)."""
    s = np.linspace(0.0, 1.0, n)
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return float(np.max(h00 * g0 + h10 * d0 + h01 * g1 + h11 * d1))
