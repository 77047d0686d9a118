"""The paper's figures from ``reproduce``'s runs: one function per figure, each saving PNG, SVG and PDF + npz data.

Figure numbers are the paper's. Each figure is drawn to be printed: the symbols in mathtext (chi, theta_1,
omega_1, H, E) and every axis with its unit; the title says what is shown, and a caption under the panels says
under which conditions, in the same words in every figure (the scene and its fixed parameters k and r, the mode and
the solver, chi, the start, the horizon; runs that failed or failed their checks). A run that stopped early is
marked where it stopped; a panel with nothing to show says why. The layout is matplotlib's constrained layout, so
that no text meets another (tests/paper/test_figures_publish.py). The files are written by ``output``: whole or
not at all, and the same bytes for the same data.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from selfimpact import analysis
from selfimpact.analysis import output
from selfimpact.runtime.integrate import Integrator
from selfimpact.runtime.model import Model

from . import values as pv
from .study import energy_scan, horizon_of, long_run, plastic_cycles, scan_missing


@dataclass(frozen=True)
class Figure:
    number: str
    path: Path
    data: Path
    caption: str
    vectors: tuple[Path, ...] = ()     # the SVG and PDF beside the PNG (``path``)


T_LABEL = r"$t$ [s]"
H_LABEL = r"$H$ [kg m$^2$/s]"
E_LABEL = r"$E$ [J]"
CAPTION_SIZE = 8.5          # pt
#: a run that stopped before its end: a cross where its curve ends, one legend entry per panel
FAILED_LABEL = "run failed: stopped here"
FAILED_STYLE = {"marker": "X", "ls": "none", "ms": 9, "color": "red", "mec": "k", "mew": 0.6}
#: a caption's words: a mathtext span is one word, whatever spaces it holds
_WORD = re.compile(r"(?:\$[^$]*\$|[^\s$])+")


def _angle_label(i: int) -> str:
    return rf"$\theta_{i}$ [rad]"


def _rate_label(i: int) -> str:
    return rf"$\omega_{i}$ [rad/s]"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _subplots(nrows: int = 1, ncols: int = 1, **kwargs):
    """``plt.subplots`` in the constrained layout: titles, labels and the caption placed clear of each other."""
    return _plt().subplots(nrows, ncols, layout="constrained", **kwargs)


def _save(fig, out: Path, name: str, caption: str, number: str, conditions: str, **data) -> Figure:
    """The figure as ``out/<name>.png``, its data as ``out/<name>.npz``, then ``.svg`` and ``.pdf``, each written
    whole or not at all (``output.write``: a full disk leaves the previous file, never an npz with some of its
    arrays). ``conditions`` goes under the panels as the figure's caption; ``caption`` is the report's."""
    plt = _plt()
    arrays = {k: np.asarray(v) for k, v in data.items()}
    title = f"Fig. {number}"
    try:
        _explain_blank(fig)
        _legend_failures(fig)
        _caption(fig, conditions)
        _freeze_layout(fig)
        path, = output.write_figure(fig, out / name, ("png",), title)
        npz = output.write(out / f"{name}.npz", lambda fh: np.savez_compressed(fh, **arrays))
        vectors = output.write_figure(fig, out / name, ("svg", "pdf"), title)
    finally:
        plt.close(fig)
    return Figure(number, path, npz, caption, tuple(vectors))


def _caption(fig, text: str) -> None:
    """``text`` under the panels, wrapped to the figure's width, and the layout kept above it."""
    renderer = fig.canvas.get_renderer()
    pad = 4 / 72 * fig.dpi                                  # 4 pt, in px
    width, height = fig.bbox.width, fig.bbox.height
    note = fig.text(pad / width, pad / height, "", ha="left", va="bottom", fontsize=CAPTION_SIZE)

    def extent(s: str) -> float:
        note.set_text(s)
        return note.get_window_extent(renderer).width

    # words measured one by one (a mathtext span is parsed once, not once per trial line)
    space = extent("a a") - extent("aa")
    lines, line, used = [], [], 0.0
    for word in _WORD.findall(text):
        w = extent(word)
        if line and used + space + w > width - 2 * pad:
            lines.append(" ".join(line))
            line, used = [], 0.0
        used += (space if line else 0.0) + w
        line.append(word)
    note.set_text("\n".join([*lines, " ".join(line)]))
    bottom = (note.get_window_extent(renderer).height + 2 * pad) / height
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))


def _freeze_layout(fig) -> None:
    """Lay the figure out once (the constrained layout, at the PNG's dpi) and keep that layout, rounded, for every
    format: the solver's last-digit noise would otherwise change the SVG's clip-path ids from one drawing to the
    next (they hash the panels' rectangles), and the PNG, SVG and PDF have the same layout."""
    fig.get_layout_engine().execute(fig)
    for ax in fig.axes:
        ax.set_position([round(float(v), 6) for v in ax.get_position().bounds], which="both")
    if fig._suptitle is not None:
        x, y = fig._suptitle.get_position()
        fig._suptitle.set_position((round(float(x), 6), round(float(y), 6)))
    fig.set_layout_engine("none")


def _explain(ax, text: str) -> None:
    """Say in the panel why it shows nothing (or less than its legend says)."""
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", multialignment="center",
            fontsize=9, color="0.3")


def _has_data(ax) -> bool:
    """Whether ``ax`` draws any finite data point (reference lines such as ``axhline`` do not count)."""
    for line in ax.lines:
        if line.get_transform() is ax.transData:
            x, y = (np.asarray(v, dtype=float) for v in line.get_data())
            if np.any(np.isfinite(x) & np.isfinite(y)):
                return True
    return any(len(c.get_offsets()) for c in ax.collections)


