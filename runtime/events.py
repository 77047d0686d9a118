"""Locating an event (a scalar function of the state crossing zero) between two samples of an integrator.

Shared by the rigid mode (gap closing, sticking torque falling through zero) and the sticking mode of the
compliant runs: ``first_event`` finds the first crossing among a locked set's components on a call's samples,
``earliest`` locates it. ``f(x) -> (g, dg/dt)`` is a CasADi Function of the state; time in s.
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
    """Time and state in (ta, tb] where g = f(x)[0] crosses zero, by Newton steps on g' safeguarded by
    bisection, each a re-integration from (ta, xa) with ``integ.sample``. ``end``: (g, dg/dt) at tb when the
    caller has them (a sample): the first guess is then the root of the cubic Hermite on [ta, tb] rather than
    a Newton step from ta (which crawls by halving when the state leaves the stopper slowly: a bounce of a
    chatter cascade). Where Newton overshoots (the new iterate is across the zero from the last one) the
    secant through the two is taken instead: near the zero the re-integrated g carries the integrator's error
    (~1e-13 rad at rtol 1e-10), and Newton's analytic slope then ping-pongs across it for many re-integrations.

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
    guess = None
    # only across a clear crossing: a state resting on the stopper reads gaps of a few ulps at both ends, and a
    # guess next to ta would then creep along it instead of bisecting its way through the interval
    if end is not None and abs(end[0]) > EVENT_TOL:
        s = _hermite_root(g0, d0, end[0], end[1], tb - ta, rising)
        guess = None if s is None else ta + s * (tb - ta)
    if guess is None and d0 != 0:
        guess = ta - g0 / d0
    te = guess if guess is not None and lo < guess < hi else 0.5 * (lo + hi)
    xe = xa
    last = None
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
        if last is not None and (last[1] > 0) != (g > 0) and last[1] != g:
            step = te - g * (te - last[0]) / (g - last[1])
        else:
            step = te - g / d if d != 0 else None
        last = (te, g)
        te = step if step is not None and lo < step < hi else 0.5 * (lo + hi)
    if rising and float(f(xe)[0]) > EVENT_TOL:
        # the last iterate overshot: step back to the bracket's low end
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
    """The first event of a locked set's components (``mechanics.LockedSet``: ``events`` mapped, ``rising``) on
    the samples xf of a call from x (h apart): (k, [(index, ends)]), k the index of the first sample past an
    event, the components crossing there with (h, dh/dt) at that sample (None for a graze); None without an
    event. An event: a free gap turning positive or a locked torque negative. A gap that rises above zero and
    falls back between two samples is caught from the cubic through the samples' gaps and rates."""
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
