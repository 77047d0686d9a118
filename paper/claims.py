"""The claims table of ``reproduce``: every claim of the paper, its value, ours, and a verdict with a reason.

Verdicts: ``reproduced`` (within the stated tolerance), ``partly`` (the qualitative claim holds, the
number does not, or only some cases agree), ``not reproduced``, and ``not judged (horizon)`` when the
runs are shorter than the horizon the claim needs (each claim's need comes from the paper's own text and
figures, see ``NEEDS``; the row still shows the measured value and what the verdict would have been).
Tolerances are stated in each row. Nothing here is tuned: the runs are those of ``reproduce.plan``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from selfimpact import analysis
from selfimpact.analysis import output
from selfimpact.runtime.model import Model

from . import values as pv
from .study import WINDOWS, cycles_upto, energy_at, energy_scan, horizon_of, long_run, plastic_cycles, window

REPRODUCED, PARTLY, NOT = "reproduced", "partly", "not reproduced"
NOT_JUDGED = "not judged (horizon)"
VERDICTS = (REPRODUCED, PARTLY, NOT, NOT_JUDGED)


@dataclass(frozen=True)
class Need:
    """The horizon a claim needs before it can be judged: at least ``seconds`` and ``cycles`` complete
    cycles of H in every run it uses; ``why`` names the paper's text or figure it comes from."""

    seconds: float = 0.0
    cycles: int = 0
    why: str = ""

    def text(self) -> str:
        parts = ([f"{self.seconds:g} s"] if self.seconds else []) + ([f"{self.cycles} cycles"] if self.cycles else [])
        return " and ".join(parts) + f" ({self.why})"


NEEDS = {
    "asymptotic": Need(pv.PAPER_HORIZON, 0, f"the asymptotic zone and the fits of Tables 1-2 span Figs. 12-13's "
                       f"{pv.FIG12_CYCLES} cycles"),
    "fixed time": Need(pv.ENERGY_TIME, 0, "section 3.1.2 compares the energy 'after 20 s'"),
    "oscillations": Need(pv.ENERGY_TIME, 0, f"Figs. 6 and 8 span {pv.FIG6_CYCLES} cycles, 20 s"),
    "phase planes": Need(0.0, pv.FIG5_CYCLES, f"Fig. 5 counts impacts over {pv.FIG5_CYCLES} cycles"),
    "loss ratio": Need(0.0, pv.FIG14_SMOOTH_CYCLES + 10, "Fig. 14(d) is smooth for 30 odd cycles before it "
                       "tends to 1; the last 10 ratios after those"),
}


def gate(claim: Claim, runs: list, need: Need) -> Claim:
    """``claim`` as judged, or marked ``not judged (horizon)`` when a run in ``runs`` is shorter than ``need``."""
    have_t = min(horizon_of(r) for r in runs)
    have_n = min(_cycles(r).count for r in runs)
    if have_t >= need.seconds - 1e-6 and have_n >= need.cycles:
        return claim
    return replace(claim, verdict=NOT_JUDGED,
                   reason=f"needs {need.text()}; the runs here reach {have_t:g} s, {have_n} cycles "
                          f"(would be: {claim.verdict}). " + claim.reason)


@dataclass(frozen=True)
class Claim:
    where: str
    claim: str
    paper: str
    measured: str
    verdict: str
    reason: str


_CYCLES: dict = {}


def _cycles(run):
    """``analysis.cycles`` of a run, remembered (the long runs are read by many claims)."""
    hit = _CYCLES.get(id(run))
    if hit is not None and hit[0] is run:
        return hit[1]
    c = analysis.cycles(run.trajectory.t, run.series["angular_momentum"], run.impacts)
    if len(_CYCLES) > 64:
        _CYCLES.clear()
    _CYCLES[id(run)] = (run, c)
    return c


def _counts(run, min_speed: float = 0.0) -> np.ndarray:
    c = _cycles(run)
    times = np.array([im.t for im in run.impacts if abs(im.v_before) > min_speed])
    return np.array([int(np.sum((times >= a) & (times < b))) for a, b in zip(c.starts[:-1], c.starts[1:])])


def _pct(a: float, b: float) -> str:
    return f"{100 * (a - b) / b:+.1f} %"


