"""Figures from a sweep dataset (matplotlib, Agg): a bifurcation diagram and a map over two start coordinates.

- ``bifurcation``: against a parameter axis (chi by default): every complete cycle's impact count (one dot
  per cycle and run, so a period-n motion shows as n levels) with the median per run, and the energy at
  the end [J]; runs that failed are marked on the axis.
- ``start_map``: over two start coordinates: the energy at the end [J] and the median impacts per cycle,
  as a mesh for a full grid, else as a scatter.

Text from the spec (its name) is shown as written: a ``$`` is escaped, so matplotlib never reads it as mathtext.
Each figure is written atomically (``atomic.atomic_write``); a write that fails raises ``dataset.WriteError``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from . import dataset
from .atomic import atomic_write, why
from .spec import is_start

UNITS = {"theta1": "rad", "theta2": "rad", "knee": "rad", "omega1": "rad/s", "omega2": "rad/s", "k": "N m/rad",
         "c": "N m s/rad", "r": "1/rad", "chi": "-", "xi": "-", "angle": "rad"}


def _unit(name: str) -> str | None:
    """An axis' unit: the table's, a chain's theta_i / omega_i / phi_i, or a stopper parameter's by its role."""
    if name in UNITS:
        return UNITS[name]
    role = name.rpartition(".")[2]
    if role in UNITS:
        return UNITS[role]
    stem = name.rstrip("0123456789")
    return {"theta": "rad", "phi": "rad", "omega": "rad/s"}.get(stem)


def column(table, name: str) -> np.ndarray:
    """The values of axis ``name`` for every row (start coordinates, p_<parameter> or opt_<option>; a joint
    angle phi_i (knee: phi2) as theta_i - theta_(i-1) of the start)."""
    cols = table.column_names
    if name == "knee" or (name.startswith("phi") and name[3:].isdigit()):
        i = 2 if name == "knee" else int(name[3:])
        return np.asarray(table.column(f"theta{i}_0").to_numpy() - table.column(f"theta{i - 1}_0").to_numpy())
    for c in (f"{name}_0", f"p_{name}", f"opt_{name}", name):
        if c in cols:
            return np.asarray(table.column(c).to_numpy(zero_copy_only=False), dtype=float)
    raise KeyError(f"axis {name!r}: no column for it in the dataset (columns: {', '.join(cols)})")


def _label(name: str) -> str:
    u = _unit(name)
    return plain(f"{name} [{u}]" if u and u != "-" else name)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plain(text: str) -> str:
    """``text`` for a matplotlib title as it is written: ``$`` escaped (no mathtext), no TeX."""
    return text.replace("$", r"\$")


def _save(fig, out: Path) -> Path:
    """The figure into ``out`` (a PNG), atomically; WriteError naming the file when it cannot be written."""
    plt = _plt()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(out, lambda fh: fig.savefig(fh, dpi=120, format="png"))
    except OSError as exc:
        raise dataset.WriteError(f"{out}: could not be written ({why(exc)})") from None
    finally:
        plt.close(fig)
    return out


def bifurcation(table, out: Path, axis: str = "chi", title: str = "") -> Path:
    plt = _plt()
    x = column(table, axis)
    order = np.argsort(x)
    per_cycle = table.column("impacts_per_cycle").to_pylist()
    verdict = np.array(table.column("verdict").to_pylist())
    energy = table.column("energy_final").to_numpy(zero_copy_only=False)
    median = table.column("impacts_per_cycle_median").to_numpy(zero_copy_only=False)
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6.5))
    xs = np.concatenate([np.full(len(c or []), x[i]) for i, c in enumerate(per_cycle)] or [np.array([])])
    ys = np.concatenate([np.asarray(c or [], dtype=float) for c in per_cycle] or [np.array([])])
    ax1.scatter(xs, ys, s=6, alpha=0.35, color="tab:blue", lw=0, label="one cycle")
    ax1.plot(x[order], median[order], color="k", lw=0.8, label="median per run")
    ax1.set_ylabel("impacts per cycle")
    ax1.legend(loc="upper left", fontsize=8)
    ax2.plot(x[order], energy[order], ".-", ms=3, lw=0.6, color="tab:red")
    bad = np.isin(verdict, ("error", "fail"))
    if bad.any():
        for ax in (ax1, ax2):
            ax.plot(x[bad], np.full(bad.sum(), ax.get_ylim()[0]), "x", color="m", label="failed run")
        ax2.legend(loc="best", fontsize=8)
    ax2.set_ylabel("energy at the end [J]")
    ax2.set_xlabel(_label(axis))
    ax1.set_title(plain(title) if title else f"impacts per cycle and final energy against {axis}")
    fig.tight_layout()
    return _save(fig, out)


def start_map(table, out: Path, axes: tuple[str, str], title: str = "") -> Path:
    plt = _plt()
    a, b = column(table, axes[0]), column(table, axes[1])
    energy = table.column("energy_final").to_numpy(zero_copy_only=False)
    median = table.column("impacts_per_cycle_median").to_numpy(zero_copy_only=False)
    ua, ub = np.unique(a), np.unique(b)
    grid = len(ua) * len(ub) == len(a) and len(ua) > 1 and len(ub) > 1
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.6))
    for ax, values, name in ((axs[0], energy, "energy at the end [J]"), (axs[1], median, "median impacts per cycle")):
        if grid:
            z = np.full((len(ub), len(ua)), np.nan)
            z[np.searchsorted(ub, b), np.searchsorted(ua, a)] = values
            im = ax.pcolormesh(ua, ub, z, shading="nearest", cmap="viridis")
        else:
            im = ax.scatter(a, b, c=values, s=18, cmap="viridis")
        fig.colorbar(im, ax=ax, label=name)
        ax.set_xlabel(_label(axes[0]))
        ax.set_ylabel(_label(axes[1]))
        ax.set_title(name)
    if title:
        fig.suptitle(plain(title))
    fig.tight_layout()
    return _save(fig, out)


def draw(folder: str | Path, kinds: tuple[str, ...] = ()) -> list[Path]:
    """The figures a dataset supports (or those named in ``kinds``), into ``folder/figures/``."""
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
    kinds = kinds or tuple(wanted)
    if not kinds:
        kinds = (("bifurcation",) if params else ()) + (("start_map",) if len(starts) >= 2 else ())
    out = []
    plt = _plt()
    try:
        with plt.rc_context({"text.usetex": False}):   # a user's matplotlibrc may ask for TeX: titles stay text
            if "bifurcation" in kinds and params:
                axis = "chi" if "chi" in params else params[0]
                out.append(bifurcation(table, figures / "bifurcation.png", axis, f"{name}: {len(table)} runs"))
            if "start_map" in kinds and len(starts) >= 2:
                out.append(start_map(table, figures / "start_map.png", (starts[0], starts[1]),
                                     f"{name}: {len(table)} runs"))
    except KeyError as exc:   # an axis of sweep.json with no column in runs/
        raise dataset.DatasetError(f"{folder / 'sweep.json'}: {exc.args[0]}; allowed the axes the sweep ran") from None
    return out
