"""What a run settles on: its Poincaré section and a classification of the attractor it shows.

The section
    The state x = (theta1 .. thetaN [rad], omega1 .. omegaN [rad/s]) at each upward zero crossing of the angular
    momentum H about the hip (the crossings that count the cycles, ``analysis.cycles``), interpolated linearly
    between the two samples around the crossing, over a window after a transient: from
    t0 + ``transient`` (t_end - t0) to t_end (default: the second half of the horizon). Its points are compared
    in units of each coordinate's range over the window's samples (max - min), so a tolerance is relative to
    the motion's size.

The classification (``classify``), first match wins
    ``escaped``        a joint whirled: a stopper's gap fell below -2 pi (the run's ``joint_wrap`` check);
    ``unclassified``   the run stopped before its horizon, or it has no H series;
    ``rest``           every rate stayed below ``rest_rate`` [rad/s] through the window;
    ``sticking``       the links were locked together (phases ``stick`` / ``rigid-stick``) for at least
                       ``stick_fraction`` of the window (the motion is one rigid pendulum's; ``period`` is set
                       when its section also recurs);
    ``period``         period k <= ``max_period``: the smallest k for which the section points k apart, all of
                       them, lie within ``tolerance`` of each other in every coordinate (needs 2k + 1 points);
    ``unclassified``   fewer than ``min_points`` section points: the horizon is too short to say more;
    ``transient``      still losing energy: the window's losses exceed ``energy_tolerance`` of the run's (and the
                       integration's floor, ``ENERGY_FLOOR`` of the energy's size). A passive run with dissipative
                       impacts is not on an attractor while it loses energy, however irregular its section (transient
                       chaos; the note gives the Lyapunov estimate when there is a twin);
    ``chaotic``        with a ``twin`` run (the same run from a start 1e-8 rad away, ``twin_start``): a largest
                       Lyapunov estimate above ``lyapunov_min`` [1/s] with the separation grown >= ``GROWTH``;
    ``quasi-periodic`` the points lie on a closed curve which the return map turns in order (an invariant
                       circle): ordered by their angle about the centroid in the plane of the two principal
                       axes, each point's successor is the same number of places on (+-1) for at least
                       ``ROTATION`` of them, the orbit winds round at least ``WINDING`` times, the angles leave no
                       gap above pi/2 and the radius changes smoothly along the curve;
    ``transient``      the section drifts one way through the window (an orbit not yet at its attractor; or a
                       rotation too slow to tell from one): the net displacement of every k-strided subsequence
                       is at least ``DRIFT`` of its path length, for some k;
    ``chaotic``        otherwise, without a twin: by the return map's non-recurrence (no recurrence, no drift,
                       no invariant circle); with a twin whose estimate is not positive: ``unclassified``.

The largest Lyapunov estimate (``largest_lyapunov``) pairs the n-th section points of the run and its twin,
from the start: ln |d_n| against t_n fitted by least squares up to the first separation above ``SATURATION``
(in range units): the impacts of two nearby runs happen at slightly different times, which spikes a
separation measured on the samples, but not one measured at the crossings of H.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

KINDS = ("rest", "sticking", "period", "transient", "quasi-periodic", "chaotic", "escaped", "unclassified")
STICK_MODES = ("stick", "rigid-stick")
WRAP = -2 * math.pi      # rad: a gap below this is a joint that turned a full turn open (runtime check joint_wrap)
DRIFT = 0.8              # net displacement / path length of a strided subsequence that reads as a drift
ROTATION = 0.9           # share of successors the same number of places on along the curve (+-1)
WINDING = 2.0            # turns round the curve an invariant circle's points make at least
ROUGHNESS = 0.25         # largest median change of the radius along the curve, relative to the median radius
ENERGY_FLOOR = 1e-6       # of the energy's size: a change below it is the integration's, not a loss
GROWTH = 1e3             # growth of the twin's separation that a chaotic estimate needs
SATURATION = 1e-2        # separation (range units) beyond which the twin's pairs are no longer fitted
TWIN_OFFSET = 1e-8       # rad: the twin's start turns every link by this (joint angles unchanged)


@dataclass(frozen=True)
class Section:
    """A Poincaré section: the state at each upward zero crossing of H in [t_from, t_to].

    Attributes
    ----------
    t : numpy.ndarray
        Crossing times [s], shape (n,).
    x : numpy.ndarray
        The state at each crossing, shape (n, NX): theta1 .. thetaN [rad], omega1 .. omegaN [rad/s].
    t_from, t_to : float
        The window [s].
    """

    t: np.ndarray
    x: np.ndarray
    t_from: float
    t_to: float

    def __len__(self) -> int:
        return len(self.t)

    @property
    def nq(self) -> int:
        return self.x.shape[1] // 2

    def coordinate(self, name: str) -> np.ndarray:
        """One coordinate at every crossing: ``theta<i>``, ``omega<i>`` (i from 1), a joint angle ``phi<i>`` =
        theta_i - theta_(i-1) (``knee``: phi2) [rad] or its rate ``phi<i>_rate`` (``knee_rate``) [rad/s]."""
        return coordinate(self.x, name)


def coordinate(x: np.ndarray, name: str) -> np.ndarray:
    """``Section.coordinate`` on states x of shape (n, NX)."""
    x = np.asarray(x, dtype=float).reshape(-1, np.shape(x)[-1] if np.ndim(x) else 0)
    nq = x.shape[1] // 2
    rate = name.endswith("_rate")
    stem = name.removesuffix("_rate")
    if stem == "knee":
        stem = "phi2"
    for prefix, offset in (("theta", 0), ("omega", nq), ("phi", 0)):
        digits = stem.removeprefix(prefix)
        if stem.startswith(prefix) and digits.isdigit() and 1 <= int(digits) <= nq:
            i = int(digits) - 1
            if prefix == "phi":
                if i == 0:
                    break
                base = nq if rate else 0
                return x[:, base + i] - x[:, base + i - 1]
            if rate:
                break
            return x[:, offset + i]
    raise KeyError(f"section coordinate {name!r}: allowed theta1..theta{nq}, omega1..omega{nq}, phi2..phi{nq} "
                   "(knee = phi2) and their rates phi2_rate.. (knee_rate)")


def section(t, x, h, *, t_from: float = -math.inf, t_to: float = math.inf) -> Section:
    """The state at each upward zero crossing of ``h`` (H [kg m^2/s]) with t_from <= t <= t_to.

    ``t`` (n,) [s], ``x`` (n, NX), ``h`` (n,). The crossing time and the state are interpolated linearly between
    the samples k, k+1 with h[k] < 0 <= h[k+1] (samples may repeat a time: both sides of a rigid event)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    h = np.asarray(h, dtype=float)
    k = np.nonzero((h[:-1] < 0) & (h[1:] >= 0))[0]
    w = -h[k] / (h[k + 1] - h[k])
    tc = t[k] + w * (t[k + 1] - t[k])
    xc = x[k] + w[:, None] * (x[k + 1] - x[k])
    keep = (tc >= t_from) & (tc <= t_to)
    lo = float(t_from) if math.isfinite(t_from) else (float(t[0]) if len(t) else 0.0)
    hi = float(t_to) if math.isfinite(t_to) else (float(t[-1]) if len(t) else 0.0)
    return Section(tc[keep], xc[keep].reshape(-1, x.shape[1] if x.ndim == 2 else 0), lo, hi)


