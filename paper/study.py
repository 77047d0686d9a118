"""Quantities over the reproduction's runs that both the claims and the figures use."""

from __future__ import annotations

import numpy as np

from selfimpact import analysis
from selfimpact.analysis.cycles import Cycles


def energy_scan(outcomes: dict) -> tuple[dict[float, tuple[float, object]], float]:
    """E at the scan horizon for every plain chi run (grid and figure runs), by chi."""
    horizon = min(o.job.t_end for n, o in outcomes.items() if n.startswith("grid"))
    scan = {}
    for name, o in outcomes.items():
        if _in_scan(name, o, horizon):
            t = o.run.trajectory.t
            k = min(int(np.searchsorted(t, horizon - 1e-9)), len(t) - 1)
            if t[k] >= horizon - 1e-6:
                scan[o.job.settings["chi"]] = (float(o.run.series["energy"][k]), o.run)
    return dict(sorted(scan.items())), horizon


def scan_missing(outcomes: dict, scan: dict, horizon: float) -> dict[float, object]:
    """The scan's runs (``energy_scan``) with no energy at its horizon (they stopped before it), by chi."""
    return {o.job.settings["chi"]: o for name, o in outcomes.items()
            if _in_scan(name, o, horizon) and o.job.settings["chi"] not in scan}


def _in_scan(name: str, o, horizon: float) -> bool:
    """A plain chi run (grid or figure run) planned to reach the scan's horizon."""
    plain = o.job.mode == "compliant" and set(o.job.settings) == {"chi"} and o.job.x0 is None and not o.job.options
    return plain and (name.startswith("grid") or name.startswith("chi=")) and o.job.t_end >= horizon


def plastic_cycles(run):
    """chi -> 0: per cycle, the energy lost in its first and second impacts (cycles from H)."""
    t = run.trajectory.t
    c = analysis.cycles(t, run.series["angular_momentum"], run.impacts)
    first, second = [], []
    times = np.array([im.t for im in run.impacts])
    for a, b in zip(c.starts[:-1], c.starts[1:]):
        inside = [im for im, ti in zip(run.impacts, times) if a <= ti < b]
        first.append(inside[0].energy_lost if inside else np.nan)
        second.append(inside[1].energy_lost if len(inside) > 1 else np.nan)
    return c, np.array(first), np.array(second)


def long_run(runs: dict, chi: float):
    """The run at the paper's horizon for ``chi`` (full: ``long chi=...``, rigid, 100 s; chi = 0: ``chi=0``),
    or the figure run when there is none (quick)."""
    if chi == 0:
        return runs["chi=0"]
    return runs.get(f"long chi={chi:g}", runs[f"chi={chi:g}"])


def horizon_of(run) -> float:
    """The last sample time of a run [s]."""
    return float(run.trajectory.t[-1])


def cycles_upto(run, horizon: float | None = None) -> Cycles:
    """``analysis.cycles`` of a run, using only the samples and impacts up to ``horizon`` [s] (None: all)."""
    t, h = run.trajectory.t, run.series["angular_momentum"]
    if horizon is None or horizon >= t[-1]:
        return analysis.cycles(t, h, run.impacts)
    k = t <= horizon + 1e-12
    return analysis.cycles(t[k], h[k], [im for im in run.impacts if im.t <= horizon])


def energy_at(run, horizon: float) -> float:
    """E at ``horizon`` (or at the run's end if it is shorter) [J]."""
    t = run.trajectory.t
    return float(np.interp(min(horizon, t[-1]), t, run.series["energy"]))


#: fitting windows of the sensitivity table: which complete cycles of the horizon enter the fits
WINDOWS = {
    "all cycles": "every complete cycle from the first upward zero crossing of H (the default)",
    "skip cycle 1": "without the first cycle (it holds the first, largest impacts)",
    "2nd half": "only the second half of the cycles (the asymptotic zone of analysis.cycles)",
}


def window(c: Cycles, name: str) -> Cycles:
    """The cycles of ``c`` inside one of ``WINDOWS`` (the period is then averaged over its second half)."""
    if name == "all cycles":
        first = 0
    elif name == "skip cycle 1":
        first = 1
    elif name == "2nd half":
        first = c.count // 2
    else:
        raise ValueError(f"window {name!r}: allowed {', '.join(WINDOWS)}")
    starts = c.starts[first:]
    if len(starts) < 2:
        return Cycles(starts, np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, dtype=int))
    keep = (c.peak_t >= starts[0]) & (c.peak_t < starts[-1])
    return Cycles(starts, np.diff(starts), c.peak_t[keep], c.peak_h[keep], c.impacts[first:])