def judge(outcomes: dict, model: Model, quick: bool) -> list[Claim]:
    runs = {n: o.run for n, o in outcomes.items()}
    rows: list[Claim] = []
    add = lambda *a: rows.append(Claim(*a))

    # -- impact duration and energy conservation --------------------------------------------------
    el = runs["chi=1"]
    durations = np.array([im.duration for im in el.impacts if not im.sustained])
    d = float(np.mean(durations))
    ok = abs(d - pv.IMPACT_DURATION) / pv.IMPACT_DURATION < 0.01
    add("2.2.1, Fig. 3(b)", "elastic impact duration", f"{pv.IMPACT_DURATION:.3g} s",
        f"{d:.4g} s (mean of {len(durations)} impacts, spread {np.ptp(durations):.2g} s)",
        REPRODUCED if ok else NOT, f"within 1 % is reproduced; ours is {_pct(d, pv.IMPACT_DURATION)} "
        f"(eq 18 at xi = 0 gives pi sqrt(I/k) = {math.pi * math.sqrt(7.0e-3 / 96 / 1e12):.5g} s)")
    e = el.series["energy"]
    drift = float(np.max(np.abs(e - e[0])) / abs(e[0]))
    add("3.1, Fig. 4", "chi = 1 conserves energy", "conserved", f"max |E - E0|/|E0| = {drift:.2g} over "
        f"{el.trajectory.t[-1]:g} s", REPRODUCED if drift < 1e-6 else NOT,
        "bound 1e-6 (rtol 1e-10); the residual is the integrator's, concentrated at impacts")

    # -- impacts per cycle ------------------------------------------------------------------------
    high = {c: _counts(runs[f"chi={c:g}"]) for c in (1.0, 0.9, 0.8, 0.7)}
    frac = {c: float(np.mean(v == 5)) if len(v) else float("nan") for c, v in high.items()}
    med = {c: float(np.median(v)) if len(v) else float("nan") for c, v in high.items()}
    good = all(m == 5 for m in med.values())
    add("3.1, Figs. 4-5", "five impacts per cycle for 0.7 < chi <= 1", "5",
        "; ".join(f"chi {c:g}: median {med[c]:g}, {100 * frac[c]:.0f} % of cycles" for c in high),
        REPRODUCED if good else PARTLY, "median impacts per cycle (cycles from upward zero crossings of H)"
        + ("" if good else "; some chi differ from 5"))
    rows[-1] = gate(rows[-1], [runs[f"chi={c:g}"] for c in high], NEEDS["phase planes"])
    rows.append(gate(four_impacts_claim(runs["chi=0.6"]), [runs["chi=0.6"]], NEEDS["phase planes"]))
    low = runs["chi=0.4"]
    c04 = _counts(low)
    sep = _separation_angles(low, model)
    add("3.1", "chi <= 0.6: many small impacts until the links separate with both links vertical",
        "separation at theta1 = theta2 = 0",
        f"chi 0.4: median {np.median(c04):g} impacts per cycle; separation at theta1 = "
        f"{np.min(sep):.3f} .. {np.max(sep):.3f} rad over {len(sep)} sticking phases" if len(sep) else "no sticking",
        REPRODUCED if len(sep) and np.max(np.abs(sep)) < 0.05 else PARTLY,
        "separation where the stopper torque I e^T a_free falls through zero (sticking mode)"
        + ("" if len(sep) and np.max(np.abs(sep)) < 0.05 else "; the angle is not 0"))

    # -- period, fits: at the paper's horizon (Figs. 12-13), the 20 s figure runs shown beside -------
    sens = sensitivity(outcomes)
    rows.append(period_claim(long_run(runs, 0.8), model, sens, runs["chi=0.8"]))
    chis = (0.9, 0.8, 0.7, 0.6, 0.0)
    longs = {c: long_run(runs, c) for c in chis}
    periods = {c: _cycles(r).mean_period() for c, r in longs.items()}
    rel = (max(periods.values()) - min(periods.values())) / np.mean(list(periods.values()))
    rows.append(gate(Claim(
        "3.1.1, Conclusion", "the asymptotic period depends on masses and lengths only (not on chi)", "one value",
        ", ".join(f"chi {c:g}: {v:.4f} s" for c, v in periods.items()) + f" ({_horizons(longs.values())})",
        REPRODUCED if rel < 0.01 else PARTLY,
        f"spread {100 * rel:.2f} % of the mean; within 1 % is reproduced"), list(longs.values()), NEEDS["asymptotic"]))
    osc = [longs[c] for c in (0.9, 0.8, 0.7, 0.6)]
    span = min(horizon_of(r) for r in osc)
    ncyc = {c: _cycles_within(r, span) for c, r in zip((0.9, 0.8, 0.7, 0.6), osc)}
    rows.append(gate(Claim(
        "3.1.1", "same number of oscillations in a fixed time whatever chi", "same",
        ", ".join(f"chi {c:g}: {n}" for c, n in ncyc.items()) + f" in {span:g} s",
        REPRODUCED if max(ncyc.values()) - min(ncyc.values()) <= 1 else NOT,
        "complete cycles of H in the horizon; within 1 cycle is the same"), osc, NEEDS["oscillations"]))
    fits = {c: analysis.envelope_fit(_cycles(r)) for c, r in longs.items()}
    r2 = {c: f.r2 for c, f in fits.items()}
    rows.append(gate(Claim(
        "3.1.1, Table 1", "R^2 > 0.999 for every envelope fit (eq 22)", "> 0.999",
        ", ".join(f"chi {c:g}: {v:.5f}" for c, v in r2.items()) + f" ({_horizons(longs.values())})",
        REPRODUCED if all(v > pv.R2_MIN for v in r2.values()) else PARTLY,
        "R^2 of A exp(-(t/alpha)^beta) on the per-cycle maxima of H"), list(longs.values()), NEEDS["asymptotic"]))
    rows += [gate(r, [longs[c]], NEEDS["asymptotic"]) for r, c in zip(table_rows(runs, longs), chis + chis)]

    # -- energy loss extremum, limiting curve, same energy --------------------------------------
    scan, horizon = energy_scan(outcomes)
    chis = np.array(list(scan))
    ends = np.array([v[0] for v in scan.values()])
    k = int(np.argmin(ends))
    step = float(np.min(np.diff(chis))) if len(chis) > 1 else float("nan")
    near = abs(chis[k] - pv.LOSS_EXTREMUM_CHI) <= max(0.05, step)
    add("3.1.2, Fig. 9, Conclusion", "the energy lost in a fixed time is largest near chi = 0.8",
        "chi = 0.8", f"largest loss at chi = {chis[k]:g} (E({horizon:g} s) = {ends[k]:.6g} J; grid of {len(chis)} chi)",
        REPRODUCED if near else NOT, "argmin over the grid; within 0.05 of 0.8 is reproduced")
    rows[-1] = gate(rows[-1], [v[1] for v in scan.values()], NEEDS["fixed time"])
    lim = _limiting(runs, model)
    add("3.1, Conclusion", "limiting curve independent of chi and of the initial condition", "independent",
        "energy above rest after the first impact: " + ", ".join(f"{k}: {v:.5f} J" for k, v in lim.items()),
        REPRODUCED if _spread(lim) < 0.01 else PARTLY if _spread(lim) < 0.1 else NOT,
        f"spread {100 * _spread(lim):.1f} % of the mean: the first impact's loss I (1 - chi^2) v^2 / 2 "
        "depends on chi, so the outermost curve moves with chi by that much")
    a, b = runs["chi=0.8"], runs["fig10 second start"]
    ea = float(np.interp(b.trajectory.t[-1], a.trajectory.t, a.series["energy"]))
    eb = float(b.series["energy"][-1])
    lost = abs(float(a.series["energy"][0]) - ea)
    add("3.1.2, Fig. 10", "two starts with the same energy: the energy curves coincide after an initial phase",
        "coincide", f"|E1 - E2| at {b.trajectory.t[-1]:g} s = {abs(ea - eb):.3g} J ({100 * abs(ea - eb) / lost:.1f} % "
        "of the energy lost)", REPRODUCED if abs(ea - eb) < 0.05 * lost else PARTLY, "within 5 % of the loss")

    # -- chi -> 0 -----------------------------------------------------------------------------------
    rows += plastic_rows(runs["chi=0"], model)

    # -- angular momentum, switch steepness --------------------------------------------------------
    dh, bound = _momentum_jumps(runs)
    add("3.1.1", "angular momentum is conserved through impacts (no jumps)", "no jumps",
        f"max |H(end) - H(start)| over an impact: {dh:.2g} kg m^2/s (gravity bound {bound:.2g})",
        REPRODUCED if dh <= bound else NOT, "the contact torque is internal; only gravity acts during ~2.6e-8 s")
    steps = {k: v for k, v in sens.items() if k.startswith("r=")}
    if steps:
        s = {k: v["steps"] for k, v in steps.items()}
        ratio = max(s.values()) / min(s.values())
        add("2.2.1", "r has no bearing on the solver's efficiency", "no bearing",
            ", ".join(f"{k}: {v} steps" for k, v in s.items()), REPRODUCED if ratio < 1.25 else NOT,
            f"steps at chi = 0.8 over the same horizon vary {ratio:.2f}x with r (within 1.25x is reproduced)")
    return rows


