"""PNG figures of a run: time waveform, phase planes of every link's angle, energy and H against time.

matplotlib is imported here only (the Agg backend: files, no display).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from selfimpact.runtime.simulate import Run

from .cycles import Summary


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def title(run: Run) -> str:
    values = run.params.values
    chi = values.get("chi")
    bits = [f"scene {run.scene}", run.mode]
    if chi is not None:
        bits.append(f"chi = {chi:.4g}")
    if "k" in values:
        bits.append(f"k = {values['k']:.3g} N m/rad")
    chis = [f"{s['name']} {values[s['name'] + '.chi']:.3g}" for s in run.contact_specs if s["name"] + ".chi" in values]
    if chis and chi is None:
        bits.append("chi: " + ", ".join(chis))
    return ", ".join(bits)


def figure_names(stem: str) -> tuple[str, ...]:
    """The files ``figures`` writes (the last only for scenes with energy and angular momentum)."""
    return tuple(f"{stem}_{kind}.png" for kind in ("waveform", "phase", "energy_momentum"))


def figures(run: Run, folder: str | Path, stem: str = "run", summary: Summary | None = None) -> list[Path]:
    """Write the run's figures into ``folder``; return their paths. ``summary`` (``summarise_run``) adds the
    eq 22 envelope to the angular momentum."""
    plt = _pyplot()
    folder = Path(folder)
    folder.mkdir(exist_ok=True)
    t, x = run.trajectory.t, run.trajectory.x
    out = []

    n = x.shape[1] // 2
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(n):
        name = run.links[i] if i < len(run.links) else f"link {i + 1}"
        if run.two_link:
            name = ("upper", "lower")[i] + " link"
        ax.plot(t, x[:, i], label=f"theta{i + 1} ({name})", alpha=1.0 if i == 0 else 0.8)
    for im in run.impacts:
        ax.axvline(im.t, color="0.8", lw=0.5, zorder=0)
    ax.set(xlabel="t [s]", ylabel="angle [rad]", title=f"Time waveform\n{title(run)}")
    ax.legend(loc="upper right")
    out.append(_save(fig, folder / f"{stem}_waveform.png"))

    fig, axes = plt.subplots(1, n, figsize=(5 * n, 4.5), squeeze=False)
    for i, ax in enumerate(axes[0]):
        ax.plot(x[:, i], x[:, i + n], lw=0.6)
        ax.set(xlabel=f"theta{i + 1} [rad]", ylabel=f"omega{i + 1} [rad/s]", title=f"Phase plane of theta{i + 1}")
    fig.suptitle(title(run))
    out.append(_save(fig, folder / f"{stem}_phase.png"))

    if "energy" in run.series and "angular_momentum" in run.series:
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        a1.plot(t, run.series["energy"], label="E = T + V (+ stoppers)")
        a1.set(ylabel="energy [J]", title=f"Energy and angular momentum\n{title(run)}")
        a1.legend(loc="upper right")
        a2.plot(t, run.series["angular_momentum"], lw=0.7, label="H about the hip")
        if summary is not None and summary.cycles:
            env = summary.envelope
            if env.get("converged") and np.isfinite(env.get("A", np.nan)):
                tt = np.linspace(max(t[1], 1e-3), t[-1], 400)
                a2.plot(tt, env["A"] * np.exp(-(tt / env["alpha"]) ** env["beta"]), "k--", lw=0.8,
                        label=f"eq 22 envelope, R^2 = {env['R2']:.4f}")
        a2.set(xlabel="t [s]", ylabel="H [kg m^2/s]")
        a2.legend(loc="upper right")
        out.append(_save(fig, folder / f"{stem}_energy_momentum.png"))
    return out


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