def window_start(t0: float, t_end: float, transient: float) -> float:
    """The first time of the window [s]: t0 + transient (t_end - t0)."""
    return t0 + transient * (t_end - t0)


def section_of(run, transient: float = 0.5) -> Section:
    """A run's section over the window after the transient (a fraction of the requested horizon)."""
    t = np.asarray(run.trajectory.t, dtype=float)
    t0 = float(t[0]) if len(t) else 0.0
    t_end = float(getattr(run, "t_end", None) or (t[-1] if len(t) else 0.0))
    h = run.series.get("angular_momentum")
    if h is None or len(t) < 2:
        return Section(np.zeros(0), np.zeros((0, np.shape(run.trajectory.x)[-1])), t0, t_end)
    return section(t, run.trajectory.x, h, t_from=window_start(t0, t_end, transient), t_to=t_end)


@dataclass(frozen=True)
class Attractor:
    """What ``classify`` found, with its evidence.

    Attributes
    ----------
    kind : str
        One of ``KINDS``.
    period : int or None
        k of a period-k orbit (``period``; ``sticking`` when its section recurs), else None.
    points : int
        Section points in the window.
    spread : float
        Their diameter: the largest range of a coordinate over the points, in units of its range over the
        window's samples [1] (0: a fixed point; ~1: the points spread as far as the motion).
    recurrence : float
        Recurrence rate: the share of pairs of points closer than a tenth of the diameter (max norm) [1].
    mismatch : float
        The largest distance between points k apart at the period found, else the smallest over the k tried
        [1, range units]; nan with under 3 points.
    drift : float
        The largest net displacement / path length of a strided subsequence [1] (1: one-way drift).
    rotation : float
        The share of successors the same number of places on along the curve (+-1) [1]; nan untested.
    lyapunov : float or None
        The largest Lyapunov estimate from the twin [1/s]; None without a twin.
    stick_fraction : float
        The share of the window spent with the links locked [1].
    energy_change : float
        E(t_end) - E(t_from) over the window [J] (< 0: still losing energy).
    note : str
        One line saying why this kind.
    """

    kind: str
    period: int | None = None
    points: int = 0
    spread: float = math.nan
    recurrence: float = math.nan
    mismatch: float = math.nan
    drift: float = math.nan
    rotation: float = math.nan
    lyapunov: float | None = None
    stick_fraction: float = 0.0
    energy_change: float = math.nan
    note: str = ""

    @property
    def label(self) -> str:
        """The kind as a map legend says it: ``period-2``, ``sticking``, ..."""
        return f"{self.kind}-{self.period}" if self.kind == "period" and self.period else self.kind

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def scales(x: np.ndarray) -> np.ndarray:
    """Each coordinate's range over the samples x (n, NX), floored at 1e-12 (a coordinate that does not move)."""
    x = np.asarray(x, dtype=float)
    if not len(x):
        return np.ones(x.shape[1] if x.ndim == 2 else 0)
    return np.maximum(np.nanmax(x, axis=0) - np.nanmin(x, axis=0), 1e-12)


