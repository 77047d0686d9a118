"""The paper's figures from ``reproduce``'s runs: one function per figure, each saving PNG + npz data.

Figure numbers are the paper's. Every axis carries units; every title names the scene and chi.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from selfimpact import analysis
from selfimpact.runtime.integrate import Integrator
from selfimpact.runtime.model import Model

from . import output
from . import values as pv
from .study import energy_scan, horizon_of, long_run, plastic_cycles


@dataclass(frozen=True)
class Figure:
    number: str
    path: Path
    data: Path
    caption: str


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path, name: str, caption: str, number: str, **data) -> Figure:
    """The figure as ``out/<name>.png`` and its data as ``out/<name>.npz``, each written whole or not at all
    (``output.write``: a full disk leaves the previous file, never an npz with some of its arrays)."""
    plt = _plt()
    try:
        fig.tight_layout()
        path = output.write(out / f"{name}.png", lambda fh: fig.savefig(fh, format="png", dpi=100))
    finally:
        plt.close(fig)
    arrays = {k: np.asarray(v) for k, v in data.items()}
    npz = output.write(out / f"{name}.npz", lambda fh: np.savez_compressed(fh, **arrays))
    return Figure(number, path, npz, caption)


def _chi_label(chi: float) -> str:
    return "chi = 1e-3 (for chi = 0)" if chi == 1e-3 else f"chi = {chi:g}"


def _cut(run, t_max):
    t = run.trajectory.t
    k = t <= t_max + 1e-12
    return t[k], run.trajectory.x[k], {n: v[k] for n, v in run.series.items()}


def draw_all(outcomes: dict, model: Model, out: Path, quick: bool) -> list[Figure]:
    runs = {name: o.run for name, o in outcomes.items()}
    figs = [fig02(out), fig03(runs["chi=0.8"], model, out), *fig04(runs["chi=1"], out),
            *fig05(runs, out), fig06(runs, out), fig07(long_run(runs, 0.8), out), fig08(runs, out),
            *fig09(outcomes, out, quick), fig10(runs, out), *fig11_14(runs["chi=0"], out)]
    return figs


def fig02(out: Path) -> Figure:
    plt = _plt()
    x = np.linspace(-0.05, 0.05, 2001)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    rs = (10.0, 100.0, 1000.0, 1e4)
    ys = {}
    for r in rs:
        ys[f"r={r:g}"] = 0.5 * (1 + np.tanh(r * x))
        ax.plot(x, ys[f"r={r:g}"], label=f"r = {r:g} 1/rad")
    ax.set(xlabel="knee angle theta2 - theta1 [rad]", ylabel="U [-]",
           title="Fig. 2: smooth Heaviside U = (1 + tanh(r x))/2 = 1/(1 + e^(-2 r x))\n"
                 "(scene paper uses r = 1e10: the step is 1e-10 rad wide)")
    ax.legend()
    return _save(fig, out, "fig02_heaviside", "Smooth Heaviside (eq 9 in its tanh form) for several r.", "2",
                 x=x, **ys)


def fig03(run, model: Model, out: Path) -> Figure:
    """The first impact at chi = 0.8 through the adaptive integrator and through fixed-step RK4."""
    import casadi as ca

    plt = _plt()
    im = run.impacts[0]
    params = run.params
    integ = Integrator(model, params)
    t, x = run.trajectory.t, run.trajectory.x
    k = int(np.searchsorted(t, im.t)) - 1
    lead = 60e-9
    start, span = im.t - lead, 200e-9
    x_start = integ.sample(x[k], start - t[k], 1)[0][-1]
    n = 800
    xa = np.vstack([x_start, integ.sample(x_start, span, n)[0]])
    ta = start + span * np.arange(n + 1) / n
    xs = ca.SX.sym("x", 4)
    dae = {"x": xs, "ode": model.function("ode")(xs, list(params.vector))}
    fixed = {}
    for h in (20e-9, 5e-9):
        steps = int(round(span / h))
        F = ca.integrator("F", "rk", dae, 0.0, list(h * np.arange(1, steps + 1)), {"number_of_finite_elements": 1})
        xf = np.vstack([x_start, np.array(F(x0=x_start)["xf"]).T])
        fixed[h] = (start + h * np.arange(steps + 1), xf)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    us = 1e9
    for (h, (tf, xf)), style in zip(fixed.items(), ("s--", "^:")):
        a1.plot((tf - im.t) * us, (xf[:, 1] - xf[:, 0]) * 1e6, style, ms=3, label=f"fixed step RK4, h = {h * us:g} ns")
    a1.plot((ta - im.t) * us, (xa[:, 1] - xa[:, 0]) * 1e6, "k-", lw=1.2, label="adaptive BDF (CVODES), sampled")
    a1.axhline(0, color="0.6", lw=0.6)
    a1.set(ylabel="gap theta2 - theta1 [micro rad] (> 0: inside)",
           title=f"Fig. 3: the first impact (t = {im.t:.6f} s), scene paper, chi = 0.8, k = 1e12 N m/rad")
    a1.set_ylim(-0.6, 0.3)
    a1.legend(fontsize=8)
    a2.plot((ta - im.t) * us, xa[:, 2], label="omega1 (adaptive)")
    a2.plot((ta - im.t) * us, xa[:, 3], label="omega2 (adaptive)")
    tf, xf = fixed[5e-9]
    a2.plot((tf - im.t) * us, xf[:, 3], "^:", ms=3, label="omega2 (fixed 5 ns)")
    a2.set(xlabel="t - t_impact [ns]", ylabel="rate [rad/s]")
    a2.legend(fontsize=8)
    caption = (f"The first impact resolved by the adaptive integrator (peak penetration {im.max_penetration:.3g} rad, "
               f"duration {im.duration:.4g} s) against fixed-step RK4 at 20 ns and 5 ns, started from the same state "
               f"60 ns before contact.")
    return _save(fig, out, "fig03_impact_region", caption, "3", t_adaptive=ta, x_adaptive=xa,
                 t_fixed_20ns=fixed[20e-9][0], x_fixed_20ns=fixed[20e-9][1],
                 t_fixed_5ns=fixed[5e-9][0], x_fixed_5ns=fixed[5e-9][1])


def fig04(run, out: Path) -> list[Figure]:
    plt = _plt()
    t, x, s = run.trajectory.t, run.trajectory.x, run.series
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    tw = t <= 2.0
    axes[0, 0].plot(t[tw], x[tw, 0], label="theta1")
    axes[0, 0].plot(t[tw], x[tw, 1], label="theta2")
    axes[0, 0].set(xlabel="t [s]", ylabel="angle [rad]", title="(a) time waveform")
    axes[0, 0].legend()
    cyc = analysis.cycles(t, s["angular_momentum"], run.impacts)
    t13 = cyc.starts[min(13, len(cyc.starts) - 1)] if len(cyc.starts) > 1 else t[-1]
    k13 = t <= t13
    axes[0, 1].plot(t[k13], s["angular_momentum"][k13])
    axes[0, 1].set(xlabel="t [s]", ylabel="H [kg m^2/s]", title="(b) angular momentum (13 cycles)")
    for i, ax in ((0, axes[1, 0]), (1, axes[1, 1])):
        ax.plot(x[:, i], x[:, i + 2], lw=0.4)
        ax.set(xlabel=f"theta{i + 1} [rad]", ylabel=f"omega{i + 1} [rad/s]",
               title=f"({'cd'[i]}) phase plane theta{i + 1}")
    fig.suptitle("Fig. 4: scene paper, chi = 1 (c = 0), k = 1e12 N m/rad, x0 = (-1, -1, 0, 0)")
    f1 = _save(fig, out, "fig04_elastic", "chi = 1: waveform, H, phase planes.", "4", t=t, x=x,
               angular_momentum=s["angular_momentum"])
    fig, ax = plt.subplots(figsize=(8, 4))
    e = s["energy"]
    ax.plot(t, (e - e[0]) / abs(e[0]))
    ax.set(xlabel="t [s]", ylabel="(E - E0) / |E0| [-]",
           title="Energy conservation, scene paper, chi = 1 (CVODES rtol 1e-10)")
    f2 = _save(fig, out, "fig04e_energy_conservation", "chi = 1: relative energy error against time.", "4 (energy)",
               t=t, energy=e)
    return [f1, f2]


def _first_cycle_after_first_impact(run):
    t, x = run.trajectory.t, run.trajectory.x
    t0 = run.impacts[0].t if run.impacts else 0.0
    cyc = analysis.cycles(t, run.series["angular_momentum"])
    later = cyc.starts[cyc.starts > t0]
    t1 = later[0] if len(later) else t[-1]
    k = (t > t0) & (t <= t1)
    return x[k]


def fig05(runs: dict, out: Path) -> list[Figure]:
    plt = _plt()
    fig, axes = plt.subplots(4, 2, figsize=(10, 15))
    data = {}
    limit = {c: _first_cycle_after_first_impact(runs[f"chi={c:g}"]) for c in (0.9, 0.8, 0.7, 0.6)}
    for row, chi in enumerate((0.9, 0.8, 0.7, 0.6)):
        run = runs[f"chi={chi:g}"]
        t, x = run.trajectory.t, run.trajectory.x
        cyc = analysis.cycles(t, run.series["angular_momentum"])
        t13 = cyc.starts[min(13, len(cyc.starts) - 1)] if len(cyc.starts) > 1 else t[-1]
        k = t <= t13
        for i in (0, 1):
            ax = axes[row, i]
            ax.plot(x[k, i], x[k, i + 2], lw=0.4, label="13 cycles")
            ax.plot(limit[0.9][:, i], limit[0.9][:, i + 2], "k--", lw=0.7,
                    label="limiting curve (chi = 0.9, 1st cycle)")
            ax.set(xlabel=f"theta{i + 1} [rad]", ylabel=f"omega{i + 1} [rad/s]", title=f"theta{i + 1}, chi = {chi:g}")
            if row == 0:
                ax.legend(fontsize=7)
        data[f"x_chi{chi}"] = x[k]
    fig.suptitle("Fig. 5: phase planes, scene paper, k = 1e12 N m/rad, x0 = (-1, -1, 0, 0)")
    f1 = _save(fig, out, "fig05_phase_planes", "Phase planes for chi = 0.9, 0.8, 0.7, 0.6 (13 cycles) with the "
               "outermost post-impact cycle as the limiting curve.", "5", **data)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for chi, xs in limit.items():
        for i in (0, 1):
            axes[i].plot(xs[:, i], xs[:, i + 2], lw=0.8, label=f"chi = {chi:g}")
    second = runs.get("fig10 second start")
    if second is not None and second.impacts:
        xs = _first_cycle_after_first_impact(second)
        for i in (0, 1):
            axes[i].plot(xs[:, i], xs[:, i + 2], "k:", lw=0.9, label="chi = 0.8, other start, same energy")
    for i in (0, 1):
        axes[i].set(xlabel=f"theta{i + 1} [rad]", ylabel=f"omega{i + 1} [rad/s]",
                    title=f"first cycle after the first impact, theta{i + 1}")
        axes[i].legend(fontsize=7)
    fig.suptitle("Limiting curve: is it independent of chi and of the start? (scene paper)")
    f2 = _save(fig, out, "fig05_limiting_curve", "First cycle after the first impact for each chi and for a second "
               "start of the same energy.", "5 (limiting curve)", **{f"chi{c}": v for c, v in limit.items()})
    return [f1, f2]


def fig06(runs: dict, out: Path) -> Figure:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5))
    data = {}
    for chi in (0.9, 0.8, 0.7, 0.6):
        run = runs[f"chi={chi:g}"]
        t, _, s = _cut(run, 20.0)
        ax.plot(t, s["angular_momentum"], lw=0.6, label=_chi_label(chi))
        data[f"t_chi{chi}"], data[f"H_chi{chi}"] = t, s["angular_momentum"]
    run = runs["chi=0"]
    t, _, s = _cut(run, 20.0)
    ax.plot(t, s["angular_momentum"], lw=0.6, label=_chi_label(1e-3))
    data["t_chi0"], data["H_chi0"] = t, s["angular_momentum"]
    ax.set(xlabel="t [s]", ylabel="H [kg m^2/s]", title="Fig. 6: angular momentum about the upper hinge, scene paper")
    ax.legend(fontsize=8)
    return _save(fig, out, "fig06_momentum", "Angular momentum against time for several chi.", "6", **data)


def _paper_envelope(chi: float, t: np.ndarray) -> np.ndarray:
    """eq 22's envelope with the paper's Table 1 values."""
    p = pv.TABLE_1[chi]
    return p["A"] * np.exp(-(t / p["alpha"]) ** p["beta"])


def _paper_omega(chi: float, t: np.ndarray) -> np.ndarray:
    """eq 23 with the paper's Table 2 values [rad/s]."""
    p = pv.TABLE_2[chi]
    return p["B"] - p["C"] * np.exp(-t / p["tau"])


