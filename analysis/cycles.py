"""Cycles, periods, impacts per cycle, energy and angular-momentum series, and the paper's fits.

Definitions (section 3.1.1 of the paper, made precise here):
- a cycle runs from one upward zero crossing of the angular momentum H (about the upper hinge) to the
  next; crossings are interpolated linearly between samples. Its period is the difference of the two
  crossing times and its angular frequency omega = 2 pi / period [rad/s];
- the H envelope point of a cycle is the largest H inside it, at its sample time (parabolic refinement
  through the three samples around the maximum);
- the asymptotic zone is the second half of the cycles; the mean period is averaged there;
- eq 22's envelope A exp(-(t/alpha)^beta) is fitted to the envelope points, eq 23's
  B - C exp(-t/tau) to (cycle mid time, omega).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from selfimpact.runtime.result import Impact

from . import fit


@dataclass(frozen=True)
class Cycles:
    starts: np.ndarray        # s, upward zero crossings of H
    periods: np.ndarray       # s, one per complete cycle
    peak_t: np.ndarray        # s, envelope points
    peak_h: np.ndarray        # kg m^2/s
    impacts: np.ndarray       # impacts per complete cycle

    @property
    def count(self) -> int:
        return len(self.periods)

    @property
    def omega(self) -> np.ndarray:
        return 2 * np.pi / self.periods

    @property
    def mid_t(self) -> np.ndarray:
        return 0.5 * (self.starts[:-1] + self.starts[1:])

    def mean_period(self) -> float:
        """Mean period over the asymptotic zone (second half of the cycles) [s]."""
        if not self.count:
            return float("nan")
        return float(np.mean(self.periods[self.count // 2:]))


def upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    k = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def cycles(t: np.ndarray, h: np.ndarray, impacts: list[Impact] = ()) -> Cycles:
    starts = upward_crossings(t, h)
    periods = np.diff(starts)
    peak_t, peak_h, counts = [], [], []
    times = np.array([im.t for im in impacts])
    for a, b in zip(starts[:-1], starts[1:]):
        inside = np.nonzero((t >= a) & (t < b))[0]
        if len(inside) >= 3:
            i = inside[np.argmax(h[inside])]
            tp, hp = _parabola_peak(t, h, i)
            peak_t.append(tp)
            peak_h.append(hp)
        counts.append(int(np.sum((times >= a) & (times < b))) if len(times) else 0)
    return Cycles(starts, periods, np.array(peak_t), np.array(peak_h), np.array(counts, dtype=int))


def _parabola_peak(t, y, i):
    if i <= 0 or i >= len(t) - 1:
        return float(t[i]), float(y[i])
    t0, t1, t2 = t[i - 1:i + 2]
    y0, y1, y2 = y[i - 1:i + 2]
    c = np.polyfit([t0 - t1, 0.0, t2 - t1], [y0, y1, y2], 2)
    if c[0] >= 0:
        return float(t1), float(y1)
    s = -c[1] / (2 * c[0])
    return float(t1 + s), float(np.polyval(c, s))


def envelope_fit(c: Cycles) -> fit.Fit:
    """eq 22: A exp(-(t/alpha)^beta) through the per-cycle maxima of H."""
    good = (c.peak_h > 0) & (c.peak_t > 0)
    return fit.stretched_exponential(c.peak_t[good], c.peak_h[good])


def frequency_fit(c: Cycles) -> fit.Fit:
    """eq 23: B - C exp(-t/tau) through (cycle mid time, 2 pi / period)."""
    return fit.exponential_chirp(c.mid_t, c.omega)


@dataclass(frozen=True)
class Summary:
    """What a run's sidecar reports about it under ``summary``.

    Attributes
    ----------
    cycles : int
        Complete cycles: intervals between upward zero crossings of the angular momentum H.
    mean_period : float
        Mean period over the asymptotic zone (the second half of the cycles) [s]; nan without a cycle.
    impacts : int
        Impacts of the run.
    impacts_per_cycle : list of int
        Impacts inside each complete cycle.
    energy_initial, energy_final : float
        Energy at the first and last sample [J].
    momentum_final : float
        H at the last sample [kg m^2/s].
    max_energy_gain : float
        Largest rise of E over any earlier value [J] (~0 in a passive run).
    envelope : dict
        The eq 22 fit A exp(-(t/alpha)^beta) to the per-cycle maxima of H: ``A`` [kg m^2/s], ``alpha`` [s],
        ``beta`` [1], ``R2``, ``points`` (how many were fitted), ``converged`` (``fit.Fit.as_dict``).
    frequency : dict
        The eq 23 fit B - C exp(-t/tau) to the cycles' angular frequency: ``B``, ``C`` [rad/s], ``tau``
        [s], ``R2``, ``points``, ``converged``.
    """

    cycles: int
    mean_period: float
    impacts: int
    impacts_per_cycle: list[int]
    energy_initial: float
    energy_final: float
    momentum_final: float
    max_energy_gain: float
    envelope: dict
    frequency: dict

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def summarise(t: np.ndarray, energy: np.ndarray, momentum: np.ndarray, impacts: list[Impact]) -> Summary:
    c = cycles(t, momentum, impacts)
    running_min = np.minimum.accumulate(energy)
    return Summary(
        cycles=c.count, mean_period=c.mean_period(), impacts=len(impacts),
        impacts_per_cycle=[int(v) for v in c.impacts],
        energy_initial=float(energy[0]), energy_final=float(energy[-1]), momentum_final=float(momentum[-1]),
        max_energy_gain=float(np.max(energy - running_min)),
        envelope=envelope_fit(c).as_dict(), frequency=frequency_fit(c).as_dict())


def summarise_run(run) -> Summary | None:
    """The cycle summary of an engine run.

    Parameters
    ----------
    run : selfimpact.runtime.Run
        A run with the ``energy`` and ``angular_momentum`` series.

    Returns
    -------
    Summary or None
        None when the run lacks the energy or H series or has fewer than two samples.

    Examples
    --------
    >>> from selfimpact import analysis
    >>> from selfimpact.runtime import simulate
    >>> s = analysis.summarise_run(simulate("paper", {"chi": 0.8}, t_end=2.0))
    >>> s.cycles >= 1, s.energy_final < s.energy_initial
    (True, True)
    """
    s = run.series
    if "energy" not in s or "angular_momentum" not in s or len(run.trajectory.t) < 2:
        return None
    return summarise(run.trajectory.t, s["energy"], s["angular_momentum"], run.impacts)
