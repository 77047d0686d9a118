"""Figures from a sweep dataset (matplotlib, Agg), each as PNG, SVG and PDF beside each other.

- ``bifurcation``: against a parameter axis (chi by default), three panels sharing it: the Poincaré section (the
  coordinate ``sweep.json``'s ``section`` names, theta1 by default, at every upward zero crossing of H in the
  window after the transient: one small dot per crossing, every crossing of every run, coloured by the run's
  attractor), the impacts in each cycle of that window (one dot per cycle and run, so a period-n pattern shows
  as n levels) with the median per run, and the energy at the end of the horizon [J]. Failed runs are marked
  on the axis (a red cross, counted in the legend), refinement runs by ticks along the top of the section panel.
  A continued sweep draws its branches apart: the medians and end energies of the way up solid, of the way back
  down dashed, so a hysteresis loop (two attractors at one value) shows as two lines.
- ``start_map``: over two start coordinates, three images over the grid of starts: the attractor (a discrete
  colour per kind, a legend with counts), the median impacts per cycle in the window (one colour per integer
  level) and the energy at the end [J]. A strided or refined map is drawn over the grid of starts it has, each
  cell showing its nearest run (the caption says so); failed starts are crossed.

Every figure has one title, axis labels with symbols (chi, theta, omega in mathtext) and units, and a caption
under the panels: the scene, the fixed parameters, the horizon and the section's window, the start, the runs and
failures. A panel with nothing to draw says why in the panel (``--quick``: a horizon too short for cycles).
Text from the spec (its name, the scene's path) is shown as written: a ``$`` is escaped, so matplotlib never
reads it as mathtext. The vector files are the same bytes for the same dataset (a fixed ``svg.hashsalt``,
metadata without dates or versions); each file is written atomically (``atomic.atomic_write``); a write that
fails raises ``dataset.WriteError``.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from . import dataset
from .atomic import atomic_write, why
from .spec import is_start

FORMATS = ("png", "svg", "pdf")
CREATOR = "selfimpact sweep"
RC = {"svg.hashsalt": "selfimpact", "svg.fonttype": "path", "pdf.fonttype": 42, "text.usetex": False}
UNITS = {"theta": "rad", "phi": "rad", "knee": "rad", "omega": "rad/s", "knee_rate": "rad/s", "k": "N m/rad",
         "c": "N m s/rad", "r": "1", "chi": "1", "xi": "1", "angle": "rad", "m": "kg", "l": "m", "d": "m",
         "J": "kg m$^2$", "g": "m/s$^2$", "phi_s": "rad", "rtol": "1", "atol": "1", "max_step": "s", "dt_out": "s",
         "step": "s"}
GREEK = {"chi": r"\chi", "xi": r"\xi", "phi_s": r"\varphi_s"}
#: a colour per attractor kind (period-k: shades of blue by k), and the order of the legend
KIND_COLOURS = {"rest": "#525252", "sticking": "#8c564b", "transient": "#ffbb78", "quasi-periodic": "#2ca02c",
                "chaotic": "#d62728", "escaped": "#000000", "unclassified": "#969696", "none": "#f7b6d2"}
KIND_ORDER = ("rest", "sticking", "period", "transient", "quasi-periodic", "chaotic", "escaped", "unclassified",
              "none")
FAILED = ("error", "fail")
FAILED_STYLE = {"marker": "x", "color": "#e31a1c", "linestyle": "none"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plain(text: str) -> str:
    """``text`` for a matplotlib label as it is written: ``$`` escaped (no mathtext), no TeX."""
    return str(text).replace("$", r"\$")


# ---------------------------------------------------------------------------------------------- names


def symbol(name: str) -> str:
    """An axis or coordinate in mathtext: chi -> $\\chi$, theta1 -> $\\theta_1$, knee -> $\\theta_2-\\theta_1$,
    knee.chi -> $\\chi_{knee}$, m2 -> $m_2$; a solver option as plain text."""
    if name in GREEK:
        return f"${GREEK[name]}$"
    if name == "knee":
        return r"$\theta_2-\theta_1$"
    if name == "knee_rate":
        return r"$\omega_2-\omega_1$"
    m = re.fullmatch(r"(theta|omega|phi)(\d+)(_rate)?", name)
    if m:
        base = {"theta": r"\theta", "omega": r"\omega", "phi": r"\varphi"}[m.group(1)]
        return f"$\\dot{base}_{{{m.group(2)}}}$" if m.group(3) else f"${base}_{{{m.group(2)}}}$"
    stopper, dot, role = name.rpartition(".")
    if dot and re.fullmatch(r"[A-Za-z0-9_]+", stopper) and role in (*GREEK, "k", "c", "r", "angle"):
        sub = r"\mathrm{" + stopper.replace("_", r"\_") + "}"
        inner = GREEK.get(role, r"\alpha" if role == "angle" else role)
        return f"${inner}_{{{sub}}}$"
    m = re.fullmatch(r"([mldJ])(\d+)", name)
    if m:
        return f"${m.group(1)}_{{{m.group(2)}}}$"
    if name in ("k", "c", "r", "g"):
        return f"${name}$"
    return plain(name)


def unit(name: str) -> str | None:
    """An axis' unit: by its name, a chain's theta_i / omega_i / phi_i, a stopper parameter by its role."""
    if name in UNITS:
        return UNITS[name]
    if name.endswith("_rate"):
        return "rad/s"
    role = name.rpartition(".")[2]
    if role in UNITS:
        return UNITS[role]
    return UNITS.get(name.rstrip("0123456789"))


def label(name: str) -> str:
    u = unit(name)
    return f"{symbol(name)} [{u}]" if u and u != "1" else symbol(name)


def column(table, name: str) -> np.ndarray:
    """The values of axis ``name`` for every row (start coordinates, p_<parameter> or opt_<option>; a joint
    angle phi_i (knee: phi2) as theta_i - theta_(i-1) of the start). The swept value as it ran where the row
    has it (``axes``)."""
    cols = table.column_names
    if "axes" in cols:
        axes = table.column("axes").to_pylist()
        found = [next((a["value"] for a in (ax or []) if a["name"] == name), None) for ax in axes]
        if found and all(v is not None for v in found):
            return np.asarray(found, dtype=float)
    if name == "knee" or (name.startswith("phi") and name[3:].isdigit()):
        i = 2 if name == "knee" else int(name[3:])
        return np.asarray(table.column(f"theta{i}_0").to_numpy() - table.column(f"theta{i - 1}_0").to_numpy())
    for c in (f"{name}_0", f"p_{name}", f"opt_{name}", name):
        if c in cols:
            return np.asarray(table.column(c).to_numpy(zero_copy_only=False), dtype=float)
    raise KeyError(f"axis {name!r}: no column for it in the dataset (columns: {', '.join(cols)})")


def _values(table, name: str, default=None) -> list:
    return table.column(name).to_pylist() if name in table.column_names else [default] * len(table)


def kinds(table) -> list[str]:
    """Each row's attractor label (period-k with its k), ``failed`` for a failed run, ``none`` when unrecorded."""
    out = []
    for kind, period, verdict in zip(_values(table, "attractor"), _values(table, "period"),
                                     _values(table, "verdict")):
        if verdict in FAILED:
            out.append("failed")
        elif kind == "period" and period:
            out.append(f"period-{period}")
        else:
            out.append(kind or "none")
    return out