def _explain_blank(fig) -> None:
    """No panel is silently blank: one without data and without a word says that it has none."""
    for ax in fig.axes:
        if not _has_data(ax) and not ax.texts:
            _explain(ax, "no data in this horizon")


def _line(ax, run, t: np.ndarray, x: np.ndarray, y: np.ndarray, *args, **kwargs):
    """``ax.plot(x, y, ...)`` of a run's samples at times ``t``; where the run stopped early (a failed
    integration) and the curve reaches its last sample, a cross marks the end."""
    line, = ax.plot(x, y, *args, **kwargs)
    failure = run.trajectory.failure
    if failure is not None and len(t) and t[-1] >= run.trajectory.t[-1]:
        labels = ax.get_legend_handles_labels()[1]
        ax.plot([x[-1]], [y[-1]], **FAILED_STYLE, label="_nolegend_" if FAILED_LABEL in labels else FAILED_LABEL)
    return line


def _legend_failures(fig) -> None:
    """Every panel with a failure cross has the cross in its legend."""
    for ax in fig.axes:
        if FAILED_LABEL not in ax.get_legend_handles_labels()[1]:
            continue
        old = ax.get_legend()
        if old is None:
            ax.legend(fontsize=7)
        elif FAILED_LABEL not in [t.get_text() for t in old.get_texts()]:
            ax.legend(fontsize=old.get_texts()[0].get_fontsize(), ncols=old._ncols)


def _whole(ax) -> None:
    """Whole numbers on the x axis (a cycle count)."""
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _tex(v: float) -> str:
    """``v`` for mathtext: plain from 0.01 to 1e4, else a power of ten (with its mantissa unless it is 1), to 3
    significant figures."""
    v = float(v)
    if v == 0 or 0.01 <= abs(v) < 1e4:
        return f"{v:g}"
    mantissa, exponent = f"{v:.2e}".split("e")
    m, e = float(mantissa), int(exponent)
    return f"10^{{{e}}}" if m == 1 else rf"{m:g}\times10^{{{e}}}"


def _stands_for_zero(chi: float) -> bool:
    """chi = 0 is run as chi = 1e-3 (``reproduce.CHI_ZERO``; resolved through c, it comes back within rounding)."""
    return math.isclose(chi, 1e-3, rel_tol=1e-9)


def _chi_label(chi: float) -> str:
    return r"$\chi=10^{-3}$ (for $\chi=0$)" if _stands_for_zero(chi) else rf"$\chi={chi:g}$"


def _state(x0) -> str:
    """A start (theta1, theta2, omega1, omega2) in mathtext."""
    return "$(" + r",\,".join(f"{{{float(v):.4g}}}" for v in x0) + ")$"     # {-1}: a sign, not a minus


def _q(quick: bool) -> str:
    return "\n(--quick)" if quick else ""


def _count(values: Iterable, unit: str = "") -> str:
    values = list(values)
    text = ", ".join(values[:-1]) + (" and " if len(values) > 1 else "") + values[-1]
    return text + unit


def _unique(values: Iterable) -> list:
    seen = []
    for v in values:
        if v not in seen:
            seen.append(v)
    return seen


def _conditions(runs: Sequence, quick: bool, shown: float | None = None, notes: Iterable[str] = ()) -> str:
    """The caption of a figure drawn from ``runs``: the scene and its fixed parameters, the contact (mode, k, r) and
    the solver, chi, the start(s), the horizon (``shown``: the figure cuts the runs there [s]), then the runs that
    failed or failed their checks, then ``notes``. The same words, in the same order, in every figure."""
    first = runs[0]
    v = first.params.values
    parts = [f"scene {first.scene}: "
             + (rf"$m_1=m_2={v['m1']:g}$ kg, $l_1=l_2={v['l1']:g}$ m" if (v["m1"], v["l1"]) == (v["m2"], v["l2"])
                else rf"$m_1={v['m1']:g}$ kg, $m_2={v['m2']:g}$ kg, $l_1={v['l1']:g}$ m, $l_2={v['l2']:g}$ m")]
    for mode in _unique(r.mode for r in runs):
        of = [r for r in runs if r.mode == mode]
        if mode == "rigid":
            parts.append(r"rigid event-driven impacts ($k\to\infty$)")
        else:
            ks = _unique(_tex(r.params.values["k"]) for r in of)
            rs = _unique(_tex(r.params.values["r"]) for r in of)
            parts.append(rf"compliant contact $k={', '.join(ks)}$ N m/rad, $r={', '.join(rs)}$ rad$^{{-1}}$")
    solvers = _unique(f"{r.options.solver.upper()} {r.options.method.upper()} rtol ${_tex(r.options.rtol)}$"
                      for r in runs)
    parts.append(", ".join(solvers))
    chis = _unique(float(r.params.values["chi"]) for r in runs)
    listed = [rf"$10^{{-3}}$ (for $\chi=0$: $c={_tex(_c_of(runs, c))}$ N m s/rad)" if _stands_for_zero(c)
              else f"{c:g}" for c in chis]
    parts.append(rf"$\chi$ = {', '.join(listed)}" if len(chis) <= 6 else
                 rf"$\chi$ at {len(chis)} values from {listed[chis.index(min(chis))]} to {max(chis):g}")
    starts = _unique(tuple(float(x) for x in r.x0) for r in runs)
    parts.append((r"start $(\theta_1,\theta_2,\omega_1,\omega_2)$ = " if len(starts) == 1 else
                  r"starts $(\theta_1,\theta_2,\omega_1,\omega_2)$ = ") + _count([_state(s) for s in starts])
                 + " [rad, rad/s]")
    spans = _unique(f"{min(shown, r.t_end) if shown else r.t_end:g}" for r in runs)
    parts.append(("horizon " if len(spans) == 1 else "horizons ") + _count(spans, " s")
                 + (" (--quick)" if quick else ""))
    for r in runs:
        name = _run_name(r, runs)
        f = r.trajectory.failure
        if f is not None:
            reason = f.reason if len(f.reason) <= 80 else f.reason[:77] + "..."
            parts.append(f"{name} stopped at t = {f.t:.4g} s ({reason}), marked ×")
        failed = [x.check for x in r.verdict.findings if x.severity == "fail"]
        if failed:
            parts.append(f"{name} failed its checks ({', '.join(failed)})")
    return "; ".join([*parts, *notes]) + "."