def _locked_period(model: Model) -> float:
    v = model.parameters().values
    m, d = v["m1"] + v["m2"], (v["m1"] * v["d1"] + v["m2"] * (v["l1"] + v["d2"])) / (v["m1"] + v["m2"])
    J = v["J1"] + v["m1"] * v["d1"] ** 2 + v["J2"] + v["m2"] * (v["l1"] + v["d2"]) ** 2
    return 2 * math.pi * math.sqrt(J / (m * v["g"] * d))


def _cycles_within(run, horizon: float) -> int:
    c = _cycles(run)
    return int(np.sum(c.starts[1:] <= horizon))


def _spread(values: dict) -> float:
    v = np.array(list(values.values()))
    return float(np.ptp(v) / abs(np.mean(v)))


def _separation_angles(run, model: Model) -> np.ndarray:
    return np.array([float(np.interp(p.t1, run.trajectory.t, run.trajectory.x[:, 0]))
                     for p in run.phases if p.mode.endswith("stick") and p.t1 < run.trajectory.t[-1] - 1e-9])


def _limiting(runs: dict, model: Model) -> dict[str, float]:
    """Energy above the rest state right after the first impact, per chi and for the second start."""
    energy = model.function("energy")
    rest = float(energy([0.0, 0.0, 0.0, 0.0], list(runs["chi=0.8"].params.vector)))
    out = {}
    for name in ("chi=0.9", "chi=0.8", "chi=0.7", "chi=0.6", "fig10 second start"):
        run = runs[name]
        im = run.impacts[0]
        e = float(np.interp(im.t, run.trajectory.t, run.series["energy"])) - im.energy_lost
        out[name] = e - rest
    return out


