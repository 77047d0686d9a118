"""The figure of a swing solution (``ocp.plot``): what the NLP found, against t, with its constraints drawn.

Four panels share t [s]: the angles (the target marked), the rates (the rate bound if any), the swing stopper's
gap (the stopper at 0, the compressed side shaded) and the hip torque (piecewise constant, its bounds
+-u_max); every impact of the NLP's motion (its gap closing through 0 between two RK4 substeps) is a dotted
line across the panels. The caption states the scene, the horizon, the grid, the bounds, the end condition,
the NLP's contact, the cost and IPOPT's status (and, for a failed solve, the binding constraint).

The layout is fixed (no layout engine), so a figure drawn again from the same result is the same bytes; the
files are written through ``selfimpact.analysis.output.write`` (atomically, with no date or version in them).
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from selfimpact.runtime import SettingError

#: the formats ``swing_figure`` writes when given a path: the PNG, and vector copies for print
FORMATS = ("png", "svg", "pdf")
#: matplotlib settings under which the vector files are the same bytes on every drawing (a fixed SVG id salt, no
#: embedded date) and fit for print (TrueType fonts in the PDF)
_RC = {"svg.hashsalt": "selfimpact", "svg.fonttype": "path", "pdf.fonttype": 42}
_CREATOR = "selfimpact control"
_COLOURS = ("C0", "C1", "C2", "C4", "C5", "C6")


def _metadata(fmt: str, title: str) -> dict:
    if fmt == "png":
        return {"Title": title, "Software": _CREATOR}
    if fmt == "svg":
        return {"Title": title, "Creator": _CREATOR, "Date": None}
    return {"Title": title, "Creator": _CREATOR, "Producer": None, "CreationDate": None}


#: the caption's symbols: (mathtext without a space inside, so that a paragraph wraps at its spaces; plain)
_SYMBOLS = {"u": (r"$|u|\leq$", "|u| <= "), "omega": (r"$|\omega_i|\leq$", "|omega_i| <= "),
            "theta": (r"$\theta_1(T)$", "theta1(T)"), "effort": (r"$\int{u^2}dt$", "int u^2 dt"),
            "chi": (r"$\chi$", "chi"), "cost": (r"N$^2$m$^2$s", "N^2 m^2 s")}


def caption(result, math: bool = False) -> str:
    """The figure's caption: the problem as solved and its outcome, in one paragraph (``math``: the symbols in
    matplotlib's mathtext)."""
    s = result.settings
    nq = result.x.shape[1] // 2
    m = {name: pair[0 if math else 1] for name, pair in _SYMBOLS.items()}
    bounds = f"{m['u']}{s['u_max']:.4g} N m"
    if s.get("omega_max") is not None:
        bounds += f", {m['omega']}{s['omega_max']:.4g} rad/s at the nodes"
    reach = f"{m['theta']} = {s['target']:.4g} rad"
    ends = {"stopper": f"{reach}, the {s['stopper']} on its stopper, at rest", "rest": f"{reach}, at rest",
            "angle": reach}
    text = (f"Scene {s.get('scene', '?')} ({nq} links): minimum effort {m['effort']} over T = {s['T']:.4g} s, "
            f"N = {s['N']} intervals of {s['substeps']} RK4 steps; {bounds}; end: {ends[s['end']]}; the NLP's "
            f"contact {m['chi']} = {s['chi']:.4g}, k = {s['k']:.4g} N m/rad, r = {s['r']:.4g}. IPOPT: "
            f"{result.status} after {result.iterations} iterations; cost {result.cost:.5g} {m['cost']}, largest "
            f"shooting gap {result.defect:.2g}.")
    if not result.success:
        text += f" Not a solution: the last iterate is drawn; binding: {result.binding}."
    return text


def _sci(value: float) -> str:
    """A number for a legend: 10 as 10, 1e12 as $10^{12}$, 2.2e3 as $2.2\times10^{3}$."""
    if value == 0 or 1e-2 <= abs(value) < 1e4:
        return f"{value:.3g}"
    mantissa, exponent = f"{value:.2e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    power = f"10^{{{int(exponent)}}}"
    return f"${power}$" if mantissa == "1" else rf"${mantissa}\times{power}$"


def _impacts(result) -> np.ndarray:
    """The impacts of the NLP's motion (``Rollout.impacts``); none known without a rollout."""
    return result.rollout.impacts() if result.rollout is not None else np.array([])


