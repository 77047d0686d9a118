"""Quantities over the reproduction's runs that both the claims and the figures use."""

from __future__ import annotations

import numpy as np

from selfimpact import analysis


def energy_scan(outcomes: dict) -> tuple[dict[float, tuple[float, object]], float]:
    """E at the scan horizon for every plain chi run (grid and figure runs), by chi."""
    horizon = min(o.job.t_end for n, o in outcomes.items() if n.startswith("grid"))
    scan = {}
    for name, o in outcomes.items():
        plain = o.job.mode == "compliant" and set(o.job.settings) == {"chi"} and o.job.x0 is None and not o.job.options
        if plain and (name.startswith("grid") or name.startswith("chi=")) and o.job.t_end >= horizon:
            t = o.run.trajectory.t
            k = min(int(np.searchsorted(t, horizon - 1e-9)), len(t) - 1)
            if t[k] >= horizon - 1e-6:
                scan[o.job.settings["chi"]] = (float(o.run.series["energy"][k]), o.run)
    return dict(sorted(scan.items())), horizon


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
