"""Files written whole or not at all: a hidden temporary beside the target, fsynced, renamed into place.

Every file a sweep writes goes through ``atomic_write`` (Parquet parts, ``sweep.json``, ``spec.toml``, the
figures), so a crash, a full disk or a reader never meets half a file, and a failed write leaves no temporary.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()


def _fsync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write(path: str | Path, write) -> Path:
    """Write ``path`` by ``write(binary file)`` on a hidden temporary in the same folder, fsync it and rename it
    into place (then fsync the folder). On any failure the temporary is removed and the error raised: ``path``
    holds its old contents or the new ones, never a part of either."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)    # as a plain open() would have made it
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_folder(path.parent)
    return path


def write_json(path: Path, data: dict) -> Path:
    return atomic_write(path, lambda fh: fh.write((json.dumps(data, indent=2, sort_keys=True) + "\n").encode()))


def copy_atomic(src: Path, dst: Path) -> Path:
    data = Path(src).read_bytes()
    return atomic_write(dst, lambda fh: fh.write(data))


def why(exc: BaseException) -> str:
    """An exception as a short reason: the OS's words for an OSError, else its class and first line."""
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror + (f": {exc.filename}" if exc.filename else "")
    text = str(exc).strip().splitlines()
    return f"{exc.__class__.__name__}: {text[0][:200]}" if text else exc.__class__.__name__