def _envelope(env, t):
    return env["A"] * np.exp(-(t / env["alpha"]) ** env["beta"])


def _omega(frq, t):
    return frq["B"] - frq["C"] * np.exp(-t / frq["tau"])


def _frq_label(frq) -> str:
    return f"ours, eq 23: B={frq['B']:.4g}, C={frq['C']:.3g}, tau={frq['tau']:.3g}"


def fig07(run, out: Path) -> Figure:
    plt = _plt()
    t, s = run.trajectory.t, run.series
    c = analysis.cycles(t, s["angular_momentum"], run.impacts)
    env, frq = analysis.envelope_fit(c), analysis.frequency_fit(c)
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(17, 4.8))
    tt = np.linspace(max(c.peak_t[0], 1e-3) if len(c.peak_t) else 1e-3, t[-1], 400)
    a1.plot(t, s["angular_momentum"], lw=0.3, label="H")
    a1.plot(c.peak_t, c.peak_h, "o", ms=2, label="per-cycle maxima")
    if env.converged:
        a1.plot(tt, _envelope(env, tt), "k--",
                label=f"ours, eq 22: A={env['A']:.4g}, alpha={env['alpha']:.3g}, beta={env['beta']:.3g}")
    p1 = pv.TABLE_1[0.8]
    a1.plot(tt, _paper_envelope(0.8, tt), "r:", lw=1.5,
            label=f"paper, Table 1: A={p1['A']}, alpha={p1['alpha']}, beta={p1['beta']}")
    a1.set(xlabel="t [s]", ylabel="H [kg m^2/s]", title=f"(a) angular momentum and envelope, chi = 0.8, {t[-1]:g} s")
    a1.legend(fontsize=7)
    n = np.arange(1, c.count + 1)
    a2.plot(n, c.periods, "o-", ms=2, lw=0.6, label="period per cycle")
    a2.axhline(c.mean_period(), color="k", ls="--", label=f"ours, mean on the asymptotic zone: {c.mean_period():.4f} s")
    a2.axhline(pv.MEAN_PERIOD, color="r", ls=":", label=f"paper: {pv.MEAN_PERIOD} s")
    if frq.converged:
        a2.plot(n, 2 * np.pi / _omega(frq, c.mid_t), "k-", lw=0.8, label="ours, 2 pi / eq 23 fit")
    a2.plot(n, 2 * np.pi / _paper_omega(0.8, c.mid_t), "r-", lw=0.8, label="paper, 2 pi / eq 23 with Table 2")
    a2.set(xlabel="cycle number", ylabel="period T [s]", title="(b) periodicity, chi = 0.8")
    a2.legend(fontsize=7)
    p2 = pv.TABLE_2[0.8]
    a3.plot(c.mid_t, c.omega, "o", ms=2, label="2 pi / period per cycle")
    if frq.converged:
        a3.plot(tt, _omega(frq, tt), "k--", label=_frq_label(frq))
    a3.plot(tt, _paper_omega(0.8, tt), "r:", lw=1.5, label=f"paper, Table 2: B={p2['B']}, C={p2['C']}, tau={p2['tau']}")
    a3.set(xlabel="t [s]", ylabel="omega [rad/s]", title="(c) angular frequency (Table 2), chi = 0.8")
    a3.legend(fontsize=7)
    fig.suptitle(f"Fig. 7: scene paper, chi = 0.8, {run.mode} mode, {t[-1]:g} s ({c.count} cycles); "
                 "red: the paper's fits")
    return _save(fig, out, "fig07_envelope_period", f"H with its envelope fit, period per cycle and angular frequency "
                 f"over {t[-1]:g} s, ours (black) beside the paper's eq 22-23 curves with Tables 1-2 (red).", "7",
                 peak_t=c.peak_t, peak_h=c.peak_h, periods=c.periods, mid_t=c.mid_t, omega=c.omega,
                 paper_envelope=_paper_envelope(0.8, c.peak_t), paper_omega=_paper_omega(0.8, c.mid_t))


