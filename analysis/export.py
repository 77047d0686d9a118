"""Export a run for other tools: CSV (samples, and the impacts beside them) and MATLAB ``.mat``.

- ``FILE.csv``: one row per sample; columns ``t``, the state ``theta1 .. thetaN, omega1 .. omegaN`` and every
  series the run carries (``energy``, ``angular_momentum``, ``contact_torque``, ``knee_angle``,
  ``penetration`` (max(gap, 0)), ``gap`` (signed), ``joint_angles``, ``impulse``; a series with one column per
  stopper or joint named by it:
  ``contact_torque_knee``, ``joint_angle_shank``), each header naming its unit (``t [s]``); numbers with 17
  significant digits, so that they read back to the same doubles.
- ``FILE_impacts.csv`` beside it: one row per impact, the fields of ``runtime.result.Impact`` with units, its
  angles as the columns ``theta1 .. thetaN``.
- ``FILE.mat`` (``scipy.io.savemat``, MATLAB 5 format): ``t`` (n x 1), ``x`` (n x 2N), one variable per
  series, ``impacts`` (a struct of column vectors, one field per ``Impact`` field), ``units`` (a struct
  naming each variable's unit) and ``scene``, ``mode``, ``parameters`` (a struct of the values used).

Every file is written to a temporary name in its folder and moved into place when complete, and an
existing file is never replaced unless ``force``. scipy is needed for ``.mat`` only (the ``test`` extra
brings it; ``pip install scipy`` otherwise).
"""

from __future__ import annotations

import csv
import io
import os
import tempfile
from pathlib import Path

import numpy as np

#: unit of every exported column or variable
UNITS = {
    "t": "s", "theta1": "rad", "theta2": "rad", "omega1": "rad/s", "omega2": "rad/s",
    "energy": "J", "angular_momentum": "kg m^2/s", "contact_torque": "N m", "knee_angle": "rad",
    "penetration": "rad", "gap": "rad", "impulse": "N m s", "joint_angles": "rad", "joint_angle": "rad",
    # impacts (runtime.result.Impact)
    "duration": "s", "v_before": "rad/s", "v_after": "rad/s", "chi": "1", "energy_lost": "J",
    "max_penetration": "rad", "momentum_change": "kg m^2/s", "sustained": "bool", "contact": "name",
    "inertia": "kg m^2",
}
#: per multi-column series, what names its columns: the stoppers, or the joints (links)
_BY_STOPPER = ("contact_torque", "penetration", "gap", "impulse")


def state_names(run) -> tuple[str, ...]:
    """theta1 .. thetaN, omega1 .. omegaN of the run's links."""
    n = run.trajectory.x.shape[1] // 2
    return tuple(f"theta{i + 1}" for i in range(n)) + tuple(f"omega{i + 1}" for i in range(n))


class ExportError(OSError):
    """An export that cannot be written (bad suffix, existing file, folder, missing scipy or ffmpeg); the
    message names the path and what to do."""


def impacts_path(path: str | Path) -> Path:
    """The impacts CSV written beside a samples CSV: ``FILE_impacts.csv`` for ``FILE.csv``."""
    path = Path(path)
    return path.with_name(f"{path.stem}_impacts.csv")