def _c_of(runs, chi: float) -> float:
    return next(r.params.values["c"] for r in runs if r.params.values["chi"] == chi)


def _run_name(run, runs) -> str:
    """The run among ``runs`` by what sets it apart: chi, and the start or the mode where those differ."""
    name = rf"the run at $\chi={_tex(run.params.values['chi'])}$"
    if len(_unique(tuple(r.x0) for r in runs)) > 1:
        name += f" from {_state(run.x0)}"
    if len(_unique(r.mode for r in runs)) > 1:
        name += f" ({run.mode})"
    return name


def _cut(run, t_max):
    t = run.trajectory.t
    k = t <= t_max + 1e-12
    return t[k], run.trajectory.x[k], {n: v[k] for n, v in run.series.items()}


def _upto_cycles(t: np.ndarray, starts: np.ndarray, n: int = pv.FIG5_CYCLES) -> tuple[np.ndarray, int]:
    """The samples up to the start of cycle ``n + 1`` (all of them with fewer cycles), and how many cycles that is."""
    if len(starts) > 1:
        shown = min(n, len(starts) - 1)
        return t <= starts[shown], shown
    return t <= t[-1], 0


def draw_all(outcomes: dict, model: Model, out: Path, quick: bool) -> list[Figure]:
    runs = {name: o.run for name, o in outcomes.items()}
    figs = [fig02(out, runs["chi=0.8"], quick), fig03(runs["chi=0.8"], model, out, quick),
            *fig04(runs["chi=1"], out, quick), *fig05(runs, out, quick), fig06(runs, out, quick),
            fig07(long_run(runs, 0.8), out, quick), fig08(runs, out, quick), *fig09(outcomes, out, quick),
            fig10(runs, out, quick), *fig11_14(runs["chi=0"], out, quick)]
    return figs


def fig02(out: Path, run=None, quick: bool = False) -> Figure:
    """eq 9's smooth Heaviside; ``run``: a run of the scene, for the r it uses (none: the caption names none)."""
    x = np.linspace(-0.05, 0.05, 2001)
    fig, ax = _subplots(figsize=(6.5, 4.4))
    rs = (10.0, 100.0, 1000.0, 1e4)
    ys = {}
    for r in rs:
        ys[f"r={r:g}"] = 0.5 * (1 + np.tanh(r * x))
        ax.plot(x, ys[f"r={r:g}"], label=rf"$r={_tex(r)}$ rad$^{{-1}}$")
    ax.set(xlabel=r"knee angle $\delta=\theta_2-\theta_1$ [rad]", ylabel=r"$U(\delta)$ [–]",
           title=r"Fig. 2: smooth Heaviside $U(\delta)=\frac{1}{2}\,(1+\tanh\,r\delta)$ (eq 9)")
    ax.legend()
    conditions = "eq 9 alone, no simulation"
    if run is not None:
        r = run.params.values["r"]
        conditions += (f"; the runs of scene {run.scene} use $r={_tex(r)}$ rad$^{{-1}}$: a step "
                       f"${_tex(1 / r)}$ rad wide, far below this scale")
    return _save(fig, out, "fig02_heaviside", "Smooth Heaviside (eq 9 in its tanh form) for several r.", "2",
                 conditions + ".", x=x, **ys)


