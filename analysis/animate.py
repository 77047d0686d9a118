"""An animation of a run: the two links with the knee's stopper, beside the energy with a time cursor.

Left: the hip at the origin, the upper link to the knee at l1 (sin theta1, -cos theta1), the lower link to
the foot at l2 (sin theta2, -cos theta2) further; the stopper is drawn at the knee along the lower link's
limiting direction theta1 + phi_s (the knee closes when theta2 - theta1 reaches phi_s), red while the knee
is in contact. Right: the run's energy E(t) [J] with a cursor at the frame's time. Frames are at
t0 + i speed / fps (states interpolated linearly between samples).

GIF is written through Pillow (which matplotlib brings); MP4 needs ffmpeg on the PATH. The file is written
to a temporary name and moved into place when complete; an existing file is kept unless ``force``.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .export import ExportError, check_path, place

SUFFIXES = (".gif", ".mp4")


def check_animation(path: str | Path, force: bool = False, name: str = "output") -> Path:
    """Validate an animation path before anything runs: suffix ``.gif`` or ``.mp4``, a writable folder, no
    existing file without ``force``, and ffmpeg on the PATH for ``.mp4`` (ExportError saying so)."""
    path = check_path(path, SUFFIXES, force, name)
    if path.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise ExportError(f"{name} {str(path)!r}: MP4 needs ffmpeg, which is not on the PATH (install it, e.g. "
                          "apt-get install ffmpeg), or write a GIF instead (FILE.gif, through Pillow)")
    return path


def frame_times(t0: float, t1: float, fps: float, speed: float) -> np.ndarray:
    """Frame times [s]: t0 + i speed / fps up to t1 (so a run of D s gives floor(D fps / speed) + 1 frames)."""
    n = int(math.floor((t1 - t0) * fps / speed + 1e-9)) + 1
    return t0 + np.arange(n) * speed / fps


def animate(run, path: str | Path, *, fps: float = 25.0, speed: float = 1.0, size: tuple[float, float] = (8.0, 4.0),
            dpi: int = 80, force: bool = False) -> Path:
    """Write an animation of ``run`` to ``path`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    run : selfimpact.runtime.Run
        The run; its lengths l1, l2 [m] and stopper angle phi_s [rad] are read from ``run.params.values``.
    path : str or Path
        ``FILE.gif`` (Pillow) or ``FILE.mp4`` (ffmpeg).
    fps : float
        Frames per second of the file.
    speed : float
        Simulated seconds per second of animation (0.25: four times slower than real time).
    size : tuple of float
        Figure size [inch]; the frames are ``size * dpi`` pixels.
    dpi : int
        Pixels per inch.
    force : bool
        Replace an existing file.

    Returns
    -------
    Path

    Raises
    ------
    ExportError
        See ``check_animation``.
    """
    path = check_animation(path, force)
    if not (fps > 0 and speed > 0):
        raise ExportError(f"animation fps = {fps!r}, speed = {speed!r}: allowed positive numbers")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    values = run.params.values
    l1, l2, phi = values["l1"], values["l2"], values.get("phi_s", 0.0)
    t, x = run.trajectory.t, run.trajectory.x
    times = frame_times(float(t[0]), float(t[-1]), fps, speed)
    states = np.column_stack([np.interp(times, t, x[:, i]) for i in range(4)])
    gap = states[:, 1] - states[:, 0] - phi

    fig, (ax, ae) = plt.subplots(1, 2, figsize=size, dpi=dpi, gridspec_kw={"width_ratios": [1, 1.3]})
    reach = 1.1 * (l1 + l2)
    ax.set(xlim=(-reach, reach), ylim=(-reach, reach), aspect="equal", xlabel="x [m]", ylabel="y [m]")
    ax.plot([0], [0], "ks", ms=6)
    (upper,) = ax.plot([], [], "-o", color="C0", lw=3, ms=4)
    (lower,) = ax.plot([], [], "-o", color="C1", lw=3, ms=4)
    (stopper,) = ax.plot([], [], "-", color="0.3", lw=5, solid_capstyle="butt")
    label = ax.set_title("")
    energy = run.series.get("energy")
    if energy is not None:
        ae.plot(t, energy, lw=0.8)
    ae.set(xlabel="t [s]", ylabel="energy [J]", title="E = T + V (+ stopper)")
    cursor = ae.axvline(times[0], color="C3", lw=1)
    fig.tight_layout()
    arm = 0.35 * l2

    def draw(i):
        th1, th2 = states[i, 0], states[i, 1]
        knee = np.array([l1 * math.sin(th1), -l1 * math.cos(th1)])
        foot = knee + [l2 * math.sin(th2), -l2 * math.cos(th2)]
        upper.set_data([0, knee[0]], [0, knee[1]])
        lower.set_data([knee[0], foot[0]], [knee[1], foot[1]])
        limit = th1 + phi        # the lower link's direction when the knee meets its stopper
        # the stopper sits on the closing side of the lower link's limit, offset by a small angle
        side = th1 + phi + 0.3
        stop = knee + arm * np.array([math.sin(side), -math.cos(side)])
        edge = knee + arm * np.array([math.sin(limit), -math.cos(limit)])
        stopper.set_data([edge[0], stop[0]], [edge[1], stop[1]])
        stopper.set_color("C3" if gap[i] >= 0 else "0.3")
        label.set_text(f"t = {times[i]:.3f} s")
        cursor.set_xdata([times[i], times[i]])
        return upper, lower, stopper, label, cursor

    anim = animation.FuncAnimation(fig, draw, frames=len(times), blit=False)
    if path.suffix.lower() == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        writer = animation.FFMpegWriter(fps=fps)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.stem}-", suffix=path.suffix)
    os.close(fd)
    try:
        anim.save(tmp, writer=writer, dpi=dpi)
        place(tmp, path, force)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