def check_path(path: str | Path, suffixes: tuple[str, ...], force: bool = False, name: str = "output") -> Path:
    """Validate an export path before anything runs.

    Parameters
    ----------
    path : str or Path
        The file to write.
    suffixes : tuple of str
        Allowed suffixes (``(".csv",)``).
    force : bool
        Whether an existing file may be replaced.
    name : str
        How the path is named in messages (``--csv``).

    Returns
    -------
    Path

    Raises
    ------
    ExportError
        A wrong suffix, a missing or read-only folder, or an existing file without ``force``.
    """
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise ExportError(f"{name} {str(path)!r}: allowed a file name ending in {' or '.join(suffixes)}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ExportError(f"{name} {str(path)!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise ExportError(f"{name} {str(path)!r}: folder {str(folder)!r} is not writable")
    targets = [path, impacts_path(path)] if path.suffix.lower() == ".csv" else [path]
    for existing in targets:
        if existing.exists() and not existing.is_file():
            raise ExportError(f"{name} {str(path)!r}: {str(existing)!r} exists and is not a file (a folder?); "
                              "--force replaces files only: choose another name")
        if existing.exists() and not force:
            raise ExportError(f"{name} {str(path)!r}: {str(existing)!r} exists; add --force (force=True) to "
                              "replace it, or choose another name")
    return path


def check_mat(path: str | Path, force: bool = False, name: str = "output") -> Path:
    """``check_path`` for a ``.mat`` file, and that scipy is installed (ExportError saying how to get it)."""
    path = check_path(path, (".mat",), force, name)
    try:
        import scipy.io  # noqa: F401
    except ImportError:
        raise ExportError(f"{name} {str(path)!r}: MATLAB export needs scipy, which is not installed: "
                          "pip install scipy (or install selfimpact with the test extra)") from None
    return path


def columns(run) -> dict[str, np.ndarray]:
    """The samples of ``run`` (a ``runtime.Run``) as named columns: t, the state, then every series; a series with
    a column per stopper is named by the stopper (``contact_torque_knee``, ``impulse_ankle_dorsi``), the joint
    angles by their links (``joint_angle_shank``)."""
    tr = run.trajectory
    out = {"t": np.asarray(tr.t, dtype=float)}
    out.update({n: np.asarray(tr.x[:, i], dtype=float) for i, n in enumerate(state_names(run))})
    stoppers = [s["name"] for s in run.contact_specs]
    for name, values in run.series.items():
        values = np.asarray(values, dtype=float)
        if values.ndim == 2:
            names = (stoppers if name in _BY_STOPPER and len(stoppers) == values.shape[1] else
                     list(run.links) if name == "joint_angles" else [str(j + 1) for j in range(values.shape[1])])
            stem = "joint_angle" if name == "joint_angles" else name
            out.update({f"{stem}_{n}": values[:, j] for j, n in enumerate(names)})
        else:
            out[name] = values
    return out


def _unit(name: str) -> str:
    if name in UNITS:
        return UNITS[name]
    stem = name.rstrip("0123456789")
    if stem in ("theta", "omega") and stem != name:
        return UNITS[f"{stem}1"]
    for key in sorted(UNITS, key=len, reverse=True):   # contact_torque_knee: contact_torque's unit
        if name.startswith(key + "_"):
            return UNITS[key]
    return "1"


def impact_rows(run) -> tuple[list[str], list[list]]:
    """The impacts as a table: every field of ``Impact``, its angles as theta1 .. thetaN columns."""
    n = run.trajectory.x.shape[1] // 2
    fields = [f for f in (list(run.impacts[0].as_dict()) if run.impacts else _impact_fields()) if f != "angles"]
    at = fields.index("duration") + 1
    names = fields[:at] + [f"theta{i + 1}" for i in range(n)] + fields[at:]
    rows = []
    for im in run.impacts:
        d = im.as_dict()
        rows.append([d[f] for f in fields[:at]] + list(d["angles"]) + [d[f] for f in fields[at:]])
    return names, rows


def place(tmp: str | Path, path: Path, force: bool) -> None:
    """Move the complete file ``tmp`` to ``path``: replacing it only with ``force``; otherwise by a hard link,
    which fails if ``path`` appeared since it was checked (so no file is ever overwritten by a race)."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)        # as a plain open() would have made it
    if force:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise ExportError(f"output {str(path)!r} exists; add --force (force=True) to replace it") from None
    os.unlink(tmp)


def _write_atomically(path: Path, data: bytes, force: bool) -> None:
    tmp = tempfile.NamedTemporaryFile(dir=path.parent if str(path.parent) else ".", prefix=f".{path.stem}-",
                                      suffix=path.suffix, delete=False)
    try:
        with tmp:
            tmp.write(data)
            tmp.flush()
            os.fsync(tmp.fileno())
        place(tmp.name, path, force)
    finally:
        if os.path.exists(tmp.name):
            os.unlink(tmp.name)


def _csv_text(header: list[str], rows) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue().encode()


def _cell(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.17g}"
    return str(value)


def write_csv(run, path: str | Path, force: bool = False) -> tuple[Path, Path]:
    """Write the samples to ``path`` and the impacts to ``FILE_impacts.csv`` beside it.

    Parameters
    ----------
    run : selfimpact.runtime.Run
        The run.
    path : str or Path
        A ``.csv`` file.
    force : bool
        Replace existing files.

    Returns
    -------
    tuple of Path
        The samples file and the impacts file.

    Raises
    ------
    ExportError
        See ``check_path``.
    """
    path = check_path(path, (".csv",), force)
    cols = columns(run)
    header = [f"{n} [{_unit(n)}]" for n in cols]
    table = np.column_stack(list(cols.values()))
    samples = _csv_text(header, ([f"{v:.17g}" for v in row] for row in table))
    names, rows = impact_rows(run)
    impacts = _csv_text([f"{n} [{_unit(n)}]" for n in names], ([_cell(v) for v in row] for row in rows))
    side = impacts_path(path)
    _write_atomically(path, samples, force)
    _write_atomically(side, impacts, force)
    return path, side


def _impact_fields() -> list[str]:
    from dataclasses import fields

    from selfimpact.runtime.result import Impact

    return [f.name for f in fields(Impact)]


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """Column names (without units) and values of a samples CSV written by ``write_csv``."""
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    return [h.rpartition(" [")[0] for h in header], np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def write_mat(run, path: str | Path, force: bool = False) -> Path:
    """Write the run as a MATLAB 5 ``.mat`` file (``scipy.io.savemat``).

    Parameters
    ----------
    run : selfimpact.runtime.Run
        The run.
    path : str or Path
        A ``.mat`` file.
    force : bool
        Replace an existing file.

    Returns
    -------
    Path

    Raises
    ------
    ExportError
        See ``check_path``; also when scipy is missing.
    """
    path = check_mat(path, force)
    import scipy.io

    cols = columns(run)
    data: dict = {"t": cols["t"][:, None], "x": np.asarray(run.trajectory.x, dtype=float)}
    data.update({n: np.asarray(v, dtype=float).reshape(len(cols["t"]), -1) for n, v in run.series.items()})
    names, rows = impact_rows(run)
    data["impacts"] = {n: np.array([row[j] for row in rows], dtype=object if n == "contact" else float)[:, None]
                       for j, n in enumerate(names)}
    nq = run.trajectory.x.shape[1] // 2
    data["units"] = {n: _unit(n) for n in ("t", *run.series)} | {"x": ", ".join(["rad"] * nq + ["rad/s"] * nq)}
    data["scene"], data["mode"] = run.scene, run.mode
    data["parameters"] = {k: float(v) for k, v in run.params.values.items()}
    buf = io.BytesIO()
    scipy.io.savemat(buf, data, long_field_names=True, do_compression=True, oned_as="column")
    _write_atomically(path, buf.getvalue(), force)
    return path