def fig03(run, model: Model, out: Path, quick: bool = False) -> Figure:
    """The first impact at chi = 0.8 through the adaptive integrator and through fixed-step RK4."""
    import casadi as ca

    fig, (a1, a2) = _subplots(2, 1, figsize=(8, 7), sharex=True)
    fig.suptitle("Fig. 3: the first impact, adaptive BDF (CVODES) against fixed-step RK4")
    a1.set(ylabel="gap $\\delta=\\theta_2-\\theta_1$ [µrad]\n($\\delta>0$: in contact)",
           title=r"(a) the knee angle through the impact")
    a2.set(xlabel=r"$t-t_\mathrm{impact}$ [ns]", ylabel=r"$\omega_1$, $\omega_2$ [rad/s]", title="(b) the rates")
    if not run.impacts:
        for ax in (a1, a2):
            _explain(ax, f"no impact in this horizon{_q(quick)}")
        return _save(fig, out, "fig03_impact_region", "No impact in this horizon.", "3", _conditions([run], quick))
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
    us = 1e9
    for (h, (tf, xf)), style in zip(fixed.items(), ("s--", "^:")):
        a1.plot((tf - im.t) * us, (xf[:, 1] - xf[:, 0]) * 1e6, style, ms=3,
                label=f"fixed-step RK4, $h$ = {h * us:g} ns")
    a1.plot((ta - im.t) * us, (xa[:, 1] - xa[:, 0]) * 1e6, "k-", lw=1.2, label="adaptive BDF (CVODES), sampled")
    a1.axhline(0, color="0.6", lw=0.6)
    a1.set_ylim(-0.6, 0.3)
    a1.legend(fontsize=8)
    a2.plot((ta - im.t) * us, xa[:, 2], label=r"$\omega_1$ (adaptive)")
    a2.plot((ta - im.t) * us, xa[:, 3], label=r"$\omega_2$ (adaptive)")
    tf, xf = fixed[5e-9]
    a2.plot((tf - im.t) * us, xf[:, 3], "^:", ms=3, label=r"$\omega_2$ (fixed 5 ns)")
    a2.legend(fontsize=8)
    caption = (f"The first impact resolved by the adaptive integrator (peak penetration {im.max_penetration:.3g} rad, "
               f"duration {im.duration:.4g} s) against fixed-step RK4 at 20 ns and 5 ns, started from the same state "
               f"60 ns before contact.")
    conditions = _conditions([run], quick, notes=[
        f"shown: 200 ns around the first impact at $t$ = {im.t:.6f} s (peak penetration ${_tex(im.max_penetration)}$ "
        f"rad, duration ${_tex(im.duration)}$ s), both integrators from the run's state 60 ns "
        "before contact"])
    return _save(fig, out, "fig03_impact_region", caption, "3", conditions, t_adaptive=ta, x_adaptive=xa,
                 t_fixed_20ns=fixed[20e-9][0], x_fixed_20ns=fixed[20e-9][1],
                 t_fixed_5ns=fixed[5e-9][0], x_fixed_5ns=fixed[5e-9][1])


def _waveform(ax, run, t_max: float = 2.0) -> None:
    """(a) of Figs. 4 and 11: both angles over the first ``t_max`` seconds."""
    t, x = run.trajectory.t, run.trajectory.x
    tw = t <= t_max
    _line(ax, run, t[tw], t[tw], x[tw, 0], label=r"$\theta_1$")
    _line(ax, run, t[tw], t[tw], x[tw, 1], label=r"$\theta_2$")
    ax.set(xlabel=T_LABEL, ylabel=r"$\theta_1$, $\theta_2$ [rad]", title="(a) time waveform")
    ax.legend()


def fig04(run, out: Path, quick: bool = False) -> list[Figure]:
    t, x, s = run.trajectory.t, run.trajectory.x, run.series
    fig, axes = _subplots(2, 2, figsize=(11, 8.4))
    _waveform(axes[0, 0], run)
    cyc = analysis.cycles(t, s["angular_momentum"], run.impacts)
    k13, n13 = _upto_cycles(t, cyc.starts)
    _line(axes[0, 1], run, t[k13], t[k13], s["angular_momentum"][k13])
    axes[0, 1].set(xlabel=T_LABEL, ylabel=H_LABEL, title=f"(b) angular momentum ({n13} cycles)")
    for i, ax in ((0, axes[1, 0]), (1, axes[1, 1])):
        _line(ax, run, t, x[:, i], x[:, i + 2], lw=0.4)
        ax.set(xlabel=_angle_label(i + 1), ylabel=_rate_label(i + 1),
               title=rf"({'cd'[i]}) phase plane of $\theta_{i + 1}$")
    fig.suptitle(r"Fig. 4: elastic impacts, $\chi=1$ ($c=0$)")
    f1 = _save(fig, out, "fig04_elastic", "chi = 1: waveform, H, phase planes.", "4", _conditions([run], quick),
               t=t, x=x, angular_momentum=s["angular_momentum"])
    fig, ax = _subplots(figsize=(8, 4.4))
    e = s["energy"]
    _line(ax, run, t, t, (e - e[0]) / abs(e[0]))
    ax.set(xlabel=T_LABEL, ylabel=r"$(E-E_0)\,/\,|E_0|$ [–]",
           title=r"Fig. 4 (energy): energy conservation at $\chi=1$")
    f2 = _save(fig, out, "fig04e_energy_conservation", "chi = 1: relative energy error against time.", "4 (energy)",
               _conditions([run], quick), t=t, energy=e)
    return [f1, f2]


def _first_cycle_after_first_impact(run):
    t, x = run.trajectory.t, run.trajectory.x
    t0 = run.impacts[0].t if run.impacts else 0.0
    cyc = analysis.cycles(t, run.series["angular_momentum"])
    later = cyc.starts[cyc.starts > t0]
    t1 = later[0] if len(later) else t[-1]
    k = (t > t0) & (t <= t1)
    return x[k]