def _momentum_jumps(runs: dict) -> tuple[float, float]:
    worst, bound = 0.0, 0.0
    for run in runs.values():
        if run.mode != "compliant" or not run.impacts or run.nominal_duration is None:
            continue
        v = run.params.values
        g = (v["m1"] * v["d1"] + v["m2"] * (v["l1"] + v["d2"])) * v["g"]
        for im in run.impacts:
            if im.sustained or im.duration == 0.0 or not np.isfinite(im.momentum_change):
                continue
            worst = max(worst, abs(im.momentum_change))
            bound = max(bound, g * im.duration)
    return worst, bound


#: horizons of the sensitivity table's horizon rows (cuts of the 100 s rigid chi = 0.8 run) [s]
SENS_HORIZONS = (20.0, 40.0, 60.0, 80.0, 100.0)
SENS_KEYS = ["horizon", "window", "cycles", "period", "energy", "A", "alpha", "beta", "R2", "B", "C", "tau",
             "steps", "wall"]


def _sens_row(o, run, horizon: float | None, name: str = "all cycles", cost: bool = True) -> dict:
    c = window(cycles_upto(run, horizon), name)
    env, frq = analysis.envelope_fit(c), analysis.frequency_fit(c)
    h = horizon_of(run) if horizon is None else min(horizon, horizon_of(run))
    return {"horizon": h, "window": name, "cycles": c.count, "period": c.mean_period(),
            "energy": energy_at(run, h), "A": env["A"], "alpha": env["alpha"], "beta": env["beta"], "R2": env.r2,
            "B": frq["B"], "C": frq["C"], "tau": frq["tau"],
            "steps": int(run.trajectory.stats.get("nsteps", 0)) if cost else None,
            "wall": o.wall if cost else None, "error": o.error}


_SENS: dict[int, tuple] = {}


def sensitivity(outcomes: dict) -> dict[str, dict]:
    """chi = 0.8 under other r, tolerance, k and the rigid limit (20 s), then against the horizon and the
    fitting window (cuts of the 100 s rigid run): period, energy, both fits, cost."""
    hit = _SENS.get(id(outcomes))
    if hit is not None and hit[0] is outcomes and hit[1] == list(outcomes):
        return hit[2]
    _SENS.clear()
    out = _sensitivity(outcomes)
    _SENS[id(outcomes)] = (outcomes, list(outcomes), out)
    return out


def _sensitivity(outcomes: dict) -> dict[str, dict]:
    names = ["chi=0.8"] + [n for n in outcomes if n.startswith(("r=", "rtol=", "k=", "rigid chi=0.8"))]
    out = {n: _sens_row(outcomes[n], outcomes[n].run, None) for n in names}
    long = outcomes.get("long chi=0.8")
    if long is None:
        return out
    base = horizon_of(outcomes["chi=0.8"].run)
    # the k -> infinity row at the figure runs' horizon: the long rigid run cut there (its cost is the whole run's)
    out["rigid chi=0.8"] = _sens_row(long, long.run, base, cost=False)
    for h in SENS_HORIZONS:
        for w in WINDOWS:
            if w == "all cycles" or h in (base, pv.PAPER_HORIZON):
                out[f"horizon {h:g} s, {w}"] = _sens_row(long, long.run, h, w, cost=(h == pv.PAPER_HORIZON))
    return out


def _horizons(runs) -> str:
    """'100 s, 133 cycles' (or a range) for the runs a row was measured on."""
    t = sorted({round(horizon_of(r), 6) for r in runs})
    n = sorted({_cycles(r).count for r in runs})
    rng = lambda v, u: f"{v[0]:g}{u}" if len(v) == 1 else f"{v[0]:g}-{v[-1]:g}{u}"
    return f"{rng(t, ' s')}, {rng(n, ' cycles')}"


def _short(runs: dict, chi: float):
    """The 20 s figure run of ``chi`` cut at 20 s, when it is not the run at the paper's horizon (else None)."""
    if chi == 0:
        run = runs["chi=0"]
        return run if horizon_of(run) > pv.ENERGY_TIME + 1e-6 else None
    run = runs[f"chi={chi:g}"]
    return None if long_run(runs, chi) is run else run


