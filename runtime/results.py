"""Save and load runs: arrays in ``.npz``, everything else in a JSON sidecar beside it.

Both files are written to temporary names in the target folder and moved into place only when both
are complete, so a crash never leaves a half-written file; the npz also carries the sidecar's text, so
the arrays and their description always come from one run. The sidecar alone describes the run (scene,
parameters, versions, solver statistics, every impact, phase and mode switch, and what the stages
above the engine add, such as the cycle summary).
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import tempfile
import uuid
from pathlib import Path

import numpy as np

from .simulate import Run


class OutputError(OSError):
    """The output path cannot be written; the message names it."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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
    for target in (path, sidecar_path(path)):
        if os.path.lexists(target) and not target.is_file():
            raise OutputError(f"{name} {str(path)!r}: {str(target)!r} exists and is not a file (a folder?); --force "
                              "replaces files only: choose another name")
    return folder


def _contents(run: Run, path: Path, extra: dict | None) -> tuple[dict[str, np.ndarray], str]:
    """The arrays of a result and its sidecar's text (OutputError when ``extra`` is not JSON)."""
    tr = run.trajectory
    arrays = {"t": tr.t, "x": tr.x, **{f"series_{k}": v for k, v in run.series.items()}}
    if run.impacts:
        for key in run.impacts[0].as_dict():
            arrays[f"impact_{key}"] = np.array([im.as_dict()[key] for im in run.impacts])
    meta = _clean({"run_id": uuid.uuid4().hex, **run.metadata(), **(extra or {})})
    meta["arrays"] = {k: list(np.shape(v)) for k, v in arrays.items()}
    n = tr.x.shape[1] // 2
    meta["state"] = [f"theta{i + 1} [rad]" for i in range(n)] + [f"omega{i + 1} [rad/s]" for i in range(n)]
    try:
        text = json.dumps(meta, indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise OutputError(f"output {str(path)!r}: the metadata is not JSON ({exc}); extra must hold numbers, "
                          "strings, lists and dicts") from None
    return arrays, text


def save(run: Run, path: str | Path, extra: dict | None = None, force: bool = False) -> tuple[Path, Path]:
    """Write ``path`` (.npz) and its ``.json`` sidecar; return both paths. ``extra``: further JSON-ready
    entries of the sidecar from the stages above the engine (e.g. ``summary``).

    The npz is the result: it carries the arrays and, under ``metadata.json``, the sidecar's text, and it
    becomes visible by one atomic rename; the sidecar is its readable copy, with the same ``run_id``.
    An existing result is never replaced unless ``force``; two runs saving to one path take turns (a lock
    on the folder), so a pair always comes from one run. Raises OutputError naming the path.
    """
    if not isinstance(path, (str, Path)):
        raise OutputError(f"output {path!r}: allowed a file name (str or Path) ending in .npz")
    if extra is not None and not isinstance(extra, dict):
        raise OutputError(f"extra = {extra!r}: allowed a dict of JSON-ready entries")
    path = Path(path)
    folder = check_output(path)
    side = sidecar_path(path)
    arrays, text = _contents(run, path, extra)
    arrays["metadata.json"] = np.frombuffer(text.encode(), dtype=np.uint8)
    temps = []
    lock = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not force:
            for existing in (path, side):
                if existing.exists():
                    raise OutputError(f"output {str(path)!r}: {str(existing)!r} exists; pass force (--force) to "
                                      "replace it, or choose another name")
        for suffix, write in ((".npz", lambda f: np.savez_compressed(f, **arrays)),
                              (".json", lambda f: f.write(text.encode()))):
            tmp = tempfile.NamedTemporaryFile(dir=folder, prefix=f".{path.stem}-", suffix=suffix, delete=False)
            temps.append(tmp.name)
            with tmp:
                write(tmp)
                tmp.flush()
                os.fsync(tmp.fileno())
            os.chmod(tmp.name, 0o666 & ~_umask())     # as a plain open() would have made it
        if side.exists():
            side.unlink()            # never leave the old sidecar beside the new arrays
        os.replace(temps[0], path)
        os.replace(temps[1], side)
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"output {str(path)!r}: saving failed: {exc}") from exc
    finally:
        for name in temps:
            if os.path.exists(name):
                os.unlink(name)
        os.close(lock)
    return path, side


def load(path: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """Arrays and metadata of a saved run (the metadata from the npz itself, so the two always match)."""
    path = Path(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "metadata.json"}
        meta = json.loads(bytes(data["metadata.json"]).decode()) if "metadata.json" in data.files else \
            json.loads(sidecar_path(path).read_text())
    return arrays, meta