def fig05(runs: dict, out: Path, quick: bool = False) -> list[Figure]:
    fig, axes = _subplots(4, 2, figsize=(10, 15.5))
    data = {}
    chis = (0.9, 0.8, 0.7, 0.6)
    limit = {c: _first_cycle_after_first_impact(runs[f"chi={c:g}"]) for c in chis}
    reference = runs["chi=0.9"]
    shown, notes = [], []
    for row, chi in enumerate(chis):
        run = runs[f"chi={chi:g}"]
        t, x = run.trajectory.t, run.trajectory.x
        cyc = analysis.cycles(t, run.series["angular_momentum"])
        k, n = _upto_cycles(t, cyc.starts)
        shown.append(rf"{n} at $\chi={chi:g}$")
        for i in (0, 1):
            ax = axes[row, i]
            _line(ax, run, t[k], x[k, i], x[k, i + 2], lw=0.4, label=f"the first {n} cycles")
            if reference.impacts:
                ax.plot(limit[0.9][:, i], limit[0.9][:, i + 2], "k--", lw=0.7,
                        label=r"limiting curve ($\chi=0.9$, first cycle after the first impact)")
            ax.set(xlabel=_angle_label(i + 1), ylabel=_rate_label(i + 1),
                   title=rf"({'abcdefgh'[2 * row + i]}) $\theta_{i + 1}$, $\chi={chi:g}$")
            if row == 0:
                ax.legend(fontsize=7)
        data[f"x_chi{chi}"] = x[k]
    if not reference.impacts:
        notes.append(r"no impact at $\chi=0.9$ in this horizon: no limiting curve")
    fig.suptitle(rf"Fig. 5: phase planes, up to {pv.FIG5_CYCLES} cycles, and the limiting curve")
    f1 = _save(fig, out, "fig05_phase_planes", "Phase planes for chi = 0.9, 0.8, 0.7, 0.6 (13 cycles) with the "
               "outermost post-impact cycle as the limiting curve.", "5",
               _conditions([runs[f"chi={c:g}"] for c in chis], quick,
                           notes=[f"cycles shown: {', '.join(shown)}", *notes]), **data)
    fig, axes = _subplots(1, 2, figsize=(11, 5))
    notes = []
    for chi, xs in limit.items():
        if not runs[f"chi={chi:g}"].impacts:
            notes.append(rf"no impact at $\chi={chi:g}$ in this horizon")
            continue
        for i in (0, 1):
            axes[i].plot(xs[:, i], xs[:, i + 2], lw=0.8, label=_chi_label(chi))
    second = runs.get("fig10 second start")
    if second is not None and second.impacts:
        xs = _first_cycle_after_first_impact(second)
        for i in (0, 1):
            axes[i].plot(xs[:, i], xs[:, i + 2], "k:", lw=0.9, label=rf"$\chi=0.8$, start {_state(second.x0)}")
    elif second is not None:
        notes.append("no impact from the second start in this horizon")
    for i in (0, 1):
        axes[i].set(xlabel=_angle_label(i + 1), ylabel=_rate_label(i + 1), title=rf"({'ab'[i]}) $\theta_{i + 1}$")
        if axes[i].lines:
            axes[i].legend(fontsize=7)
    fig.suptitle(r"Fig. 5 (limiting curve): the first cycle after the first impact, for each $\chi$ and a second "
                 "start of the same energy")
    shown_runs = [runs[f"chi={c:g}"] for c in chis] + ([second] if second is not None else [])
    f2 = _save(fig, out, "fig05_limiting_curve", "First cycle after the first impact for each chi and for a second "
               "start of the same energy.", "5 (limiting curve)", _conditions(shown_runs, quick, notes=notes),
               **{f"chi{c}": v for c, v in limit.items()})
    return [f1, f2]


def fig06(runs: dict, out: Path, quick: bool = False) -> Figure:
    fig, ax = _subplots(figsize=(9, 5.4))
    data = {}
    shown = []
    for chi in (0.9, 0.8, 0.7, 0.6):
        run = runs[f"chi={chi:g}"]
        t, _, s = _cut(run, 20.0)
        _line(ax, run, t, t, s["angular_momentum"], lw=0.6, label=_chi_label(chi))
        data[f"t_chi{chi}"], data[f"H_chi{chi}"] = t, s["angular_momentum"]
        shown.append(run)
    run = runs["chi=0"]
    t, _, s = _cut(run, 20.0)
    _line(ax, run, t, t, s["angular_momentum"], lw=0.6, label=_chi_label(1e-3))
    shown.append(run)
    data["t_chi0"], data["H_chi0"] = t, s["angular_momentum"]
    ax.set(xlabel=T_LABEL, ylabel=H_LABEL, title="Fig. 6: angular momentum $H$ about the upper hinge")
    ax.legend(fontsize=8)
    return _save(fig, out, "fig06_momentum", "Angular momentum against time for several chi.", "6",
                 _conditions(shown, quick, shown=20.0), **data)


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


def _env_text(p, fmt=("{:.4g}", "{:.3g}", "{:.3g}")) -> str:
    a, al, be = (f.format(p[k]) for f, k in zip(fmt, ("A", "alpha", "beta")))
    return rf"$A$ = {a}, $\alpha$ = {al}, $\beta$ = {be}"


def _frq_text(p, fmt=("{:.4g}", "{:.3g}", "{:.3g}")) -> str:
    b, c, tau = (f.format(p[k]) for f, k in zip(fmt, ("B", "C", "tau")))
    return rf"$B$ = {b}, $C$ = {c}, $\tau$ = {tau}"


def _frq_label(frq) -> str:
    return f"ours, eq 23: {_frq_text(frq)}"


def _no_fit(ax, style: str, what: str) -> None:
    """A legend entry saying a fit did not converge (nothing is drawn for it)."""
    ax.plot([], [], style, label=f"{what}: no fit (did not converge)")


def _asymptotic_note(horizon: float) -> list[str]:
    return ([f"the asymptotic zone needs {pv.PAPER_HORIZON:g} s: its claims are not judged at this horizon"]
            if horizon < pv.PAPER_HORIZON else [])