def table_rows(runs: dict, longs: dict) -> list[Claim]:
    """Tables 1 and 2: eqs 22 and 23 fitted over every complete cycle of the run at the paper's horizon
    (``longs``), with the same fit over the first 20 s beside it."""
    rows = []
    for table, law, names, ref_of in (("Table 1", analysis.envelope_fit, ("A", "alpha", "beta"), pv.TABLE_1),
                                      ("Table 2", analysis.frequency_fit, ("B", "C", "tau"), pv.TABLE_2)):
        for chi, run in longs.items():
            f = law(_cycles(run))
            ref = ref_of[chi]
            worst = max(abs((f[k] - ref[k]) / ref[k]) for k in names)
            short = _short(runs, chi)
            at20 = ""
            if short is not None:
                g = law(cycles_upto(short, pv.ENERGY_TIME))
                w20 = max(abs((g[k] - ref[k]) / ref[k]) for k in names)
                at20 = "; over 20 s: " + ", ".join(f"{k} {g[k]:.4g}" for k in names) + f" ({100 * w20:.0f} % off)"
            what = "envelope" if table == "Table 1" else "frequency"
            extra = "alpha and beta trade off along a valley of the fit" if table == "Table 1" else \
                "B is 2 pi / period, so it follows the period row"
            rows.append(Claim(table, f"{what} fit at chi = {chi:g}" + (" (ours: 1e-3)" if chi == 0 else ""),
                              ", ".join(f"{k} {ref[k]}" for k in names),
                              ", ".join(f"{k} {f[k]:.4g}" for k in names) + f" (R^2 {f.r2:.4f}; {_horizons([run])})"
                              + at20,
                              REPRODUCED if worst < 0.05 else PARTLY if worst < 0.25 else NOT,
                              f"largest relative difference {100 * worst:.0f} % (within 5 % reproduced, 25 % partly), "
                              f"fitted over every complete cycle of the horizon; {extra}"))
    return rows


def period_claim(run, model: Model, sens: dict, short=None) -> Claim:
    """The mean period over the asymptotic zone (second half of the cycles) of ``run``, gated on the
    paper's horizon; ``short``: the 20 s run, shown beside."""
    period = _cycles(run).mean_period()
    numerics = ", ".join(f"{k}: {v['period']:.4f}" for k, v in sens.items()
                         if v["window"] == "all cycles" and abs(v["horizon"] - pv.ENERGY_TIME) < 1e-6
                         and np.isfinite(v["period"]))
    by_h = ", ".join(f"{v['horizon']:g} s: {v['period']:.4f}" for k, v in sens.items()
                     if k.startswith("horizon ") and v["window"] == "all cycles")
    at20 = ""
    if short is not None and short is not run:
        p20 = cycles_upto(short, pv.ENERGY_TIME).mean_period()
        at20 = f"; over 20 s: {p20:.4f} s ({_pct(p20, pv.MEAN_PERIOD)})"
    claim = Claim("3.1.1, Fig. 7(b)", "mean period on the asymptotic zone", f"{pv.MEAN_PERIOD} s",
                  f"{period:.4f} s at chi 0.8 ({_pct(period, pv.MEAN_PERIOD)}; {_horizons([run])}){at20}",
                  REPRODUCED if abs(period - pv.MEAN_PERIOD) / pv.MEAN_PERIOD < 0.005 else NOT,
                  "within 0.5 % is reproduced; mean over the second half of the cycles. At 20 s insensitive to r, "
                  f"tolerance, k and the rigid limit ({numerics} s), so no numerical effect; it falls with the "
                  f"horizon as the swing decays ({by_h or 'no long run'}) toward the small-angle period of the locked "
                  f"links 2 pi sqrt(J/(m g d)) = {_locked_period(model):.4f} s")
    return gate(claim, [run], NEEDS["asymptotic"])


#: readings of "four distinct impacts" (section 3.1, Fig. 5(g-h)): which impacts of a cycle count. Each
#: threshold is fixed in advance at 1 % of the scale the phase plane shows (the cycle's fastest closing
#: speed, its period, its energy loss), except the absolute 0.1 rad/s of the first version of this claim.
READINGS = {
    "every impact": ("all", 0.0),
    "closing speed > 0.1 rad/s": ("speed", 0.1),
    "closing speed > 1 % of the cycle's fastest": ("relative speed", 0.01),
    "> 1 % of the period after the previous impact": ("time gap", 0.01),
    "energy lost > 1 % of the cycle's loss": ("energy share", 0.01),
}


def _distinct(ims: list, period: float, kind: str, threshold: float) -> int:
    if not ims:
        return 0
    if kind == "all":
        return len(ims)
    if kind == "speed":
        return sum(abs(im.v_before) > threshold for im in ims)
    if kind == "relative speed":
        vmax = max(abs(im.v_before) for im in ims)
        return sum(abs(im.v_before) > threshold * vmax for im in ims)
    if kind == "time gap":
        return 1 + sum(b.t - a.t > threshold * period for a, b in zip(ims[:-1], ims[1:]))
    if kind == "energy share":
        total = sum(im.energy_lost for im in ims)
        return sum(im.energy_lost > threshold * total for im in ims)
    raise ValueError(kind)


def distinct_counts(run, kind: str, threshold: float, cycles: int | None = None) -> np.ndarray:
    """Impacts per cycle under one reading, over the first ``cycles`` complete cycles (None: all)."""
    return np.array([_distinct(ims, period, kind, threshold) for ims, period in _per_cycle(run)[:cycles]],
                    dtype=int)


