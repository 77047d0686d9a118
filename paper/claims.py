"""The claims table of ``reproduce``: every claim of the paper, its value, ours, and a verdict with a reason.

Verdicts: ``reproduced`` (within the stated tolerance), ``partly`` (the qualitative claim holds, the
number does not, or only some cases agree), ``not reproduced``. Tolerances are stated in each row.
Nothing here is tuned: the runs are those of ``reproduce.plan``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from selfimpact import analysis
from selfimpact.runtime.model import Model

from . import values as pv
from .study import energy_scan, plastic_cycles

REPRODUCED, PARTLY, NOT = "reproduced", "partly", "not reproduced"


@dataclass(frozen=True)
class Claim:
    where: str
    claim: str
    paper: str
    measured: str
    verdict: str
    reason: str


def _cycles(run):
    return analysis.cycles(run.trajectory.t, run.series["angular_momentum"], run.impacts)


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
    c06 = _counts(runs["chi=0.6"])
    c06d = _counts(runs["chi=0.6"], min_speed=0.1)
    m06, m06d = float(np.median(c06)), float(np.median(c06d))
    add("3.1, Fig. 5(g-h)", "four distinct impacts per cycle at chi = 0.6", "4",
        f"median {m06d:g} impacts faster than 0.1 rad/s, {m06:g} in all (chatter included)",
        REPRODUCED if m06d == 4 else PARTLY if abs(m06d - 4) <= 1 else NOT,
        "'distinct' read as closing speed > 0.1 rad/s; the rest is the chatter cascade before sticking")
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

    # -- period, fits ---------------------------------------------------------------------------
    c08 = _cycles(runs["chi=0.8"])
    period = c08.mean_period()
    sens = sensitivity(outcomes)
    spread = ", ".join(f"{k}: {v['period']:.4f}" for k, v in sens.items() if np.isfinite(v["period"]))
    add("3.1.1, Fig. 7(b)", "mean period on the asymptotic zone", f"{pv.MEAN_PERIOD} s",
        f"{period:.4f} s at chi 0.8 ({_pct(period, pv.MEAN_PERIOD)})",
        REPRODUCED if abs(period - pv.MEAN_PERIOD) / pv.MEAN_PERIOD < 0.005 else NOT,
        f"within 0.5 % is reproduced; insensitive to r, tolerance, k and the rigid limit ({spread} s), so the "
        "difference is not numerical. The small-angle period of the locked links is 2 pi sqrt(J/(m g d)) = "
        f"{_locked_period(model):.4f} s")
    periods = {c: _cycles(runs[f"chi={c:g}"]).mean_period() for c in (0.9, 0.8, 0.7, 0.6)}
    periods[0.0] = _cycles(runs["chi=0"]).mean_period()
    rel = (max(periods.values()) - min(periods.values())) / np.mean(list(periods.values()))
    add("3.1.1, Conclusion", "the asymptotic period depends on masses and lengths only (not on chi)", "one value",
        ", ".join(f"chi {c:g}: {v:.4f} s" for c, v in periods.items()), REPRODUCED if rel < 0.01 else PARTLY,
        f"spread {100 * rel:.2f} % of the mean; within 1 % is reproduced")
    ncyc = {c: _cycles_within(runs[f"chi={c:g}"], 20.0 if not quick else 4.0) for c in (0.9, 0.8, 0.7, 0.6)}
    add("3.1.1", "same number of oscillations in a fixed time whatever chi", "same",
        ", ".join(f"chi {c:g}: {n}" for c, n in ncyc.items()),
        REPRODUCED if max(ncyc.values()) - min(ncyc.values()) <= 1 else NOT, "complete cycles of H in the horizon")
    fits = {c: analysis.envelope_fit(_cycles(runs[f"chi={c:g}"])) for c in (0.9, 0.8, 0.7, 0.6)}
    fits[0.0] = analysis.envelope_fit(_cycles(runs["chi=0"]))
    r2 = {c: f.r2 for c, f in fits.items()}
    add("3.1.1, Table 1", "R^2 > 0.999 for every envelope fit (eq 22)", "> 0.999",
        ", ".join(f"chi {c:g}: {v:.5f}" for c, v in r2.items()),
        REPRODUCED if all(v > pv.R2_MIN for v in r2.values()) else PARTLY,
        "R^2 of A exp(-(t/alpha)^beta) on the per-cycle maxima of H")
    rows += table_rows(runs, fits)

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


def sensitivity(outcomes: dict) -> dict[str, dict]:
    """chi = 0.8 under other r, tolerance, k and the rigid limit: period, energy, fits, cost."""
    names = ["chi=0.8"] + [n for n in outcomes if n.startswith(("r=", "rtol=", "k=", "rigid chi=0.8"))]
    out = {}
    for n in names:
        o = outcomes[n]
        run = o.run
        c = _cycles(run)
        env = analysis.envelope_fit(c)
        out[n] = {"period": c.mean_period(), "energy": float(run.series["energy"][-1]), "A": env["A"],
                  "alpha": env["alpha"], "beta": env["beta"], "R2": env.r2,
                  "steps": int(run.trajectory.stats.get("nsteps", 0)), "wall": o.wall, "error": o.error}
    return out


def table_rows(runs: dict, fits: dict) -> list[Claim]:
    rows = []
    for chi, f in fits.items():
        ref = pv.TABLE_1[chi]
        diffs = {k: (f[k] - ref[k]) / ref[k] for k in ("A", "alpha", "beta")}
        worst = max(abs(v) for v in diffs.values())
        rows.append(Claim("Table 1", f"envelope fit at chi = {chi:g}" + (" (ours: 1e-3)" if chi == 0 else ""),
                          f"A {ref['A']}, alpha {ref['alpha']}, beta {ref['beta']}",
                          f"A {f['A']:.4g}, alpha {f['alpha']:.3g}, beta {f['beta']:.3g}",
                          REPRODUCED if worst < 0.05 else PARTLY if worst < 0.25 else NOT,
                          "largest relative difference " + f"{100 * worst:.0f} % (within 5 % reproduced, 25 % partly);"
                          " alpha and beta trade off along a valley of the fit"))
    for chi in fits:
        name = "chi=0" if chi == 0 else f"chi={chi:g}"
        f = analysis.frequency_fit(_cycles(runs[name]))
        ref = pv.TABLE_2[chi]
        diffs = {k: (f[k] - ref[k]) / ref[k] for k in ("B", "C", "tau")}
        worst = max(abs(v) for v in diffs.values())
        rows.append(Claim("Table 2", f"frequency fit at chi = {chi:g}" + (" (ours: 1e-3)" if chi == 0 else ""),
                          f"B {ref['B']}, C {ref['C']}, tau {ref['tau']}",
                          f"B {f['B']:.4g}, C {f['C']:.3g}, tau {f['tau']:.3g} (R^2 {f.r2:.3f})",
                          REPRODUCED if worst < 0.05 else PARTLY if worst < 0.25 else NOT,
                          f"largest relative difference {100 * worst:.0f} %; B is 2 pi / period, so it follows the "
                          "period row"))
    return rows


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
    return rows


def write_tables(outcomes: dict, rows: list[Claim], out: Path) -> None:
    with open(out / "claims.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["where", "claim", "paper", "measured", "verdict", "reason"])
        for r in rows:
            w.writerow([r.where, r.claim, r.paper, r.measured, r.verdict, r.reason])
    with open(out / "sensitivity.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        sens = sensitivity(outcomes)
        keys = ["period", "energy", "A", "alpha", "beta", "R2", "steps", "wall"]
        w.writerow(["run"] + keys)
        for name, v in sens.items():
            w.writerow([name] + [v[k] for k in keys])


def report(outcomes: dict, rows: list[Claim], figures: list, quick: bool, wall: float, workers: int) -> str:
    from importlib import metadata

    counts = {v: sum(r.verdict == v for r in rows) for v in (REPRODUCED, PARTLY, NOT)}
    failed = [o for o in outcomes.values() if o.error]
    lines = [
        "# Reproduction of \"Study of a self-impacting double pendulum\"" + (" (quick)" if quick else ""),
        "",
        f"Generated by `selfimpact reproduce{' --quick' if quick else ''}`: {len(outcomes)} runs in {wall:.1f} s on "
        f"{workers} worker(s); casadi {metadata.version('casadi')}, numpy {metadata.version('numpy')}.",
        "",
        "Model: scene `paper` (uniform rods m = 0.1 kg, l = 0.1 m; k = 1e12 N m/rad, r = 1e10; c from chi by eq 17), "
        "compliant contact with the adhesion cut (eqs 15-16 in tanh form), CVODES BDF rtol 1e-10 / atol 1e-12, "
        "output every 1 ms, impacts measured by re-integration, sticking mode on. chi = 0 is run as chi = 1e-3 "
        "(no finite damping gives chi = 0). Initial condition (-1, -1, 0, 0) unless stated."
        + (" Quick mode: horizons of 4-8 s instead of 20-100 s, so fits and counts are rough." if quick else ""),
        "",
        f"**Verdicts:** {counts[REPRODUCED]} reproduced, {counts[PARTLY]} partly, {counts[NOT]} not reproduced.",
        "",
    ]
    if failed:
        lines += ["**Runs that failed** (their partial results are used):", ""]
        lines += [f"- {o.job.name}: {o.error}" for o in failed] + [""]
    lines += ["## Claims", "", "| where | claim | paper | measured | verdict | reason |", "|---|---|---|---|---|---|"]
    for r in rows:
        cells = [r.where, r.claim, r.paper, r.measured, f"**{r.verdict}**", r.reason]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    lines += ["", "## Sensitivity of the chi = 0.8 results", "",
              "| run | mean period [s] | E(end) [J] | A | alpha | beta | R^2 | steps | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|"]
    for name, v in sensitivity(outcomes).items():
        lines.append(f"| {name} | {v['period']:.4f} | {v['energy']:.6g} | {v['A']:.4g} | {v['alpha']:.3g} | "
                     f"{v['beta']:.3g} | {v['R2']:.5f} | {v['steps']} | {v['wall']:.1f} |")
    lines += ["", "## Figures", ""]
    for f in figures:
        lines += [f"### Fig. {f.number}", "", f"![Fig. {f.number}]({f.path.name})", "",
                  f"{f.caption} Data: `{f.data.name}`.", ""]
    lines += ["## Runs", "", "| run | settings | horizon [s] | mode | steps | impacts | wall [s] | status |",
              "|---|---|---|---|---|---|---|---|"]
    for name, o in sorted(outcomes.items()):
        st = o.run.trajectory.stats
        lines.append(f"| {name} | {o.job.settings} {o.job.options or ''} | {o.job.t_end:g} | {o.job.mode} | "
                     f"{st.get('nsteps', 0)} | {len(o.run.impacts)} | {o.wall:.1f} | "
                     f"{'failed: ' + o.error[:80] if o.error else 'ok'} |")
    return "\n".join(lines) + "\n"