def fig07(run, out: Path, quick: bool = False) -> Figure:
    t, s = run.trajectory.t, run.series
    c = analysis.cycles(t, s["angular_momentum"], run.impacts)
    env, frq = analysis.envelope_fit(c), analysis.frequency_fit(c)
    fig, (a1, a2, a3) = _subplots(1, 3, figsize=(17, 5.4))
    tt = np.linspace(max(c.peak_t[0], 1e-3) if len(c.peak_t) else 1e-3, t[-1], 400)
    _line(a1, run, t, t, s["angular_momentum"], lw=0.3, label="$H$")
    a1.plot(c.peak_t, c.peak_h, "o", ms=2, label="per-cycle maxima")
    if env.converged:
        a1.plot(tt, _envelope(env, tt), "k--", label=f"ours, eq 22: {_env_text(env)}")
    else:
        _no_fit(a1, "k--", "ours, eq 22")
    p1 = pv.TABLE_1[0.8]
    a1.plot(tt, _paper_envelope(0.8, tt), "r:", lw=1.5, label=f"paper, Table 1: {_env_text(p1, ('{}',) * 3)}")
    a1.set(xlabel=T_LABEL, ylabel=H_LABEL, title="(a) angular momentum and its envelope (eq 22)")
    a1.legend(fontsize=7)
    n = np.arange(1, c.count + 1)
    if c.count:
        a2.plot(n, c.periods, "o-", ms=2, lw=0.6, label="period per cycle")
        a2.axhline(c.mean_period(), color="k", ls="--",
                   label=f"ours, mean on the asymptotic zone: {c.mean_period():.4f} s")
    a2.axhline(pv.MEAN_PERIOD, color="r", ls=":", label=f"paper: {pv.MEAN_PERIOD} s")
    if frq.converged:
        a2.plot(n, 2 * np.pi / _omega(frq, c.mid_t), "k-", lw=0.8, label=r"ours, $2\pi/\omega$ of the eq 23 fit")
    else:
        _no_fit(a2, "k-", "ours, eq 23")
    a2.plot(n, 2 * np.pi / _paper_omega(0.8, c.mid_t), "r-", lw=0.8, label=r"paper, $2\pi/\omega$, eq 23 with Table 2")
    a2.set(xlabel="cycle $n$", ylabel="period $T$ [s]", title="(b) periodicity")
    _whole(a2)
    a2.legend(fontsize=7)
    p2 = pv.TABLE_2[0.8]
    a3.plot(c.mid_t, c.omega, "o", ms=2, label=r"$2\pi\,/$ period, per cycle")
    if frq.converged:
        a3.plot(tt, _omega(frq, tt), "k--", label=_frq_label(frq))
    else:
        _no_fit(a3, "k--", "ours, eq 23")
    a3.plot(tt, _paper_omega(0.8, tt), "r:", lw=1.5, label=f"paper, Table 2: {_frq_text(p2, ('{}',) * 3)}")
    a3.set(xlabel=T_LABEL, ylabel=r"$\omega$ [rad/s]", title="(c) angular frequency (eq 23)")
    a3.legend(fontsize=7)
    if not c.count:
        for ax in (a2, a3):
            _explain(ax, f"no complete cycle in this horizon{_q(quick)}")
    fig.suptitle(r"Fig. 7: envelope, period and angular frequency of $H$ at $\chi=0.8$; black: ours, red: the "
                 "paper's fits (eqs 22–23, Tables 1–2)")
    conditions = _conditions([run], quick, notes=[f"{c.count} complete cycles", *_asymptotic_note(t[-1])])
    return _save(fig, out, "fig07_envelope_period", f"H with its envelope fit, period per cycle and angular frequency "
                 f"over {t[-1]:g} s, ours (black) beside the paper's eq 22-23 curves with Tables 1-2 (red).", "7",
                 conditions, peak_t=c.peak_t, peak_h=c.peak_h, periods=c.periods, mid_t=c.mid_t, omega=c.omega,
                 paper_envelope=_paper_envelope(0.8, c.peak_t), paper_omega=_paper_omega(0.8, c.mid_t))


def fig08(runs: dict, out: Path, quick: bool = False) -> Figure:
    fig, ax = _subplots(figsize=(10, 6))
    data = {}
    horizons = set()
    shown = []
    for name, chi in [(f"chi={c}", c) for c in (0.9, 0.8, 0.7, 0.6)] + [("chi=0", 0.0)]:
        run = long_run(runs, chi)
        shown.append(run)
        t = run.trajectory.t
        horizons.add(horizon_of(run))
        c = analysis.cycles(t, run.series["angular_momentum"])
        env = analysis.envelope_fit(c)
        line, = ax.plot(c.peak_t, c.peak_h, "o", ms=2)
        tt = np.linspace(max(c.peak_t[0], 1e-3) if len(c.peak_t) else 1e-3, t[-1], 300)
        label = _chi_label(1e-3 if chi == 0 else chi)
        if env.converged:
            ax.plot(tt, _envelope(env, tt), color=line.get_color(), label=f"{label}: ours, $R^2$ = {env.r2:.4f}")
        else:
            ax.plot([], [], color=line.get_color(), label=f"{label}: ours, no fit (did not converge)")
        ax.plot(tt, _paper_envelope(chi, tt), ":", lw=1.5, color=line.get_color(), label=f"{label}: paper (Table 1)")
        data[f"peaks_{name}"] = np.column_stack([c.peak_t, c.peak_h]) if c.count else np.zeros((0, 2))
        data[f"paper_{name}"] = np.column_stack([tt, _paper_envelope(chi, tt)])
    span = "/".join(f"{h:g}" for h in sorted(horizons))
    ax.set(xlabel=T_LABEL, ylabel=f"envelope of {H_LABEL}",
           title="Fig. 8: envelopes of $H$, our eq 22 fits (solid) and the paper's Table 1 (dotted)")
    ax.legend(fontsize=7, ncols=2)
    conditions = _conditions(shown, quick, notes=["dots: the per-cycle maxima of $H$",
                                                  *_asymptotic_note(min(horizons))])
    return _save(fig, out, "fig08_envelopes", f"Envelopes of the angular momentum over {span} s with our eq 22 fits "
                 "(solid) and the paper's Table 1 curves (dotted).", "8", conditions, **data)