def _per_cycle(run) -> list[tuple[list, float]]:
    """(impacts, period) of every complete cycle of H, remembered with the run's cycles."""
    key = ("per cycle", id(run))
    hit = _CYCLES.get(key)
    if hit is not None and hit[0] is run:
        return hit[1]
    c = _cycles(run)
    times = np.array([im.t for im in run.impacts])
    out = []
    for a, b in zip(c.starts[:-1], c.starts[1:]):
        k = np.nonzero((times >= a) & (times < b))[0] if len(times) else []
        out.append(([run.impacts[i] for i in k], float(b - a)))
    _CYCLES[key] = (run, out)
    return out


def threshold_for(run, kind: str, target: int = 4, cycles: int | None = pv.FIG5_CYCLES) -> tuple[float, float] | None:
    """The range of thresholds (log grid 1e-4..1, to 30 rad/s for the absolute speed) for which the median
    count under ``kind`` is ``target``."""
    grid = np.logspace(-4, 1.5 if kind == "speed" else 0, 221 if kind == "speed" else 161)
    ok = [g for g in grid if np.median(distinct_counts(run, kind, g, cycles)) == target]
    return (min(ok), max(ok)) if ok else None


def chi06_readings(run) -> list[dict]:
    """Every reading over Fig. 5's 13 cycles, over the first cycle and over every cycle of the run."""
    key = ("readings", id(run))
    hit = _CYCLES.get(key)
    if hit is not None and hit[0] is run:
        return hit[1]
    rows = _readings(run)
    _CYCLES[key] = (run, rows)
    return rows


def _readings(run) -> list[dict]:
    rows = []
    for name, (kind, thr) in READINGS.items():
        sets = {f"Fig. 5's {pv.FIG5_CYCLES} cycles": pv.FIG5_CYCLES, "first cycle": 1, "all cycles": None}
        counts = {k: distinct_counts(run, kind, thr, n) for k, n in sets.items()}
        rng = threshold_for(run, kind) if kind not in ("all",) else None
        rows.append({"reading": name, **{k: float(np.median(v)) if len(v) else float("nan") for k, v in counts.items()},
                     "range": "".join(f"{min(v)}-{max(v)}" for v in [counts[f"Fig. 5's {pv.FIG5_CYCLES} cycles"]]
                                      if len(v)),
                     "gives 4 for": (f"{rng[0]:.3g} .. {rng[1]:.3g}" + (" rad/s" if kind == "speed" else " (fraction)"))
                     if rng else ("-" if kind == "all" else "no threshold")})
    return rows


def four_impacts_claim(run) -> Claim:
    readings = chi06_readings(run)
    key = f"Fig. 5's {pv.FIG5_CYCLES} cycles"
    hits = [r["reading"] for r in readings if r[key] == pv.IMPACTS_PER_CYCLE_06]
    verdict = REPRODUCED if len(hits) == len(readings) else PARTLY if hits else NOT
    ranges = "; ".join(f"{r['reading']}: {r['gives 4 for']}" for r in readings if r["gives 4 for"] != "-")
    return Claim("3.1, Fig. 5(g-h)", "four distinct impacts per cycle at chi = 0.6", "4",
                 "median per cycle over Fig. 5's 13 cycles: " + "; ".join(f"{r['reading']}: {r[key]:g}"
                                                                         for r in readings),
                 verdict, "'distinct' is not defined by the paper; each reading's threshold is fixed at 1 % of the "
                 "phase plane's scale (reproduced if every reading gives 4, partly if one does). Thresholds that "
                 f"would give 4: {ranges}. Each cycle holds 2 large impacts and a chatter cascade whose speeds fall "
                 "by chi per bounce, so any count of 'distinct' ones is set by the threshold alone")


