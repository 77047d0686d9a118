"""Save and load runs: arrays in ``.npz``, everything else in a JSON sidecar beside it.

Both files are written to temporary names in the target folder and moved into place only when both
are complete, so a crash never leaves a half-written pair. The sidecar alone describes the run (scene,
parameters, versions, solver statistics, every impact, phase and mode switch, and what the stages
above the engine add, such as the cycle summary).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .simulate import Run


class OutputError(OSError):
    """The output path cannot be written; the message names it."""


def sidecar_path(path: Path) -> Path:
    return path.with_suffix(".json")


def _clean(value):
    """JSON without NaN/inf (they become null) and with numpy scalars as Python numbers."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    return value


def check_output(path: str | Path, name: str = "output") -> Path:
    """The folder of an output ``.npz`` path, or OutputError naming the path and what is wrong."""
    path = Path(path)
    if path.suffix != ".npz":
        raise OutputError(f"{name} {str(path)!r}: allowed a file name ending in .npz")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"{name} {str(path)!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"{name} {str(path)!r}: folder {str(folder)!r} is not writable")
    return folder


def save(run: Run, path: str | Path, extra: dict | None = None) -> tuple[Path, Path]:
    """Write ``path`` (.npz) and its ``.json`` sidecar atomically; return both paths. ``extra``: further
    JSON-ready entries of the sidecar from the stages above the engine (e.g. ``summary``)."""
    path = Path(path)
    folder = check_output(path)
    tr = run.trajectory
    arrays = {"t": tr.t, "x": tr.x, **{f"series_{k}": v for k, v in run.series.items()}}
    if run.impacts:
        for key in run.impacts[0].as_dict():
            arrays[f"impact_{key}"] = np.array([im.as_dict()[key] for im in run.impacts])
    meta = _clean({**run.metadata(), **(extra or {})})
    meta["arrays"] = {k: list(np.shape(v)) for k, v in arrays.items()}
    meta["state"] = ["theta1 [rad]", "theta2 [rad]", "omega1 [rad/s]", "omega2 [rad/s]"]
    side = sidecar_path(path)
    tmp_npz = tempfile.NamedTemporaryFile(dir=folder, prefix=f".{path.stem}-", suffix=".npz", delete=False)
    tmp_json = tempfile.NamedTemporaryFile(dir=folder, prefix=f".{path.stem}-", suffix=".json", delete=False,
                                           mode="w")
    try:
        with tmp_npz:
            np.savez_compressed(tmp_npz, **arrays)
        with tmp_json:
            json.dump(meta, tmp_json, indent=2, allow_nan=False)
            tmp_json.write("\n")
        os.replace(tmp_npz.name, path)
        os.replace(tmp_json.name, side)
    finally:
        for name in (tmp_npz.name, tmp_json.name):
            if os.path.exists(name):
                os.unlink(name)
    return path, side


def load(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """Arrays and metadata of a saved run."""
    path = Path(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    return arrays, json.loads(sidecar_path(path).read_text())