def fig09(outcomes: dict, out: Path, quick: bool) -> list[Figure]:
    scan, horizon = energy_scan(outcomes)
    missing = scan_missing(outcomes, scan, horizon)
    fig, ax = _subplots(figsize=(9, 5.6))
    shown = {}
    drawn = []
    for chi in sorted(scan):
        if chi in (1e-3, 0.2, 0.4, 0.6, 0.7, 0.8, 0.9, 1.0) or quick:
            run = scan[chi][1]
            t, _, s = _cut(run, horizon)
            _line(ax, run, t, t, s["energy"], lw=0.8, label=_chi_label(chi))
            drawn.append(run)
            shown[f"t_chi{chi:g}"], shown[f"E_chi{chi:g}"] = t, s["energy"]
    for chi, o in sorted(missing.items()):
        if chi in (1e-3, 0.2, 0.4, 0.6, 0.7, 0.8, 0.9, 1.0) or quick:
            t, _, s = _cut(o.run, horizon)
            _line(ax, o.run, t, t, s["energy"], lw=0.8, label=_chi_label(chi))
            drawn.append(o.run)
    ax.set(xlabel=T_LABEL, ylabel=E_LABEL, title="Fig. 9(a): energy against time")
    if drawn:
        ax.legend(fontsize=7, ncols=2)
    f1 = _save(fig, out, "fig09a_energy", "Energy against time for chi from 0 (1e-3) to 1.", "9(a)",
               _conditions(drawn or [o.run for o in outcomes.values()][:1], quick, shown=horizon), **shown)
    chis = np.array(sorted(scan))
    ends = np.array([scan[c][0] for c in chis])
    fig, ax = _subplots(figsize=(8, 5))
    ax.plot(chis, ends, "o-", ms=4, label=f"$E$ at $t$ = {horizon:g} s")
    if len(chis):
        k = int(np.argmin(ends))
        ax.plot(chis[k], ends[k], "r*", ms=14, label=rf"largest loss at $\chi={chis[k]:g}$")
    else:
        _explain(ax, f"no run reached t = {horizon:g} s")
    doubtful = [i for i, c in enumerate(chis) if scan[c][1].verdict.status == "fail"
                or scan[c][1].trajectory.failure is not None]
    if doubtful:
        ax.plot(chis[doubtful], ends[doubtful], "s", ms=11, mfc="none", mec="red", mew=1.2,
                label="run failed its checks or stopped after the horizon")
    if missing:
        ax.plot(sorted(missing), [0.04] * len(missing), transform=ax.get_xaxis_transform(), **FAILED_STYLE,
                label=f"run failed before $t$ = {horizon:g} s: no value")
    ax.axvline(pv.LOSS_EXTREMUM_CHI, color="0.5", ls=":", label=r"paper: $\chi=0.8$")
    ax.set(xlabel=r"coefficient of restitution $\chi$ [–]", ylabel=f"$E$ at $t$ = {horizon:g} s [J]",
           title=f"Fig. 9(b): energy left at $t$ = {horizon:g} s against $\\chi$")
    ax.legend()
    runs = [scan[c][1] for c in chis] + [o.run for o in missing.values()]
    notes = [rf"no value at $\chi={c:g}$ (its run stopped at t = {o.run.trajectory.t[-1]:.4g} s)"
             for c, o in sorted(missing.items())]
    f2 = _save(fig, out, "fig09b_energy_vs_chi", "Energy left at the horizon against chi (fine grid near 0.8).",
               "9(b)", _conditions(runs or [o.run for o in outcomes.values()][:1], quick, shown=horizon, notes=notes),
               chi=chis, energy=ends)
    return [f1, f2]


def fig10(runs: dict, out: Path, quick: bool = False) -> Figure:
    a, b = runs["chi=0.8"], runs["fig10 second start"]
    horizon = b.trajectory.t[-1]
    ta, _, sa = _cut(a, horizon)
    fig, ax = _subplots(figsize=(8, 5))
    _line(ax, a, ta, ta, sa["energy"], label=f"start {_state(a.x0)}")
    _line(ax, b, b.trajectory.t, b.trajectory.t, b.series["energy"], label=f"start {_state(b.x0)}")
    ax.set(xlabel=T_LABEL, ylabel=E_LABEL, title=r"Fig. 10: two starts of the same energy, $\chi=0.8$")
    ax.legend()
    return _save(fig, out, "fig10_same_energy", "Energy decay from two initial conditions of equal energy.", "10",
                 _conditions([a, b], quick, shown=horizon, notes=[f"$E_0$ = {b.series['energy'][0]:.6g} J"]),
                 t1=ta, e1=sa["energy"], t2=b.trajectory.t, e2=b.series["energy"])


