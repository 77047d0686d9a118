"""What a sweep row records about one run, from the runtime's public Run fields only.

Units: energies in J, angular momentum H in kg m^2/s, times in s, rates in rad/s.
- cycles: from one upward zero crossing of H to the next (crossings interpolated linearly);
- impacts per cycle: impacts (start time inside the cycle, closing speed >= ``min_impact_speed``) in each
  complete cycle;
- time sticking: the total length of the phases in which the links are locked ('stick', 'rigid-stick');
- chi_eff statistics: over the measured impacts that are not sustained contacts and close at >= 1e-3 rad/s
  (the sticking mode's own threshold): in a chatter cascade the closing speeds fall to 1e-9 rad/s, where
  the ratio of two rounding-level rates is no restitution (chi = 0.665 gave "chi_eff" = 701 there); the
  chi_eff_* columns pool every stopper's impacts, chi_eff_by_stopper has the same statistics per stopper (a
  chain's stoppers have chi of their own: a leg's knee at 0.9 and ankle at 0.6 pool to a mean of neither);
- the Poincaré section (``analysis.attractor``): the state at each upward zero crossing of H after the
  transient (``section_from`` [s] = t0 + transient (t_end - t0)), ``section_t`` [s] and ``section`` (one row per
  crossing: theta1 .. thetaN [rad], omega1 .. omegaN [rad/s]); ``impacts_per_cycle_window``: the median impacts
  per cycle over the cycles between those crossings; ``x_final``: the state at the last sample;
- the attractor (``attractor_columns``): its kind, period and evidence (``analysis.attractor.Attractor``);
- verdict: the run's own checks (``selfimpact.runtime.checks``: energy rise, the contact traps at the
  measured speeds, unphysical impacts, chi_eff band, the knee angle leaving (-2 pi, 0]) as ``pass``, ``warn``
  or ``fail``; ``error`` (the run stopped: its message is kept and the partial run is summarised).
"""

from __future__ import annotations

import math

import numpy as np

STICK_MODES = ("stick", "rigid-stick")
CHI_MIN_SPEED = 1e-3     # rad/s: slower impacts are left out of the chi_eff statistics


def upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times [s] where y crosses zero going up, interpolated linearly between samples."""
    k = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def impacts_per_cycle(t: np.ndarray, momentum: np.ndarray, impact_times: np.ndarray) -> list[int]:
    starts = upward_crossings(t, momentum)
    return [int(np.sum((impact_times >= a) & (impact_times < b))) for a, b in zip(starts[:-1], starts[1:])]


def _stats(values: np.ndarray) -> dict[str, float]:
    """mean, std, min, max of the chi_eff values (nan for none)."""
    if not len(values):
        return {"mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
    return {"mean": float(np.mean(values)), "std": float(np.std(values)), "min": float(np.min(values)),
            "max": float(np.max(values))}


def _measures_chi(im) -> bool:
    return not im.sustained and math.isfinite(im.chi) and im.v_before >= CHI_MIN_SPEED


def summarise(run, *, min_impact_speed: float = 0.0, transient: float = 0.5) -> dict:
    """The summary columns of one (possibly partial) run, and its verdict (pass, warn or fail)."""
    t = np.asarray(run.trajectory.t, dtype=float)
    x = np.asarray(run.trajectory.x, dtype=float)
    energy = np.asarray(run.series.get("energy", np.full(len(t), np.nan)), dtype=float)
    momentum = np.asarray(run.series.get("angular_momentum", np.full(len(t), np.nan)), dtype=float)
    counted = [im for im in run.impacts if im.v_before >= min_impact_speed]
    times = np.array([im.t for im in counted], dtype=float)
    per_cycle = impacts_per_cycle(t, momentum, times) if len(t) > 1 else []
    chis = np.array([im.chi for im in counted if _measures_chi(im)], dtype=float)
    stoppers = [spec["name"] for spec in getattr(run, "contact_specs", ())] or \
        sorted({getattr(im, "contact", "knee") for im in counted})
    by_stopper = []
    for name in stoppers:
        own = np.array([im.chi for im in counted if _measures_chi(im) and getattr(im, "contact", name) == name])
        by_stopper.append({"stopper": name, "count": len(own), **_stats(own)})
    stick = sum(p.t1 - p.t0 for p in run.phases if p.mode in STICK_MODES)
    row = {
        "t_reached": float(t[-1]) if len(t) else 0.0,
        "energy_initial": float(energy[0]) if len(t) else math.nan,
        "energy_final": float(energy[-1]) if len(t) else math.nan,
        "momentum_final": float(momentum[-1]) if len(t) else math.nan,
        "cycles": len(per_cycle),
        "impacts": len(run.impacts),
        "impacts_sustained": sum(bool(im.sustained) for im in run.impacts),
        "impacts_per_cycle": per_cycle,
        "impacts_per_cycle_median": float(np.median(per_cycle)) if per_cycle else math.nan,
        "impacts_per_cycle_last": float(per_cycle[-1]) if per_cycle else math.nan,
        "energy_lost_impacts": float(sum(im.energy_lost for im in run.impacts)),
        "stick_time": float(stick),
        "chi_eff_count": len(chis),
        **{f"chi_eff_{k}": v for k, v in _stats(chis).items()},
        "chi_eff_by_stopper": by_stopper,
    }
    row.update(section_columns(run, per_cycle, transient))
    finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(energy)))
    row["max_energy_gain"] = float(np.max(energy - np.minimum.accumulate(energy))) if finite and len(t) else math.nan
    # the run's own verdict (selfimpact.runtime.checks): the same checks as every simulate, CLI and stress case
    findings = [f for f in run.verdict.findings if f.check != "solver" and f.severity in ("fail", "warn")]
    row["verdict"] = ("fail" if any(f.severity == "fail" for f in findings)
                      else "warn" if findings else "pass")
    row["diagnostics"] = "; ".join(f"{f.check}: {f.message}" for f in findings)
    return row


def section_columns(run, per_cycle: list[int], transient: float) -> dict:
    """The end state, the Poincaré section after the transient and the median impacts per cycle in its window."""
    from selfimpact.analysis.attractor import section_of

    x = np.asarray(run.trajectory.x, dtype=float)
    sec = section_of(run, transient)
    # the window's crossings are the last ones of the run: its cycles are the last len - 1 complete cycles
    window = per_cycle[len(per_cycle) - (len(sec) - 1):] if len(sec) > 1 else []
    return {"x_final": x[-1].tolist() if len(x) else [], "section_from": float(sec.t_from),
            "section_t": sec.t.tolist(), "section": sec.x.tolist(),
            "impacts_per_cycle_window": float(np.median(window)) if window else math.nan}


def attractor_columns(att) -> dict:
    """An ``analysis.attractor.Attractor`` as row columns (None for what was not measured)."""
    def num(v):
        return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)

    return {"attractor": att.kind, "period": att.period, "attractor_points": att.points,
            "attractor_spread": num(att.spread), "attractor_recurrence": num(att.recurrence),
            "attractor_mismatch": num(att.mismatch), "attractor_drift": num(att.drift),
            "attractor_rotation": num(att.rotation), "lyapunov": num(att.lyapunov),
            "stick_fraction": num(att.stick_fraction), "attractor_energy_change": num(att.energy_change),
            "attractor_note": att.note}


def resample(run, dt: float) -> dict[str, list[float]]:
    """The run on a uniform grid of spacing dt [s] (linear interpolation): t, the state, energy, H."""
    t = np.asarray(run.trajectory.t, dtype=float)
    if len(t) < 2:
        grid = t
    else:
        grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
        grid = grid[grid <= t[-1]]
    x = np.asarray(run.trajectory.x, dtype=float)
    out = {"t": grid.tolist()}
    n = x.shape[1] // 2
    for i, name in enumerate([f"theta{j + 1}" for j in range(n)] + [f"omega{j + 1}" for j in range(n)]):
        out[name] = np.interp(grid, t, x[:, i]).tolist() if len(t) else []
    for name, series in (("energy", "energy"), ("momentum", "angular_momentum")):
        y = run.series.get(series)
        out[name] = np.interp(grid, t, y).tolist() if y is not None and len(t) else []
    return out