def plastic_rows(run, model: Model) -> list[Claim]:

    rows = []
    counts = _counts(run)
    med = float(np.median(counts)) if len(counts) else float("nan")
    rows.append(Claim("3.2, Fig. 11", "chi = 0: two impacts per cycle", "2",
                      f"median {med:g} over {len(counts)} cycles (chi = 1e-3)",
                      REPRODUCED if med == pv.IMPACTS_PER_CYCLE_PLASTIC else NOT, "impacts per cycle of H"))
    sticks = [p for p in run.phases if p.mode.endswith("stick")]
    c = _cycles(run)
    separated, stuck, cycles = 0, 0, 0
    for a, b in zip(c.starts[:-1], c.starts[1:]):
        ims = [im for im in run.impacts if a <= im.t < b]
        if len(ims) < 2:
            continue
        cycles += 1
        if not any(ims[0].t <= p.t0 < ims[1].t for p in sticks):
            separated += 1
        if any(ims[1].t <= p.t0 < b for p in sticks) or ims[1].sustained:
            stuck += 1
    ok = cycles and separated == cycles and stuck == cycles
    rows.append(Claim("3.2, Fig. 11(b)", "chi = 0: the links separate after the first impact and stick after "
                      "the second", "separate, then stick",
                      f"{separated}/{cycles} cycles separate after the first, {stuck}/{cycles} stick after the second",
                      REPRODUCED if ok else PARTLY, "a sticking phase (or a sustained contact) between impacts"))
    theta = [(ims[0].theta1, ims[1].theta1) for a, b in zip(c.starts[:-1], c.starts[1:])
             if len(ims := [im for im in run.impacts if a <= im.t < b]) >= 2]
    neg = sum(1 for f, s in theta if f < 0 < s)
    rows.append(Claim("3.2", "chi = 0: first impact at negative theta, second at positive", "first < 0 < second",
                      f"{neg}/{len(theta)} cycles", REPRODUCED if theta and neg == len(theta) else PARTLY,
                      "theta1 at contact start"))
    _, first, second = plastic_cycles(run)
    share = float(np.nanmedian(second / first)) if len(first) else float("nan")
    rows.append(Claim("3.2.2, Fig. 14(b)", "chi = 0: the energy is lost mainly in the first impact",
                      "second negligible",
                      f"median loss ratio second/first = {share:.2g}", REPRODUCED if share < 0.05 else PARTLY,
                      "below 5 % is reproduced"))
    ratio = first[1:] / first[:-1]
    tail = ratio[-10:] if len(ratio) >= 10 else ratio
    rows.append(Claim("3.2.2, Fig. 14(d)", "chi = 0: the ratio of successive losses tends to 1", "-> 1",
                      f"mean of the last {len(tail)} ratios {np.nanmean(tail):.3f} (first {ratio[0]:.3f})"
                      if len(ratio) else "too few cycles",
                      REPRODUCED if len(ratio) and abs(np.nanmean(tail) - 1) < 0.05 else PARTLY,
                      "within 0.05 of 1 over the last cycles is reproduced"))
    rows[-1] = gate(rows[-1], [run], NEEDS["loss ratio"])
    return rows


def write_tables(outcomes: dict, rows: list[Claim], out: Path) -> None:
    """claims.csv, sensitivity.csv and chi06_readings.csv, each written whole or not at all (``output``)."""
    def claims_rows(fh):
        w = csv.writer(fh)
        w.writerow(["where", "claim", "paper", "measured", "verdict", "reason"])
        for r in rows:
            w.writerow([r.where, r.claim, r.paper, r.measured, r.verdict, r.reason])

    def sensitivity_rows(fh):
        w = csv.writer(fh)
        sens = sensitivity(outcomes)
        w.writerow(["run"] + SENS_KEYS)
        for name, v in sens.items():
            w.writerow([name] + ["" if v[k] is None else v[k] for k in SENS_KEYS])

    def readings_rows(fh):
        readings = chi06_readings(outcomes["chi=0.6"].run)
        w = csv.DictWriter(fh, fieldnames=list(readings[0]))
        w.writeheader()
        w.writerows(readings)

    texts = {name: output.csv_text(rows_of) for name, rows_of in (
        ("claims.csv", claims_rows), ("sensitivity.csv", sensitivity_rows), ("chi06_readings.csv", readings_rows))}
    for name, text in texts.items():
        output.write_text(out / name, text)


def horizon_section(outcomes: dict) -> list[str]:
    """Complete cycles of H at 20 s and at the paper's horizon against the paper's 25 and 133."""
    lines = ["", "## Horizon", "",
             f"The paper states 25 cycles for Figs. 6 and 9 (\"after 20 s\"), {pv.FIG12_CYCLES} cycles for Figs. 12-13 "
             "and a period averaged \"on the asymptotic zone\". Complete cycles of H in our runs:", "",
             "| run | mode | horizon [s] | cycles in 20 s | cycles in the run | mean period (2nd half) [s] |",
             "|---|---|---|---|---|---|"]
    for name, o in sorted(outcomes.items()):
        if name.startswith(("chi=", "long chi=")) and name != "chi=0.4":
            c = _cycles(o.run)
            lines.append(f"| {name} | {o.job.mode} | {horizon_of(o.run):g} | {_cycles_within(o.run, pv.ENERGY_TIME)} | "
                         f"{c.count} | {c.mean_period():.4f} |")
    return lines