def fig11_14(run, out: Path, quick: bool = False) -> list[Figure]:
    t, x, s = run.trajectory.t, run.trajectory.x, run.series
    c, first, second = plastic_cycles(run)
    conditions = _conditions([run], quick)
    limit = r"$\chi\to0$ (run as $\chi=10^{-3}$)"
    fig, axes = _subplots(2, 2, figsize=(11, 8.4))
    _waveform(axes[0, 0], run)
    if c.count >= 3:
        k = (t >= c.starts[2]) & (t < c.starts[3])
        axes[0, 1].plot(x[k, 0], x[k, 2], label=r"$\theta_1$")
        axes[0, 1].plot(x[k, 1], x[k, 3], "--", label=r"$\theta_2$")
        axes[0, 1].legend()
    else:
        _explain(axes[0, 1], f"fewer than 3 complete cycles\nin this horizon{_q(quick)}")
    axes[0, 1].set(xlabel=r"$\theta_1$, $\theta_2$ [rad]", ylabel=r"$\omega_1$, $\omega_2$ [rad/s]",
                   title="(b) one phase-plane cycle (the 3rd)")
    k, n13 = _upto_cycles(t, c.starts)
    for i, ax in ((0, axes[1, 0]), (1, axes[1, 1])):
        _line(ax, run, t[k], x[k, i], x[k, i + 2], lw=0.5)
        ax.set(xlabel=_angle_label(i + 1), ylabel=_rate_label(i + 1),
               title=rf"({'cd'[i]}) $\theta_{i + 1}$, {n13} cycles")
    fig.suptitle(f"Fig. 11: plastic impacts, {limit}: waveform and phase planes")
    f11 = _save(fig, out, "fig11_plastic", "chi -> 0: waveform and phase planes.", "11", conditions, t=t[k], x=x[k])
    fig, ax = _subplots(figsize=(9, 4.8))
    _line(ax, run, t, t, s["angular_momentum"], lw=0.4)
    ax.set(xlabel=T_LABEL, ylabel=H_LABEL, title=rf"Fig. 12: angular momentum $H$, $\chi\to0$ ({c.count} cycles)")
    f12 = _save(fig, out, "fig12_plastic_momentum", "chi -> 0: angular momentum.", "12", conditions, t=t,
                angular_momentum=s["angular_momentum"])
    fig, ax = _subplots(figsize=(9, 4.8))
    ax.plot(c.mid_t, c.omega, "o-", ms=2, lw=0.5, label=r"$2\pi\,/$ period, per cycle")
    frq = analysis.frequency_fit(c)
    tt = np.linspace(c.mid_t[0] if c.count else 0.0, t[-1], 400)
    if frq.converged:
        ax.plot(tt, _omega(frq, tt), "k--", label=_frq_label(frq))
    else:
        _no_fit(ax, "k--", "ours, eq 23")
    p2 = pv.TABLE_2[0.0]
    ax.plot(tt, _paper_omega(0.0, tt), "r:", lw=1.5, label=f"paper, Table 2: {_frq_text(p2, ('{}',) * 3)}")
    if not c.count:
        _explain(ax, f"no complete cycle in this horizon{_q(quick)}")
    ax.set(xlabel=T_LABEL, ylabel=r"$\omega=2\pi/T$ [rad/s]",
           title=rf"Fig. 13: angular frequency per cycle, $\chi\to0$ ({c.count} cycles)")
    ax.legend(fontsize=8, loc="lower right")
    f13 = _save(fig, out, "fig13_plastic_frequency", "chi -> 0: angular frequency per cycle with our eq 23 fit and the "
                "paper's Table 2 curve.", "13", conditions, t=c.mid_t, omega=c.omega,
                paper_omega=_paper_omega(0.0, c.mid_t))
    fig, axes = _subplots(2, 2, figsize=(11, 8.4))
    _line(axes[0, 0], run, t, t, s["energy"])
    axes[0, 0].set(xlabel=T_LABEL, ylabel=E_LABEL, title="(a) energy")
    n = np.arange(1, len(first) + 1)
    axes[0, 1].semilogy(n, first, "o", ms=3, label="first impact of the cycle")
    has_second = bool(np.any(second > 0))
    axes[0, 1].semilogy(n, np.where(second > 0, second, np.nan), "x", ms=3,
                        label="second impact" if has_second or not c.count else "second impact: none in these cycles")
    axes[0, 1].set(xlabel="cycle $n$", ylabel=r"energy lost $\Delta E$ [J]", title="(b) first and second impact")
    axes[1, 0].plot(n, first, "o-", ms=3)
    axes[1, 0].set(xlabel="cycle $n$", ylabel=r"$\Delta E$ of the first impact [J]", title="(c) loss per impact")
    ratio = first[1:] / first[:-1]
    axes[1, 1].plot(n[1:], ratio, "o-", ms=3)
    axes[1, 1].axhline(1, color="0.5", ls=":")
    axes[1, 1].set(xlabel="cycle $n$", ylabel=r"$\Delta E_n\,/\,\Delta E_{n-1}$ [–]",
                   title="(d) ratio of successive losses")
    for ax in (axes[0, 1], axes[1, 0], axes[1, 1]):
        _whole(ax)
    if c.count:
        axes[0, 1].legend()
    else:
        for ax in (axes[0, 1], axes[1, 0], axes[1, 1]):
            _explain(ax, f"no complete cycle in this horizon{_q(quick)}")
    if c.count == 1:
        _explain(axes[1, 1], f"one complete cycle: no ratio{_q(quick)}")
    fig.suptitle(rf"Fig. 14: energy and the loss per impact, {limit}")
    f14 = _save(fig, out, "fig14_plastic_energy", "chi -> 0: energy, loss per impact, ratio of successive losses.",
                "14", conditions, t=t, energy=s["energy"], first=first, second=second)
    return [f11, f12, f13, f14]
