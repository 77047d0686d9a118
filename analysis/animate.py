"""An animation of a run: the links with every stopper, beside the energy with a time cursor.

Left: the hip at the origin, link i from joint i to joint i + 1 = joint i + l_i (sin theta_i, -cos theta_i)
(the paper's two links: the upper to the knee, the lower to the foot); each stopper is drawn at its joint
along the limiting direction of its link, theta_parent + angle (theta_parent = 0 for the hip; the paper's
knee closes when theta2 - theta1 reaches phi_s), on the side it closes from, red while it is in contact.
Right: the run's energy E(t) [J] with a cursor at the frame's time. Frames are at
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
        The run; its link lengths l1 .. lN [m] and stopper angles [rad] are read from ``run.params.values``,
        its links and stoppers from ``run.links`` and ``run.contact_specs``.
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
    n = len(run.links)
    lengths = [values[f"l{i + 1}"] for i in range(n)]
    stoppers = [(int(s.get("joint", 1)), s.get("side", "upper"),
                 values.get(s.get("parameters", {}).get("angle", "phi_s"), 0.0)) for s in run.contact_specs]
    t, x = run.trajectory.t, run.trajectory.x
    times = frame_times(float(t[0]), float(t[-1]), fps, speed)
    states = np.column_stack([np.interp(times, t, x[:, i]) for i in range(2 * n)])

    fig, (ax, ae) = plt.subplots(1, 2, figsize=size, dpi=dpi, gridspec_kw={"width_ratios": [1, 1.3]})
    reach = 1.1 * sum(lengths)
    ax.set(xlim=(-reach, reach), ylim=(-reach, reach), aspect="equal", xlabel="x [m]", ylabel="y [m]")
    ax.plot([0], [0], "ks", ms=6)
    links = [ax.plot([], [], "-o", color=f"C{i % 10}", lw=3, ms=4)[0] for i in range(n)]
    marks = [ax.plot([], [], "-", color="0.3", lw=5, solid_capstyle="butt")[0] for _ in stoppers]
    label = ax.set_title("")
    energy = run.series.get("energy")
    if energy is not None:
        ae.plot(t, energy, lw=0.8)
    ae.set(xlabel="t [s]", ylabel="energy [J]", title="E = T + V (+ stoppers)")
    cursor = ae.axvline(times[0], color="C3", lw=1)
    fig.tight_layout()

    def unit(angle: float) -> np.ndarray:
        return np.array([math.sin(angle), -math.cos(angle)])

    def draw(i):
        th = states[i, :n]
        joints = [np.zeros(2)]
        for j in range(n):
            joints.append(joints[-1] + lengths[j] * unit(th[j]))
            links[j].set_data([joints[j][0], joints[j + 1][0]], [joints[j][1], joints[j + 1][1]])
        for mark, (j, side, angle) in zip(marks, stoppers, strict=True):
            parent = th[j - 1] if j > 0 else 0.0
            limit = parent + angle       # the link's direction when the joint meets this stopper
            beyond = limit + (0.3 if side == "upper" else -0.3)
            arm = 0.35 * lengths[j]
            edge, stop = joints[j] + arm * unit(limit), joints[j] + arm * unit(beyond)
            mark.set_data([edge[0], stop[0]], [edge[1], stop[1]])
            phi = th[j] - parent
            gap = phi - angle if side == "upper" else angle - phi
            mark.set_color("C3" if gap >= 0 else "0.3")
        label.set_text(f"t = {times[i]:.3f} s")
        cursor.set_xdata([times[i], times[i]])
        return (*links, *marks, label, cursor)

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