def fig08(runs: dict, out: Path) -> Figure:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 5.5))
    data = {}
    horizons = set()
    for name, chi in [(f"chi={c}", c) for c in (0.9, 0.8, 0.7, 0.6)] + [("chi=0", 0.0)]:
        run = long_run(runs, chi)
        t = run.trajectory.t
        horizons.add(horizon_of(run))
        c = analysis.cycles(t, run.series["angular_momentum"])
        env = analysis.envelope_fit(c)
        line, = ax.plot(c.peak_t, c.peak_h, "o", ms=2)
        tt = np.linspace(max(c.peak_t[0], 1e-3) if len(c.peak_t) else 1e-3, t[-1], 300)
        label = _chi_label(1e-3 if chi == 0 else chi)
        if env.converged:
            ax.plot(tt, _envelope(env, tt), color=line.get_color(), label=f"{label}: ours, R^2 = {env.r2:.4f}")
        ax.plot(tt, _paper_envelope(chi, tt), ":", lw=1.5, color=line.get_color(), label=f"{label}: paper (Table 1)")
        data[f"peaks_{name}"] = np.column_stack([c.peak_t, c.peak_h]) if c.count else np.zeros((0, 2))
        data[f"paper_{name}"] = np.column_stack([tt, _paper_envelope(chi, tt)])
    span = "/".join(f"{h:g}" for h in sorted(horizons))
    ax.set(xlabel="t [s]", ylabel="envelope of H [kg m^2/s]",
           title=f"Fig. 8: envelopes of H, eq 22 fits (solid: ours, dotted: paper's Table 1), scene paper, {span} s")
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, out, "fig08_envelopes", f"Envelopes of the angular momentum over {span} s with our eq 22 fits "
                 "(solid) and the paper's Table 1 curves (dotted).", "8", **data)