def swing_figure(result, path=None, *, resimulations: Sequence = (), formats: Sequence[str] = FORMATS,
                 dpi: float = 150, title: str | None = None):
    """Draw a swing solution; with ``path``, write it as ``<path>.<format>`` for each of ``formats``.

    Parameters
    ----------
    result : selfimpact.control.ocp.SwingResult
        What ``ocp.swing`` returned (a failed solve's last iterate is drawn and said to be one).
    path : str or pathlib.Path, optional
        The files' stem (a ``.png``, ``.svg`` or ``.pdf`` suffix is taken off); its folder must exist.
    resimulations : sequence of selfimpact.control.ocp.Resimulation
        Open-loop runs of the torque (``ocp.resimulate``) whose angles are drawn over the NLP's, labelled by
        their k.
    formats : sequence of str
        Among ``png``, ``svg``, ``pdf``.
    dpi : float
        The PNG's resolution.
    title : str, optional
        A title over the panels (none by default: the caption says what the figure is).

    Returns
    -------
    matplotlib.figure.Figure
        Not registered with pyplot (nothing to close); ``fig.axes`` are the angle, rate, gap and torque panels.

    Raises
    ------
    selfimpact.runtime.SettingError
        A format is not one of ``FORMATS``, or ``dpi`` is not a number > 0 (``ocp.plot``, the entrance, also
        checks that ``result`` and ``resimulations`` are what ``ocp.swing`` and ``ocp.resimulate`` return).
    """
    import matplotlib
    from matplotlib.figure import Figure

    from . import arguments

    if isinstance(formats, str) or not all(isinstance(f, str) and f in FORMATS for f in formats):
        raise SettingError(f"formats = {arguments.shown(formats)}: allowed a sequence of {', '.join(FORMATS)}")
    dpi = arguments.positive("dpi", dpi, "1/inch")
    s = result.settings
    nq = result.x.shape[1] // 2
    lines = textwrap.wrap(caption(result, math=True), 150)
    fig = Figure(figsize=(7.5, 9.0))
    # the caption's lines below the t axis (its label and ticks take 0.055 of the height)
    grid = fig.add_gridspec(4, 1, left=0.12, right=0.97, top=0.955 if title else 0.98,
                            bottom=0.075 + 0.0135 * len(lines), hspace=0.12)
    axes = [fig.add_subplot(grid[0])]
    axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in range(1, 4)]
    a_angle, a_rate, a_gap, a_u = axes
    fine = result.rollout
    for i in range(nq):
        colour = _COLOURS[i % len(_COLOURS)]
        if fine is not None:
            a_angle.plot(fine.t, fine.x[:, i], "-", color=colour, lw=1.0)
            a_rate.plot(fine.t, fine.x[:, nq + i], "-", color=colour, lw=1.0)
        a_angle.plot(result.t, result.x[:, i], "o", color=colour, ms=3, label=rf"$\theta_{{{i + 1}}}$")
        a_rate.plot(result.t, result.x[:, nq + i], "o", color=colour, ms=3, label=rf"$\omega_{{{i + 1}}}$")
    for run, style in zip(resimulations, ("--", ":", "-."), strict=False):
        for i in range(nq):
            a_angle.plot(run.t, run.x[:, i], style, color="0.25", lw=0.9,
                         label=f"open loop, k = {_sci(run.settings['k'])} N m/rad" if i == 0 else None)
    a_angle.axhline(s["target"], color="0.5", lw=0.8, ls="--", label=rf"target $\theta_1(T)$ = {s['target']:g} rad")
    a_angle.set_ylabel("angle [rad]")
    if s.get("omega_max") is not None:
        for sign in (1, -1):
            a_rate.axhline(sign * s["omega_max"], color="C3", lw=0.9, ls="--", gid="omega_max",
                           label=rf"$\pm\omega_{{\max}}$ = {s['omega_max']:.3g} rad/s" if sign > 0 else None)
    a_rate.axhline(0.0, color="0.7", lw=0.6)
    a_rate.set_ylabel("rate [rad/s]")
    if result.gap is not None:
        if fine is not None:
            a_gap.plot(fine.t, fine.gap, "-", color="C2", lw=1.0)
        a_gap.plot(result.t, result.gap, "o", color="C2", ms=3, label=r"gap $\delta$ ($\delta > 0$: compressed)")
    a_gap.axhline(0.0, color="k", lw=1.0, gid="stopper", label=f"stopper ({s['stopper']})")
    a_gap.axhspan(0.0, 1.0, color="C3", alpha=0.08, lw=0, gid="compressed")
    low = min(float(np.min(result.gap)) if result.gap is not None else -0.1, -1e-3)
    high = max(float(np.max(fine.gap if fine is not None else result.gap)) if result.gap is not None else 0.0, 0.0)
    a_gap.set_ylim(low - 0.05 * (high - low), high + 0.15 * (high - low))
    a_gap.set_ylabel(f"gap of {s['stopper']} [rad]")
    edges = np.append(result.t[:-1], result.t[-1])
    a_u.stairs(result.u, edges, color="C0", lw=1.2, label=r"$u(t)$", baseline=None)
    for sign in (1, -1):
        a_u.axhline(sign * s["u_max"], color="C3", lw=0.9, ls="--", gid="u_max",
                    label=rf"$\pm u_{{\max}}$ = {s['u_max']:.4g} N m" if sign > 0 else None)
    a_u.axhline(0.0, color="0.7", lw=0.6)
    a_u.set_ylabel("hip torque $u$ [N m]")
    a_u.set_xlabel("$t$ [s]")
    hits = _impacts(result)
    for n, t_hit in enumerate(hits):
        for ax in axes:
            ax.axvline(t_hit, color="C3", lw=0.8, ls=":", gid="impact",
                       label=f"impact ({len(hits)})" if n == 0 and ax is a_gap else None)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    for ax in axes:
        ax.legend(fontsize=7, loc="best", ncol=2)
        ax.set_xlim(0.0, s["T"])
    if title:
        fig.suptitle(title, fontsize=10)
    fig.text(0.02, 0.012, "\n".join(lines), fontsize=7.2, va="bottom", ha="left",
             color="0.1" if result.success else "C3", gid="caption")
    if path is not None:
        from selfimpact.analysis import output

        stem = Path(path)
        if stem.suffix in {f".{f}" for f in FORMATS}:
            stem = stem.with_suffix("")
        name = title or caption(result)[:80]
        with matplotlib.rc_context(_RC):
            for fmt in formats:
                meta = _metadata(fmt, name)
                output.write(Path(f"{stem}.{fmt}"),
                             lambda fh, fmt=fmt, meta=meta: fig.savefig(fh, format=fmt, dpi=dpi, metadata=meta))
    return fig