def recurrence_period(q: np.ndarray, tolerance: float, max_period: int) -> tuple[int | None, float]:
    """The smallest k <= max_period with every pair of points k apart (every class i mod k) within
    ``tolerance`` in every coordinate, and that distance; (None, the smallest distance tried) otherwise.
    ``q``: points (n, d) in range units. k needs 2k + 1 points."""
    n = len(q)
    best = math.inf
    for k in range(1, max_period + 1):
        if n < 2 * k + 1:
            break
        e = max(float(np.max(np.ptp(q[r::k], axis=0))) for r in range(k))
        if e <= tolerance:
            return k, e
        best = min(best, e)
    return None, best if math.isfinite(best) else math.nan


def drift(q: np.ndarray, max_period: int, per_class: int = 5) -> float:
    """The largest, over strides k, of the smallest net displacement / path length of the subsequences
    q[r::k] (each of at least ``per_class`` points) [1]."""
    out = math.nan
    for k in range(1, max_period + 1):
        if len(q) < k * per_class:
            break
        ratios = []
        for r in range(k):
            s = q[r::k]
            path = float(np.sum(np.linalg.norm(np.diff(s, axis=0), axis=1)))
            ratios.append(float(np.linalg.norm(s[-1] - s[0])) / path if path > 0 else 0.0)
        out = max(min(ratios), out) if not math.isnan(out) else min(ratios)
    return out