def fig09(outcomes: dict, out: Path, quick: bool) -> list[Figure]:

    plt = _plt()
    scan, horizon = energy_scan(outcomes)
    fig, ax = plt.subplots(figsize=(9, 5))
    shown = {}
    for chi in sorted(scan):
        if chi in (1e-3, 0.2, 0.4, 0.6, 0.7, 0.8, 0.9, 1.0) or quick:
            run = scan[chi][1]
            t, _, s = _cut(run, horizon)
            ax.plot(t, s["energy"], lw=0.8, label=_chi_label(chi))
            shown[f"t_chi{chi:g}"], shown[f"E_chi{chi:g}"] = t, s["energy"]
    ax.set(xlabel="t [s]", ylabel="E [J]", title=f"Fig. 9(a): energy against time, scene paper, {horizon:g} s")
    ax.legend(fontsize=7, ncol=2)
    f1 = _save(fig, out, "fig09a_energy", "Energy against time for chi from 0 (1e-3) to 1.", "9(a)", **shown)
    chis = np.array(sorted(scan))
    ends = np.array([scan[c][0] for c in chis])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(chis, ends, "o-", ms=4)
    k = int(np.argmin(ends))
    ax.plot(chis[k], ends[k], "r*", ms=14, label=f"largest loss at chi = {chis[k]:g}")
    ax.axvline(pv.LOSS_EXTREMUM_CHI, color="0.5", ls=":", label="paper: chi = 0.8")
    ax.set(xlabel="chi [-]", ylabel=f"E at t = {horizon:g} s [J]",
           title="Fig. 9(b): energy left after the same time against chi, scene paper")
    ax.legend()
    f2 = _save(fig, out, "fig09b_energy_vs_chi", "Energy left at the horizon against chi (fine grid near 0.8).",
               "9(b)", chi=chis, energy=ends)
    return [f1, f2]