def kind_colour(label_: str) -> str:
    if label_.startswith("period-"):
        import matplotlib

        k = int(label_.split("-")[1])
        return matplotlib.colors.to_hex(matplotlib.colormaps["Blues"](0.95 - 0.6 * min(k - 1, 8) / 8))
    return KIND_COLOURS.get(label_, "#e31a1c")


def _kind_key(label_: str) -> tuple:
    stem = "period" if label_.startswith("period-") else label_
    k = int(label_.split("-")[1]) if stem == "period" else 0
    return (KIND_ORDER.index(stem) if stem in KIND_ORDER else len(KIND_ORDER), k)


# ---------------------------------------------------------------------------------------------- caption


def _g(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else plain(v)


def caption(info: dict, table, swept: tuple[str, ...]) -> list[str]:
    """The caption's lines: the scene and mode, the fixed parameters, the horizon and window, the start, the runs."""
    parts = [f"scene {plain(Path(str(info.get('scene', '?'))).name)}, {plain(info.get('mode', 'compliant'))} mode"]
    fixed = {k: v for k, v in (info.get("settings") or {}).items() if k not in swept}
    parts.append("fixed: " + (", ".join(f"{symbol(k)} = {_g(v)}" + (f" {unit(k)}" if unit(k) not in (None, "1")
                                                                      else "") for k, v in sorted(fixed.items()))
                              or "the scene's nominal parameters"))
    t_end = info.get("t_end")
    transient = (info.get("analysis") or {}).get("transient", 0.5)
    if isinstance(t_end, (int, float)):
        parts.append(f"horizon $t_\\mathrm{{end}}$ = {t_end:g} s, section over $t \\geq$ {transient * t_end:g} s "
                     "(upward zero crossings of $H$)")
    x0 = info.get("x0")
    if isinstance(x0, list) and x0:
        n = len(x0) // 2
        names = [f"theta{i + 1}" for i in range(n)] + [f"omega{i + 1}" for i in range(n)]
        joints = {"theta2" if a == "knee" else f"theta{a[3:]}" for a in swept if a == "knee" or a.startswith("phi")}
        shown = [f"{symbol(nm)} = {_g(v)}" for nm, v in zip(names, x0) if nm not in swept and nm not in joints]
        parts.append("start " + ", ".join(shown) + " (rad, rad/s)" if shown else "start swept")
    refined = sum(1 for r in _values(table, "refine_round", 0) if r)
    failed = sum(1 for v in _values(table, "verdict") if v in FAILED)
    runs = f"{len(table)} runs" + (f" ({refined} by refinement, ticked along the top)" if refined else "") + \
        f", {failed} failed"
    if info.get("stride", 1) and info.get("stride", 1) > 1:
        runs += f"; --stride {info['stride']}: every {info['stride']}-th point of the plan"
    if info.get("quick"):
        runs += "; --quick (short horizon, few points)"
    cont = info.get("continuation")
    if isinstance(cont, dict) and cont.get("axis"):
        way = {"up": "increasing", "down": "decreasing", "both": "up, then back down"}.get(cont.get("direction"), "")
        runs += f"; continuation in {symbol(str(cont['axis']))} ({way}): each run from the previous run's end state"
    parts.append(runs)
    lines, line = [], ""
    for part in parts:
        if line and len(line) + len(part) > 120:
            lines.append(line + ";")
            line = part
        else:
            line = f"{line}; {part}" if line else part
    return lines + [line]


def _caption_axes(fig, ax, lines: list[str]) -> None:
    ax.axis("off")
    ax.text(0.0, 1.0, "\n".join(lines), transform=ax.transAxes, va="top", ha="left", fontsize=8)


def _empty(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="#555555",
            wrap=True)


def _why_empty(info: dict, what: str) -> str:
    t_end = info.get("t_end")
    transient = (info.get("analysis") or {}).get("transient", 0.5)
    if not isinstance(t_end, (int, float)):
        return f"no {what}"
    text = f"no {what}:\nno complete cycle in the window {transient * t_end:g} .. {t_end:g} s"
    return text + ("\n(--quick: horizon too short for cycles)" if info.get("quick") else
                   "\n(a longer horizon, or a shorter analysis.transient)")


# ---------------------------------------------------------------------------------------------- saving


def save(fig, stem: Path, title: str) -> list[Path]:
    """The figure as ``stem``.png, .svg and .pdf, atomically and deterministically; WriteError naming the file."""
    import matplotlib

    plt = _plt()
    out = []
    meta = {"png": {"Title": title, "Software": CREATOR}, "svg": {"Title": title, "Creator": CREATOR, "Date": None},
            "pdf": {"Title": title, "Creator": CREATOR, "Producer": None, "CreationDate": None}}
    try:
        stem.parent.mkdir(parents=True, exist_ok=True)
        with matplotlib.rc_context(RC):
            for fmt in FORMATS:
                path = stem.with_suffix(f".{fmt}")
                try:
                    atomic_write(path, lambda fh, fmt=fmt: fig.savefig(fh, format=fmt, dpi=150, metadata=meta[fmt]))
                except OSError as exc:
                    raise dataset.WriteError(f"{path}: could not be written ({why(exc)})") from None
                out.append(path)
    except OSError as exc:
        raise dataset.WriteError(f"{stem.parent}: could not be made ({why(exc)})") from None
    finally:
        plt.close(fig)
    return out


# ---------------------------------------------------------------------------------------------- bifurcation


#: continuation branches: the way up solid, the way back down dashed (a hysteresis loop shows as two lines)
BRANCH_STYLE = {"": {"color": "k", "ls": "-"}, "up": {"color": "k", "ls": "-"},
                "down": {"color": "tab:purple", "ls": "--"}}
BRANCH_NAMES = {"up": "continued up", "down": "continued down"}


def _branches(table, order: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """(branch, legend label, runs in axis order) per continuation branch; one unnamed group without a
    continuation. A line per branch joins its runs along the axis (the order they ran in, up or back down)."""
    names = [b or "" for b in _values(table, "branch", "")]
    found = [b for b in ("up", "down") if b in names]
    if not found:
        return [("", "", order)]
    return [(b, BRANCH_NAMES[b] if len(found) > 1 else "", np.array([i for i in order if names[i] == b], dtype=int))
            for b in found]


def _mark_failed(ax, x: np.ndarray, bad: np.ndarray) -> None:
    if bad.any():
        ax.plot(x[bad], np.full(bad.sum(), 0.03), transform=ax.get_xaxis_transform(), ms=6, mew=1.2,
                label=f"failed run ({bad.sum()})", clip_on=False, **FAILED_STYLE)


def bifurcation_figure(table, info: dict, axis: str = "chi"):
    """The bifurcation figure (module docstring) as a matplotlib Figure."""
    from selfimpact.analysis.attractor import coordinate

    plt = _plt()
    x = column(table, axis)
    order = np.argsort(x, kind="stable")
    coord = info.get("section") or "theta1"
    labels = kinds(table)
    bad = np.array([k == "failed" for k in labels], dtype=bool)
    fig = plt.figure(figsize=(8, 8.6), layout="constrained")
    gs = fig.add_gridspec(4, 1, height_ratios=[3.2, 2.2, 1.8, 0.55])
    ax1 = fig.add_subplot(gs[0])
    ax2 = fig.add_subplot(gs[1], sharex=ax1)
    ax3 = fig.add_subplot(gs[2], sharex=ax1)
    sections = _values(table, "section")
    points: dict[str, tuple[list, list, int]] = {}
    for i in order:
        pts = sections[i]
        if not pts or bad[i]:
            continue
        y = coordinate(np.asarray(pts, dtype=float), coord)
        xs_, ys_, n = points.get(labels[i], ([], [], 0))
        points[labels[i]] = (xs_ + [x[i]] * len(y), ys_ + y.tolist(), n + 1)
    for lab in sorted(points, key=_kind_key):
        xs_, ys_, n = points[lab]
        ax1.scatter(xs_, ys_, s=4, lw=0, color=kind_colour(lab), label=f"{lab} ({n} runs)")
    ax1.set_ylabel(f"{symbol(coord)} at $H = 0$, $\\dot H > 0$" + (f" [{unit(coord)}]" if unit(coord) else ""))
    if points:
        ax1.legend(loc="best", fontsize=7, markerscale=3, title="attractor", title_fontsize=7).set_zorder(5)
    else:
        _empty(ax1, _why_empty(info, "section points"))
    refined = np.array([bool(r) for r in _values(table, "refine_round", 0)], dtype=bool)
    if refined.any():
        ax1.plot(x[refined], np.full(refined.sum(), 1.0), "|", color="#555555", ms=5,
                 transform=ax1.get_xaxis_transform(), clip_on=False, label="_refined")
    per_cycle, t_sec = _values(table, "impacts_per_cycle"), _values(table, "section_t")
    median = np.array([np.nan if v is None else v for v in _values(table, "impacts_per_cycle_window")], dtype=float)
    xs, ys = [], []
    for i in range(len(table)):
        counts, crossings = per_cycle[i] or [], t_sec[i] or []
        window = counts[len(counts) - (len(crossings) - 1):] if len(crossings) > 1 else []
        xs += [x[i]] * len(window)
        ys += list(window)
    branches = _branches(table, order)
    if ys:
        ax2.scatter(xs, ys, s=5, alpha=0.4, lw=0, color="tab:blue", label="one cycle")
        for b, name, idx in branches:
            ok = idx[np.isfinite(median[idx])]
            ax2.plot(x[ok], median[ok], lw=0.8, label="median per run" + (f", {name}" if name else ""),
                     **BRANCH_STYLE[b])
        ax2.legend(loc="best", fontsize=7)
    else:
        _empty(ax2, _why_empty(info, "cycles"))
    ax2.set_ylabel("impacts per cycle")
    energy = np.array([np.nan if v is None else v for v in _values(table, "energy_final")], dtype=float)
    good = order[np.isfinite(energy[order]) & ~bad[order]]
    t_end = info.get("t_end")
    horizon = f"$t_\\mathrm{{end}}$ = {t_end:g} s" if isinstance(t_end, (int, float)) else "$t_\\mathrm{end}$"
    if len(good):
        for b, name, idx in branches:
            ok = idx[np.isfinite(energy[idx]) & ~bad[idx]]
            ax3.plot(x[ok], energy[ok], marker=".", ms=3, lw=0.6, label=name or "_energy",
                     **{**BRANCH_STYLE[b], "color": "tab:purple" if b == "down" else "tab:red"})
        if any(name for _, name, _ in branches):
            ax3.legend(loc="best", fontsize=7)
    else:
        _empty(ax3, "no run reached its end")
    ax3.set_ylabel(f"$E$ at {horizon} [J]")
    ax3.set_xlabel(label(axis))
    for ax in (ax1, ax2, ax3):
        _mark_failed(ax, x, bad)
    if bad.any():
        ax3.legend(loc="best", fontsize=7)
    for ax in (ax1, ax2):
        ax.tick_params(labelbottom=False)
    name = plain(info.get("name", "sweep"))
    fig.suptitle(f"{name}: Poincaré section, impacts per cycle and energy against {symbol(axis)}", fontsize=11)
    _caption_axes(fig, fig.add_subplot(gs[3]), caption(info, table, (axis,)))
    return fig


def bifurcation(table, out: Path, axis: str = "chi", info: dict | None = None) -> list[Path]:
    info = info or {}
    return save(bifurcation_figure(table, info, axis), out.with_suffix(""), f"{info.get('name', 'sweep')} bifurcation")


# ---------------------------------------------------------------------------------------------- start map


def _raster(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """(ua, ub, cell -> row index) over the grid of the values present, each cell its nearest row in index units,
    and whether every cell has a row of its own."""
    ua, ub = np.unique(a), np.unique(b)
    ia, ib = np.searchsorted(ua, a), np.searchsorted(ub, b)
    cell = np.full((len(ub), len(ua)), -1, dtype=int)
    cell[ib, ia] = np.arange(len(a))
    full = bool((cell >= 0).all())
    if not full:
        jj, ii = np.nonzero(cell < 0)
        for j, i in zip(jj, ii):
            cell[j, i] = int(np.argmin((ia - i) ** 2 + (ib - j) ** 2))
    return ua, ub, cell, full


def _extent(ax, ua: np.ndarray, ub: np.ndarray) -> None:
    """An empty panel spans the grid of starts, as the images beside it."""
    def edges(u):
        half = (u[1] - u[0]) / 2 if len(u) > 1 else 0.5
        return u[0] - half, u[-1] + (u[-1] - u[-2]) / 2 if len(u) > 1 else u[0] + half

    ax.set_xlim(*edges(ua))
    ax.set_ylim(*edges(ub))


def start_map_figure(table, info: dict, axes: tuple[str, str]):
    """The start map (module docstring) as a matplotlib Figure."""
    import matplotlib
    from matplotlib.patches import Patch

    plt = _plt()
    a, b = column(table, axes[0]), column(table, axes[1])
    labels = kinds(table)
    bad = np.array([k == "failed" for k in labels], dtype=bool)
    ua, ub, cell, full = _raster(a, b)
    fig = plt.figure(figsize=(15, 5.6), layout="constrained")
    gs = fig.add_gridspec(2, 3, height_ratios=[5, 0.6])
    panels = [fig.add_subplot(gs[0, i]) for i in range(3)]
    # the attractor: one colour per label present
    present = sorted(set(labels), key=_kind_key)
    colours = [kind_colour(k) for k in present]
    code = np.array([present.index(k) for k in labels])
    cmap = matplotlib.colors.ListedColormap(colours)
    norm = matplotlib.colors.BoundaryNorm(np.arange(len(present) + 1) - 0.5, len(present))
    panels[0].pcolormesh(ua, ub, code[cell], shading="nearest", cmap=cmap, norm=norm)
    counts = {k: labels.count(k) for k in present}
    panels[0].legend([Patch(color=c) for c in colours], [f"{k} ({counts[k]})" for k in present], fontsize=7,
                     loc="upper left", bbox_to_anchor=(1.01, 1.0), title="attractor", title_fontsize=7)
    # impacts per cycle: integer levels, one colour each
    ipc = np.array([np.nan if v is None else v for v in _values(table, "impacts_per_cycle_window")], dtype=float)
    finite = np.isfinite(ipc)
    if finite.any():
        lo, hi = math.floor(np.nanmin(ipc)), math.ceil(np.nanmax(ipc))
        edges = np.arange(lo, hi + 2) - 0.5
        n = len(edges) - 1
        cm = matplotlib.colormaps["viridis"].resampled(max(n, 1))
        im = panels[1].pcolormesh(ua, ub, ipc[cell], shading="nearest", cmap=cm,
                                  norm=matplotlib.colors.BoundaryNorm(edges, max(n, 1)))
        step = max(1, n // 10)
        fig.colorbar(im, ax=panels[1], ticks=np.arange(lo, hi + 1, step), label="median impacts per cycle")
    else:
        _empty(panels[1], _why_empty(info, "cycles"))
        _extent(panels[1], ua, ub)
    energy = np.array([np.nan if v is None else v for v in _values(table, "energy_final")], dtype=float)
    t_end = info.get("t_end")
    horizon = f"$t_\\mathrm{{end}}$ = {t_end:g} s" if isinstance(t_end, (int, float)) else "$t_\\mathrm{end}$"
    if np.isfinite(energy).any():
        im = panels[2].pcolormesh(ua, ub, energy[cell], shading="nearest", cmap="magma")
        fig.colorbar(im, ax=panels[2], label=f"$E$ at {horizon} [J]")
    else:
        _empty(panels[2], "no run reached its end")
        _extent(panels[2], ua, ub)
    for ax, what in zip(panels, ("attractor", "impacts per cycle in the window", f"energy at {horizon}")):
        ax.set_xlabel(label(axes[0]))
        ax.set_ylabel(label(axes[1]))
        ax.text(0.02, 0.98, what, transform=ax.transAxes, va="top", ha="left", fontsize=8,
                bbox={"boxstyle": "round", "fc": "white", "ec": "none", "alpha": 0.8})
        if bad.any():
            ax.plot(a[bad], b[bad], ms=5, mew=1.2, label=f"failed run ({bad.sum()})", **FAILED_STYLE)
    if bad.any():
        panels[2].legend(loc="lower right", fontsize=7)
    lines = caption(info, table, axes)
    if not full:
        lines[-1] += f"; drawn over the {len(ua)} x {len(ub)} grid of starts present, each cell its nearest run"
    name = plain(info.get("name", "sweep"))
    fig.suptitle(f"{name}: attractor, impacts per cycle and energy over the start ({symbol(axes[0])}, "
                 f"{symbol(axes[1])})", fontsize=11)
    _caption_axes(fig, fig.add_subplot(gs[1, :]), lines)
    return fig


def start_map(table, out: Path, axes: tuple[str, str], info: dict | None = None) -> list[Path]:
    info = info or {}
    return save(start_map_figure(table, info, axes), out.with_suffix(""), f"{info.get('name', 'sweep')} start map")


# ---------------------------------------------------------------------------------------------- drawing


def draw(folder: str | Path, kinds_: tuple[str, ...] = ()) -> list[Path]:
    """The figures a dataset supports (or those named in ``kinds_``), into ``folder/figures/``: each as .png,
    .svg and .pdf."""
    folder = Path(folder)
    info = dataset.read_meta(folder)
    axes, wanted, name = info.get("axes", []), info.get("figures") or [], info.get("name", folder.name)
    for key, value, ok in (("axes", axes, isinstance(axes, list) and all(isinstance(a, str) for a in axes)),
                           ("figures", wanted, isinstance(wanted, list) and all(isinstance(a, str) for a in wanted)),
                           ("name", name, isinstance(name, str))):
        if not ok:
            raise dataset.DatasetError(f"{folder / 'sweep.json'}: {key} = {str(value)[:80]!r}; allowed what a sweep "
                                       "writes there (axes and figures: lists of names; name: a string)")
    table = dataset.read_runs(folder)
    figures = folder / "figures"
    if os.path.lexists(figures) and (figures.is_symlink() or not figures.is_dir()):
        raise dataset.DatasetError(f"{figures}: not a folder; allowed the dataset's own figures/ folder (move it away)")
    starts = [n for n in axes if is_start(n)]
    params = [n for n in axes if not is_start(n)]
    kinds_ = kinds_ or tuple(wanted)
    if not kinds_:
        kinds_ = (("bifurcation",) if params else ()) + (("start_map",) if len(starts) >= 2 else ())
    out = []
    info = {**info, "name": name}
    try:
        if "bifurcation" in kinds_ and params:
            axis = "chi" if "chi" in params else params[0]
            out += bifurcation(table, figures / "bifurcation.png", axis, info)
        if "start_map" in kinds_ and len(starts) >= 2:
            out += start_map(table, figures / "start_map.png", (starts[0], starts[1]), info)
    except KeyError as exc:   # an axis of sweep.json with no column in runs/
        raise dataset.DatasetError(f"{folder / 'sweep.json'}: {exc.args[0]}; allowed the axes the sweep ran") from None
    return out