def rotation(q: np.ndarray) -> tuple[float, bool]:
    """(share of successors the modal number of places on along the curve, +-1; whether the points lie on a
    closed curve around their centroid which the orbit winds round at least ``WINDING`` times: no angular gap
    above pi/2, a smooth radius). ``q`` (n, d), d >= 2. A curve passed once in order is a drift or a rotation too
    slow to tell from one: no circle."""
    n = len(q)
    if n < 4 or q.shape[1] < 2:
        return math.nan, False
    c = q - q.mean(axis=0)
    _, s, vt = np.linalg.svd(c, full_matrices=False)
    if s[1] <= 1e-12 * max(s[0], 1e-300):
        return math.nan, False
    p = (c @ vt[:2].T) / s[:2]           # the plane of the two principal axes, each axis scaled to one
    angle = np.arctan2(p[:, 1], p[:, 0])
    order = np.argsort(angle, kind="stable")
    rank = np.empty(n, dtype=int)
    rank[order] = np.arange(n)
    steps = (rank[1:] - rank[:-1]) % n
    modal = Counter(steps.tolist()).most_common(1)[0][0]
    off = (steps - modal + n // 2) % n - n // 2
    share = float(np.mean(np.abs(off) <= 1))
    sorted_angle = angle[order]
    gaps = np.diff(np.concatenate([sorted_angle, [sorted_angle[0] + 2 * math.pi]]))
    radius = np.hypot(p[:, 0], p[:, 1])[order]
    rough = float(np.median(np.abs(np.diff(np.concatenate([radius, radius[:1]]))))) / max(float(np.median(radius)),
                                                                                         1e-300)
    turns = abs(float(np.sum(np.angle(np.exp(1j * np.diff(angle)))))) / (2 * math.pi)
    return share, bool(np.max(gaps) <= math.pi / 2 and rough <= ROUGHNESS and turns >= WINDING)


def recurrence_rate(q: np.ndarray) -> tuple[float, float]:
    """(diameter of the points [range units], share of pairs closer than a tenth of it in the max norm)."""
    if len(q) < 2:
        return (0.0 if len(q) else math.nan), math.nan
    spread = float(np.max(np.ptp(q, axis=0)))
    if spread == 0:
        return 0.0, 1.0
    d = np.max(np.abs(q[:, None, :] - q[None, :, :]), axis=2)
    iu = np.triu_indices(len(q), 1)
    return spread, float(np.mean(d[iu] <= 0.1 * spread))


def largest_lyapunov(a: Section, b: Section, scale: np.ndarray) -> tuple[float, float]:
    """(the largest Lyapunov estimate [1/s], the separation's growth [1]) from the paired n-th section points of
    a run and its twin, fitted up to the first separation above ``SATURATION``; (nan, nan) with under 3 pairs."""
    n = min(len(a), len(b))
    if n < 3:
        return math.nan, math.nan
    d = np.linalg.norm((a.x[:n] - b.x[:n]) / scale, axis=1)
    above = np.nonzero(d > SATURATION)[0]
    m = int(above[0]) + 1 if len(above) else n
    d, t = np.maximum(d[:m], 1e-300), a.t[:m]
    if m < 3:
        return math.nan, float(np.max(d) / d[0])
    slope = float(np.polyfit(t, np.log(d), 1)[0])
    return slope, float(np.max(d) / d[0])


def twin_start(x0) -> list[float]:
    """The twin's start: every link turned by ``TWIN_OFFSET`` rad (joint angles, hence the stoppers' gaps, kept)."""
    x = [float(v) for v in x0]
    n = len(x) // 2
    return [v + TWIN_OFFSET if i < n else v for i, v in enumerate(x)]


def _escaped(run) -> bool:
    if any(f.check == "joint_wrap" for f in getattr(getattr(run, "verdict", None), "findings", ())):
        return True
    gap = run.series.get("gap")
    return gap is not None and np.size(gap) > 0 and bool(np.nanmin(gap) < WRAP)


def _stick_fraction(run, t_from: float, t_to: float) -> float:
    if t_to <= t_from:
        return 0.0
    locked = sum(max(0.0, min(p.t1, t_to) - max(p.t0, t_from)) for p in run.phases if p.mode in STICK_MODES)
    return float(locked / (t_to - t_from))


def classify(run, *, transient: float = 0.5, tolerance: float = 1e-3, max_period: int = 12,
             min_points: int = 12, rest_rate: float = 1e-3, stick_fraction: float = 0.9, twin=None,
             lyapunov_min: float = 0.05, energy_tolerance: float = 0.01) -> Attractor:
    """The attractor a run shows after its transient (module docstring: the rules and their order).

    Parameters
    ----------
    run : selfimpact.runtime.Run
        Any object with ``trajectory.t``, ``trajectory.x``, ``series`` (``angular_momentum``, ``energy``,
        optionally ``gap``), ``phases`` and ``t_end`` (``verdict`` and ``status`` are read where present).
    transient : float
        The share of the horizon left out before the window, 0 <= transient < 1.
    tolerance : float
        Recurrence tolerance in units of each coordinate's range over the window [1].
    max_period : int
        The longest period looked for.
    min_points : int
        Section points needed to tell a transient, a quasi-periodic and a chaotic section apart.
    rest_rate : float
        Rates below this through the window are rest [rad/s].
    stick_fraction : float
        The share of the window locked that reads as sticking.
    twin : Run, optional
        The same run from ``twin_start(run.x0)``: gives the largest Lyapunov estimate.
    lyapunov_min : float
        The estimate above which a run with a twin is chaotic [1/s].
    energy_tolerance : float
        A run that loses more than this share of its losses in the window is a transient [1].

    Returns
    -------
    Attractor
    """
    if not 0 <= transient < 1:
        raise ValueError(f"transient = {transient!r}: allowed 0 <= transient < 1 (a share of the horizon)")
    t = np.asarray(run.trajectory.t, dtype=float)
    x = np.asarray(run.trajectory.x, dtype=float)
    t0 = float(t[0]) if len(t) else 0.0
    t_end = float(getattr(run, "t_end", None) or (t[-1] if len(t) else 0.0))
    t_from = window_start(t0, t_end, transient)
    inside = t >= t_from
    energy = run.series.get("energy")
    e_change = float(energy[-1] - np.interp(t_from, t, energy)) if energy is not None and len(t) > 1 else math.nan
    stuck = _stick_fraction(run, t_from, t_end)
    base = {"stick_fraction": stuck, "energy_change": e_change}
    if _escaped(run):
        return Attractor("escaped", note="a joint whirled: a stopper's gap fell below -2 pi", **base)
    if len(t) < 2 or t[-1] < t_end - 1e-9 * max(1.0, abs(t_end)) or "angular_momentum" not in run.series:
        why = "no angular momentum series" if "angular_momentum" not in run.series else \
            f"the run stopped at t = {t[-1] if len(t) else t0:.6g} s before its horizon {t_end:.6g} s"
        return Attractor("unclassified", note=why, **base)
    nq = x.shape[1] // 2
    if not inside.any() or float(np.max(np.abs(x[inside, nq:]))) <= rest_rate:
        return Attractor("rest", note=f"every rate below {rest_rate:g} rad/s after t = {t_from:.6g} s", **base)
    sec = section(t, x, run.series["angular_momentum"], t_from=t_from, t_to=t_end)
    scale = scales(x[inside])
    q = sec.x / scale
    n = len(q)
    spread, rate = recurrence_rate(q)
    k, mismatch = recurrence_period(q, tolerance, max_period) if n >= 3 else (None, math.nan)
    ev = {**base, "points": n, "spread": spread, "recurrence": rate, "mismatch": mismatch}
    if stuck >= stick_fraction:
        return Attractor("sticking", k, note=f"the links locked for {stuck:.0%} of the window", **ev)
    if k is not None:
        return Attractor("period", k, note=f"every point recurs {k} crossings later within {tolerance:g} of the "
                         "range", **ev)
    if n < min_points:
        return Attractor("unclassified", note=f"{n} section points after t = {t_from:.6g} s: too few to classify "
                         f"(needs {min_points}: a longer horizon or a shorter transient)", **ev)
    share, curve = rotation(q)
    ev["rotation"], ev["drift"] = share, drift(q, max_period)
    lam = growth = math.nan
    if twin is not None:
        lam, growth = largest_lyapunov(section(t, x, run.series["angular_momentum"]), _twin_section(twin), scale)
        ev["lyapunov"] = None if math.isnan(lam) else lam
    losing = _losing(energy, t_from, t, energy_tolerance)
    if losing:
        told = f"; largest Lyapunov estimate {lam:.3g} 1/s" if not math.isnan(lam) else ""
        return Attractor("transient", note=f"still losing energy: {losing}{told}", **ev)
    if lam > lyapunov_min and growth >= GROWTH:
        return Attractor("chaotic", note=f"largest Lyapunov estimate {lam:.3g} 1/s (separation grew "
                         f"{growth:.3g}-fold)", **ev)
    if curve and share >= ROTATION:
        return Attractor("quasi-periodic", note=f"an invariant circle: {share:.0%} of the returns turn it in "
                         "order", **ev)
    if ev["drift"] >= DRIFT:
        return Attractor("transient", note=f"the section drifts one way (net / path = {ev['drift']:.2f}): not "
                         "settled within the horizon", **ev)
    if twin is not None:
        return Attractor("unclassified", note="an irregular section, but no positive Lyapunov estimate "
                         f"({ev['lyapunov']})", **ev)
    return Attractor("chaotic", note=f"no recurrence, no drift, no invariant circle (recurrence rate {rate:.2g}; "
                     "by the return map, no Lyapunov estimate)", **ev)


def _losing(energy, t_from: float, t: np.ndarray, share: float) -> str:
    """Why the run is still losing energy through the window (its losses there above ``share`` of the run's and
    above the integration's floor, 1e-6 of the energy's size), or ''."""
    if energy is None or len(t) < 2:
        return ""
    e = np.asarray(energy, dtype=float)
    lost_window = float(np.interp(t_from, t, e) - e[-1])
    lost_total = float(e[0] - e[-1])
    floor = ENERGY_FLOOR * float(np.nanmax(np.abs(e)))
    if lost_window > floor and lost_total > 0 and lost_window > share * lost_total:
        return f"{lost_window:.3g} J in the window, {lost_window / lost_total:.0%} of the run's losses"
    return ""


def _twin_section(twin) -> Section:
    t = np.asarray(twin.trajectory.t, dtype=float)
    h = twin.series.get("angular_momentum")
    if h is None or len(t) < 2:
        return Section(np.zeros(0), np.zeros((0, np.shape(twin.trajectory.x)[-1])), 0.0, 0.0)
    return section(t, twin.trajectory.x, h)