def fig10(runs: dict, out: Path) -> Figure:
    plt = _plt()
    a, b = runs["chi=0.8"], runs["fig10 second start"]
    horizon = b.trajectory.t[-1]
    ta, _, sa = _cut(a, horizon)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(ta, sa["energy"], label="x0 = (-1, -1, 0, 0)")
    x0 = b.x0
    ax.plot(b.trajectory.t, b.series["energy"], label=f"x0 = ({x0[0]:.2f}, {x0[1]:.2f}, {x0[2]:.3f}, {x0[3]:.3f})")
    ax.set(xlabel="t [s]", ylabel="E [J]", title="Fig. 10: two starts with the same energy, scene paper, chi = 0.8")
    ax.legend()
    return _save(fig, out, "fig10_same_energy", "Energy decay from two initial conditions of equal energy.", "10",
                 t1=ta, e1=sa["energy"], t2=b.trajectory.t, e2=b.series["energy"])


def fig11_14(run, out: Path) -> list[Figure]:
    plt = _plt()
    t, x, s = run.trajectory.t, run.trajectory.x, run.series
    c, first, second = plastic_cycles(run)
    title = "scene paper, chi = 1e-3 (for chi = 0: c = 2.68e5 N m s/rad)"
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    tw = t <= 2.0
    axes[0, 0].plot(t[tw], x[tw, 0], label="theta1")
    axes[0, 0].plot(t[tw], x[tw, 1], label="theta2")
    axes[0, 0].set(xlabel="t [s]", ylabel="angle [rad]", title="(a) time waveform")
    axes[0, 0].legend()
    if c.count >= 3:
        k = (t >= c.starts[2]) & (t < c.starts[3])
        axes[0, 1].plot(x[k, 0], x[k, 2], label="theta1")
        axes[0, 1].plot(x[k, 1], x[k, 3], "--", label="theta2")
        axes[0, 1].legend()
    axes[0, 1].set(xlabel="angle [rad]", ylabel="rate [rad/s]", title="(b) one phase-plane cycle (3rd)")
    t13 = c.starts[min(13, len(c.starts) - 1)] if len(c.starts) > 1 else t[-1]
    k = t <= t13
    for i, ax in ((0, axes[1, 0]), (1, axes[1, 1])):
        ax.plot(x[k, i], x[k, i + 2], lw=0.5)
        ax.set(xlabel=f"theta{i + 1} [rad]", ylabel=f"omega{i + 1} [rad/s]",
               title=f"({'cd'[i]}) theta{i + 1}, 13 cycles")
    fig.suptitle(f"Fig. 11: {title}")
    f11 = _save(fig, out, "fig11_plastic", "chi -> 0: waveform and phase planes.", "11", t=t[k], x=x[k])
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(t, s["angular_momentum"], lw=0.4)
    ax.set(xlabel="t [s]", ylabel="H [kg m^2/s]", title=f"Fig. 12: angular momentum ({c.count} cycles), {title}")
    f12 = _save(fig, out, "fig12_plastic_momentum", "chi -> 0: angular momentum.", "12", t=t,
                angular_momentum=s["angular_momentum"])
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(c.mid_t, c.omega, "o-", ms=2, lw=0.5, label="2 pi / period per cycle")
    frq = analysis.frequency_fit(c)
    tt = np.linspace(c.mid_t[0] if c.count else 0.0, t[-1], 400)
    if frq.converged:
        ax.plot(tt, _omega(frq, tt), "k--", label=_frq_label(frq))
    p2 = pv.TABLE_2[0.0]
    ax.plot(tt, _paper_omega(0.0, tt), "r:", lw=1.5, label=f"paper, Table 2: B={p2['B']}, C={p2['C']}, tau={p2['tau']}")
    ax.set(xlabel="t [s]", ylabel="omega = 2 pi / period [rad/s]",
           title=f"Fig. 13: angular frequency ({c.count} cycles), {title}")
    ax.legend(fontsize=8)
    f13 = _save(fig, out, "fig13_plastic_frequency", "chi -> 0: angular frequency per cycle with our eq 23 fit and the "
                "paper's Table 2 curve.", "13", t=c.mid_t, omega=c.omega, paper_omega=_paper_omega(0.0, c.mid_t))
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    axes[0, 0].plot(t, s["energy"])
    axes[0, 0].set(xlabel="t [s]", ylabel="E [J]", title="(a) energy")
    n = np.arange(1, len(first) + 1)
    axes[0, 1].semilogy(n, first, "o", ms=3, label="first impact of the cycle")
    axes[0, 1].semilogy(n, np.where(second > 0, second, np.nan), "x", ms=3, label="second impact")
    axes[0, 1].set(xlabel="cycle", ylabel="energy lost [J]", title="(b) first and second impact")
    axes[0, 1].legend()
    axes[1, 0].plot(n, first, "o-", ms=3)
    axes[1, 0].set(xlabel="cycle", ylabel="energy lost per (first) impact [J]", title="(c) loss per impact")
    ratio = first[1:] / first[:-1]
    axes[1, 1].plot(n[1:], ratio, "o-", ms=3)
    axes[1, 1].axhline(1, color="0.5", ls=":")
    axes[1, 1].set(xlabel="cycle", ylabel="ratio of successive losses [-]", title="(d) ratio of successive losses")
    fig.suptitle(f"Fig. 14: {title}")
    f14 = _save(fig, out, "fig14_plastic_energy", "chi -> 0: energy, loss per impact, ratio of successive losses.",
                "14", t=t, energy=s["energy"], first=first, second=second)
    return [f11, f12, f13, f14]
