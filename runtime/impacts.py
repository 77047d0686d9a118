"""Find and measure impacts of a compliant run without a nanosecond output grid.

An impact lasts ~1e-8 s; the run is sampled every ~1e-3 s. The contact impulse P(t) = int T dt,
integrated as a quadrature alongside the state, grows only during contact, so an output interval
in which P grows by more than ``threshold`` contains contact. Each such window is re-integrated from
its first sample (same solver and tolerances) on a finer grid, recursively, until a window is at most
``LEAF`` impact durations long; that leaf is sampled with ``DENSE`` points per nominal impact duration,
and contact start and end are located by cubic Hermite interpolation (values and derivatives f(x))
between samples, so their error is O(h^4) rather than O(h).

Definitions (the paper's, section 2 and appendix): penetration delta = theta2 - theta1 - phi_s;
contact starts when delta crosses 0 upwards and ends when the contact force k delta + c delta'
returns to zero (eq 18: no adhesion). chi_eff = -delta'(end) / delta'(start).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .integrate import Integrator, Trajectory

LEAF = 40          # a window shorter than LEAF nominal durations is sampled densely
DENSE = 50         # samples per nominal impact duration in a leaf window
SPLIT = 64         # sub-intervals when a window is refined
THRESHOLD = 1e-12  # N m s; an impact at relative speed v carries ~(1 + chi) I v ~ 1e-4 v N m s here


@dataclass(frozen=True)
class Impact:
    """One contact phase. Times in s, angles in rad, rates in rad/s, energies in J, impulse in N m s."""

    t: float              # contact start (delta = 0, closing)
    duration: float       # start to zero contact force
    theta1: float         # at the start
    theta2: float
    v_before: float       # delta' at the start (> 0: closing)
    v_after: float        # delta' at the end (< 0: opening)
    chi: float            # -v_after / v_before
    energy_lost: float    # E(start) - E(end), E including the stopper's elastic energy
    impulse: float        # int T dt over the contact
    max_penetration: float
    momentum_change: float = float("nan")   # H(end) - H(start) [kg m^2/s]; the impulse is internal

    def as_dict(self) -> dict:
        return asdict(self)


def _hermite(t0, t1, y0, y1, d0, d1, t):
    h = t1 - t0
    s = (t - t0) / h
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1


def _root(t0, t1, y0, y1, d0, d1) -> float:
    """Root of the cubic Hermite interpolant on [t0, t1] with y0, y1 of opposite signs (bisection)."""
    lo, hi, ylo = t0, t1, y0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        ym = _hermite(t0, t1, y0, y1, d0, d1, mid)
        if (ym > 0) == (ylo > 0):
            lo, ylo = mid, ym
        else:
            hi = mid
    return 0.5 * (lo + hi)


class ImpactFinder:
    """Re-integrates contact windows of a run made by ``integrator`` and measures each impact."""

    def __init__(self, integrator: Integrator, threshold: float = THRESHOLD):
        self.integ = integrator
        m, v = integrator.model, integrator.params.values
        self.k, self.c, self.r, self.phi_s = v["k"], v["c"], v["r"], v["phi_s"]
        self.duration = m.impact_duration(v)
        self.threshold = threshold
        self._energy = m.function("energy") if m.has("energy") else None
        self._momentum = m.function("angular_momentum") if m.has("angular_momentum") else None
        self._p = list(integrator.params.vector)

    def find(self, traj: Trajectory) -> list[Impact]:
        if traj.impulse is None:
            return []
        grown = np.diff(traj.impulse) > self.threshold
        impacts: list[Impact] = []
        for i0, i1 in _runs(grown):
            impacts += self._window(traj.t[i0], traj.x[i0], traj.t[i1] - traj.t[i0])
        return impacts

    def _window(self, t0: float, x0: np.ndarray, span: float) -> list[Impact]:
        if span <= LEAF * self.duration:
            n = max(8, int(np.ceil(span / self.duration * DENSE)))
            xs, _, _ = self.integ.sample(x0, span, n)
            ts = t0 + span * np.arange(n + 1) / n
            return self._measure(ts, np.vstack([x0, xs]))
        xs, ps, _ = self.integ.sample(x0, span, SPLIT)
        ts = t0 + span * np.arange(SPLIT + 1) / SPLIT
        xs = np.vstack([x0, xs])
        grown = np.diff(np.concatenate([[0.0], ps])) > self.threshold
        out: list[Impact] = []
        for i0, i1 in _runs(grown):
            out += self._window(ts[i0], xs[i0], ts[i1] - ts[i0])
        return out

    def _measure(self, ts: np.ndarray, xs: np.ndarray) -> list[Impact]:
        fs = self.integ.xdot(xs)
        delta = xs[:, 1] - xs[:, 0] - self.phi_s
        rate = xs[:, 3] - xs[:, 2]
        accel = fs[:, 3] - fs[:, 2]
        force = self.k * delta + self.c * rate
        dforce = self.k * rate + self.c * accel
        impacts = []
        i = 0
        n = len(ts)
        while i < n - 1:
            if not (delta[i] <= 0 < delta[i + 1]):
                i += 1
                continue
            # the force switches on at delta = 0 within ~1/r rad, far inside one sample step, so the
            # start and the state there come from the force-free side (sample i) by Taylor expansion
            ta = ts[i] + _first_root(delta[i], rate[i], accel[i], ts[i + 1] - ts[i])
            j = i + 1
            while j < n - 1 and not (force[j] > 0 >= force[j + 1]):
                j += 1
            if j >= n - 1:
                break  # contact runs past the window; the window builder makes this rare
            # the force is C1 at its zero (Hermite is exact to O(h^4)); the state there from the free side
            tb = _root(ts[j], ts[j + 1], force[j], force[j + 1], dforce[j], dforce[j + 1])
            xa = _taylor(xs[i], fs[i], ta - ts[i])
            xb = _taylor(xs[j + 1], fs[j + 1], tb - ts[j + 1])
            va, vb = xa[3] - xa[2], xb[3] - xb[2]
            impacts.append(Impact(
                t=float(ta), duration=float(tb - ta), theta1=float(xa[0]), theta2=float(xa[1]),
                v_before=float(va), v_after=float(vb), chi=float(-vb / va) if va else float("nan"),
                energy_lost=self._energy_lost(xa, xb),
                impulse=float(self._impulse(ts, force, delta, i, j)),
                max_penetration=float(delta[i:j + 2].max()), momentum_change=self._momentum_change(xa, xb)))
            i = j + 1
        return impacts

    def _energy_lost(self, xa, xb) -> float:
        """E(start) - E(end) with the stopper's elastic energy k delta^2 U(delta) / 2 at the end counted
        as lost: the adhesion cut switches the force off at that penetration and never returns it."""
        if self._energy is None:
            return float("nan")
        d = xb[1] - xb[0] - self.phi_s
        elastic = 0.5 * self.k * d * d * 0.5 * (1.0 + np.tanh(self.r * d))
        return float(self._energy(xa, self._p)) - (float(self._energy(xb, self._p)) - elastic)

    def _momentum_change(self, xa, xb) -> float:
        if self._momentum is None:
            return float("nan")
        return float(self._momentum(xb, self._p)) - float(self._momentum(xa, self._p))

    @staticmethod
    def _impulse(ts, force, delta, i, j) -> float:
        seg = np.clip(force[i:j + 2], 0, None) * (delta[i:j + 2] > 0)
        return float(np.trapezoid(seg, ts[i:j + 2]))


def _taylor(x: np.ndarray, f: np.ndarray, s: float) -> np.ndarray:
    """State s seconds from a force-free sample: positions to second order, rates to first."""
    q, v, a = x[:2], x[2:], f[2:]
    return np.concatenate([q + v * s + 0.5 * a * s * s, v + a * s])


def _first_root(d: float, v: float, a: float, h: float) -> float:
    """Smallest s in [0, h] with d + v s + a s^2 / 2 = 0 (d <= 0, closing); h if none."""
    if a == 0.0:
        return min(h, -d / v) if v > 0 else h
    disc = v * v - 2.0 * a * d
    if disc < 0:
        return h
    roots = sorted(r for r in ((-v + np.sqrt(disc)) / a, (-v - np.sqrt(disc)) / a) if r >= 0)
    return float(min(roots[0], h)) if roots else h


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs (i0, i1) of sample windows covering each run of consecutive True intervals.

    Interval k lies between samples k and k + 1; a run k0..k1 gives the window (k0, k1 + 1).
    """
    out = []
    k = 0
    n = len(mask)
    while k < n:
        if mask[k]:
            k0 = k
            while k + 1 < n and mask[k + 1]:
                k += 1
            out.append((k0, k + 1))
        k += 1
    return out
