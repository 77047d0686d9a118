"""Files written whole or not at all (the reproduction's report, the optimal-control figures).

A file is written to a temporary file in its own folder and renamed over the old one (``os.replace``), so
that a failed write (a full disk, a folder made read-only) leaves the previous file, or none, and never a
part of one: a figure's npz holds all of its arrays or is the old one.

A figure is written the same, byte for byte, whenever it is drawn from the same data (``write_figure``): no date,
no version and no random id in its PNG, SVG or PDF.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


class WriteError(OSError):
    """A file of the report could not be written; the message names it. The previous file, if any, is kept."""


def write(path: Path, fill: Callable[[BinaryIO], None]) -> Path:
    """Write ``path`` by ``fill(file)`` (a binary file open for writing) atomically; return ``path``.
    Raises WriteError naming ``path``; no temporary file is left behind, whatever ``fill`` raises."""
    path = Path(path)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}-", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fill(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())      # as a plain open() would have made it (mkstemp: 0o600)
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, WriteError):
            raise WriteError(f"{path}: could not be written ({exc.strerror or exc}); it is as it was before (the "
                             "previous version, or absent); allowed: a folder you can write to, with free "
                             "space") from exc
        raise
    return path


def write_text(path: Path, text: str) -> Path:
    """``path`` holding ``text`` (UTF-8), written atomically (``write``)."""
    data = text.encode()
    return write(path, lambda fh: fh.write(data))


#: the formats of a figure: the PNG the report shows, and vector copies for print
FIGURE_FORMATS = ("png", "svg", "pdf")
#: who made a figure, in its metadata (no version: versions go into a manifest, not into file bodies)
CREATOR = "selfimpact reproduce"
#: matplotlib settings that make the vector files the same bytes on every drawing and fit for print: ids in the
#: SVG from a fixed salt (not a random one); fonts embedded in the PDF as TrueType (Type 42), which journals
#: take, not as Type 3
_RC = {"svg.hashsalt": "selfimpact", "svg.fonttype": "path", "pdf.fonttype": 42}


def figure_metadata(fmt: str, title: str) -> dict:
    """The metadata ``savefig`` writes into a ``fmt`` file: a title and ``CREATOR``, no date, no version."""
    if fmt == "png":
        return {"Title": title, "Software": CREATOR}
    if fmt == "svg":
        return {"Title": title, "Creator": CREATOR, "Date": None}
    if fmt == "pdf":
        return {"Title": title, "Creator": CREATOR, "Producer": None, "CreationDate": None}
    raise ValueError(f"figure format {fmt!r}: allowed {', '.join(FIGURE_FORMATS)}")


def write_figure(fig, stem: Path, formats: tuple[str, ...] = FIGURE_FORMATS, title: str = "",
                 dpi: float = 100) -> list[Path]:
    """A matplotlib figure as ``<stem>.<format>`` for each of ``formats``, each written atomically (``write``), with
    no date, no version and no random id in it; ``dpi`` is the PNG's. Returns the paths. The same figure gives the
    same bytes when its layout is fixed (a layout engine's solver can move a panel in the last digit from one
    drawing to the next, and the SVG's clip-path ids hash the panels' rectangles: ``figures._freeze_layout``)."""
    import matplotlib

    paths = []
    with matplotlib.rc_context(_RC):
        for fmt in formats:
            meta = figure_metadata(fmt, title)
            paths.append(write(Path(f"{stem}.{fmt}"),
                               lambda fh, fmt=fmt, meta=meta: fig.savefig(fh, format=fmt, dpi=dpi, metadata=meta)))
    return paths


def check_folder(folder: Path) -> Path:
    """Make ``folder`` (and its parents) and prove that a file can be written in it, before hours of runs;
    raise WriteError naming it otherwise."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise WriteError(f"{folder}: cannot write a file in this folder ({exc.strerror or exc}); allowed: a "
                         "folder you can write to") from exc
    return folder


def csv_text(write_rows: Callable[[io.StringIO], None]) -> str:
    """The text ``write_rows(buffer)`` writes through a ``csv`` writer (rows end in ``\\r\\n``, as with
    ``open(..., newline="")``)."""
    buffer = io.StringIO(newline="")
    write_rows(buffer)
    return buffer.getvalue()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