def report(outcomes: dict, rows: list[Claim], figures: list, quick: bool, wall: float, workers: int,
           post: float | None = None) -> str:
    from importlib import metadata

    counts = {v: sum(r.verdict == v for r in rows) for v in VERDICTS}
    failed = [o for o in outcomes.values() if o.error]
    lines = [
        "# Reproduction of \"Study of a self-impacting double pendulum\"" + (" (quick)" if quick else ""),
        "",
        f"Generated by `selfimpact reproduce{' --quick' if quick else ''}`: {len(outcomes)} runs in {wall:.1f} s on "
        f"{workers} worker(s)" + (f", figures and claims in {post:.1f} s" if post is not None else "")
        + f"; casadi {metadata.version('casadi')}, numpy {metadata.version('numpy')}.",
        "",
        "Model: scene `paper` (uniform rods m = 0.1 kg, l = 0.1 m; k = 1e12 N m/rad, r = 1e10; c from chi by eq 17), "
        "compliant contact with the adhesion cut (eqs 15-16 in tanh form), CVODES BDF rtol 1e-10 / atol 1e-12, "
        "output every 1 ms, impacts measured from the samples either side (re-integrated where that is not clean), "
        "sticking mode on. chi = 0 is run as chi = 1e-3 "
        "(no finite damping gives chi = 0). Initial condition (-1, -1, 0, 0) unless stated."
        + (" Quick mode: horizons of 4-8 s instead of 20-100 s; the claims that need a longer horizon are "
           "marked `not judged (horizon)`." if quick else ""),
        "",
        f"**Verdicts:** {counts[REPRODUCED]} reproduced, {counts[PARTLY]} partly, {counts[NOT]} not reproduced, "
        f"{counts[NOT_JUDGED]} not judged (horizon).",
        "",
    ]
    if failed:
        lines += ["**Runs that failed** (their partial results are used):", ""]
        lines += [f"- {o.job.name}: {o.error}" for o in failed] + [""]
    lines += ["## Claims", "", "| where | claim | paper | measured | verdict | reason |", "|---|---|---|---|---|---|"]
    for r in rows:
        cells = [r.where, r.claim, r.paper, r.measured, f"**{r.verdict}**", r.reason]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    lines += horizon_section(outcomes)
    lines += ["", "## Sensitivity of the chi = 0.8 results", "",
              "Numerical settings at the figure runs' horizon, then the horizon and the fitting window (cuts of the "
              "100 s rigid run; the mean period is over the second half of the window's cycles; windows: "
              + "; ".join(f"*{k}*: {v}" for k, v in WINDOWS.items()) + "). Paper: period 0.738 s; Table 1 "
              "A 0.02574, alpha 21.9, beta 0.59; Table 2 B 8.53, C 0.491, tau 12.", "",
              "| run | horizon [s] | window | cycles | mean period [s] | E(end) [J] | A | alpha | beta | R^2 | B | C | "
              "tau | steps | wall [s] |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, v in sensitivity(outcomes).items():
        cost = f"{v['steps']} | {v['wall']:.1f}" if v["steps"] is not None else "(cut) | -"
        lines.append(f"| {name} | {v['horizon']:g} | {v['window']} | {v['cycles']} | {v['period']:.4f} | "
                     f"{v['energy']:.6g} | {v['A']:.4g} | {v['alpha']:.3g} | {v['beta']:.3g} | {v['R2']:.5f} | "
                     f"{v['B']:.4g} | {v['C']:.3g} | {v['tau']:.3g} | {cost} |")
    readings = chi06_readings(outcomes["chi=0.6"].run)
    key = f"Fig. 5's {pv.FIG5_CYCLES} cycles"
    lines += ["", "## chi = 0.6: which reading gives \"four distinct impacts\"?", "",
              f"Median impacts per cycle of the chi = 0.6 run ({horizon_of(outcomes['chi=0.6'].run):g} s) under each "
              "reading; the last column is the range of thresholds (log grid) that would give a median of 4 over "
              "Fig. 5's 13 cycles.", "",
              f"| reading | {key} (range) | first cycle | all cycles | gives 4 for |", "|---|---|---|---|---|"]
    for r in readings:
        lines.append(f"| {r['reading']} | {r[key]:g} ({r['range']}) | {r['first cycle']:g} | {r['all cycles']:g} | "
                     f"{r['gives 4 for']} |")
    lines += ["", "## Figures", ""]
    for f in figures:
        lines += [f"### Fig. {f.number}", "", f"![Fig. {f.number}]({f.path.name})", "",
                  f"{f.caption} Data: `{f.data.name}`.", ""]
    verdicts = [o.run.verdict.status for o in outcomes.values()]
    lines += ["## Runs", "", f"Each run's own checks (`selfimpact.runtime.checks`): {verdicts.count('pass')} pass, "
              f"{verdicts.count('warn')} warn, {verdicts.count('fail')} fail.", "",
              "| run | settings | horizon [s] | mode | steps | impacts | wall [s] | status | checks |",
              "|---|---|---|---|---|---|---|---|---|"]
    for name, o in sorted(outcomes.items()):
        st = o.run.trajectory.stats
        named = ", ".join(f"{f.check} ({f.severity})" for f in o.run.verdict.findings if f.severity != "note")
        lines.append(f"| {name} | {o.job.settings} {o.job.options or ''} | {o.job.t_end:g} | {o.job.mode} | "
                     f"{st.get('nsteps', 0)} | {len(o.run.impacts)} | {o.wall:.1f} | "
                     f"{'failed: ' + o.error[:80] if o.error else 'ok'} | {o.run.verdict.status}"
                     f"{': ' + named if named else ''} |")
    return "\n".join(lines) + "\n"

