"""The sweep's Parquet dataset: one row per run, written in atomic part files as results arrive.

Layout of a dataset folder::

    sweep.json            what it holds: spec name, scene and its content hash (scene_sha256), mode, record and
                          analysis options, fixed settings, horizon, start, --quick / --stride, refinement options
    spec.toml             the spec it was run from
    runs/part-NNNNNN.parquet     one row per run (schema: ``run_schema``): the plan's runs and the refinement's
                                 (``refine_round`` > 0), each with its Poincaré section and attractor
    arrays/part-NNNNNN.parquet   per-run arrays when the spec records trajectories (``array_schema``)
    figures/*.png|svg|pdf the figures (``figures.draw``)

Every file is written to a hidden temporary beside it, fsynced and renamed into place (``atomic_write``), so a
reader, a crash or a full disk never leaves half a file; an arrays part is renamed before the runs part of the
same number, so a row implies its arrays. A run's ``key`` is unique in ``runs/``: the writer drops a second
result for a key it has written.

A folder is checked whole before a sweep writes into it (``check``): its ``sweep.json`` must be a sweep's
(a JSON object), ``runs/`` and ``arrays/`` folders holding only parts this module names, and, to be resumed,
every runs part readable with this plan's schema and the same scene content, mode, record and analysis options.
Anything else is refused naming the file (DatasetError),
before a run is started: a dataset is never half resumed, and nothing this module did not write is deleted.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .atomic import atomic_write, copy_atomic, write_json
from .atomic import why as _why

__all__ = ["ARRAY_SCHEMA", "DatasetError", "FORMAT", "Found", "WriteError", "Writer", "array_schema", "atomic_write",
           "check", "copy_atomic", "parts", "read_arrays", "read_meta", "read_part", "read_runs", "run_schema",
           "starts0", "writable", "write_parquet"]

#: 2: the per-stopper chi_eff column (chi_eff_by_stopper); 3: the Poincaré section, the attractor, the end state,
#: the swept values and settings as given, refinement rows, the scene's content hash; 4: continuation (branch,
#: continued_from, start_inside). An older dataset is not resumed into
FORMAT = 4


def starts0(nq: int = 2) -> tuple[str, ...]:
    """The start columns of a chain of nq links: theta1_0 .. thetaN_0, omega1_0 .. omegaN_0."""
    return tuple(f"theta{i + 1}_0" for i in range(nq)) + tuple(f"omega{i + 1}_0" for i in range(nq))
OPTION_TYPES = {"solver": pa.string(), "rtol": pa.float64(), "atol": pa.float64(), "max_step": pa.float64(),
                "max_num_steps": pa.int64(), "max_order": pa.int64(), "method": pa.string(),
                "linear_solver": pa.string(), "dt_out": pa.float64(), "step": pa.float64()}
#: (name, value) pairs: the swept values by axis name, the settings as given to simulate
NAMED_VALUES = pa.list_(pa.struct([("name", pa.string()), ("value", pa.float64())]))
SUMMARY_FIELDS = [
    ("t_reached", pa.float64()), ("energy_initial", pa.float64()), ("energy_final", pa.float64()),
    ("momentum_final", pa.float64()), ("cycles", pa.int64()), ("impacts", pa.int64()),
    ("impacts_sustained", pa.int64()), ("impacts_per_cycle", pa.list_(pa.int32())),
    ("impacts_per_cycle_median", pa.float64()), ("impacts_per_cycle_last", pa.float64()),
    ("energy_lost_impacts", pa.float64()), ("stick_time", pa.float64()), ("chi_eff_count", pa.int64()),
    ("chi_eff_mean", pa.float64()), ("chi_eff_std", pa.float64()), ("chi_eff_min", pa.float64()),
    ("chi_eff_max", pa.float64()),
    # per stopper, in the scene's order (the columns above pool every stopper's impacts)
    ("chi_eff_by_stopper", pa.list_(pa.struct([("stopper", pa.string()), ("count", pa.int64()), ("mean", pa.float64()),
                                               ("std", pa.float64()), ("min", pa.float64()), ("max", pa.float64())]))),
    ("max_energy_gain", pa.float64()),
    ("x_final", pa.list_(pa.float64())),                 # the state at the last sample (theta.., omega..)
    # the Poincaré section: the state at each upward zero crossing of H from section_from [s] to t_end
    ("section_from", pa.float64()), ("section_t", pa.list_(pa.float64())),
    ("section", pa.list_(pa.list_(pa.float64()))),
    ("impacts_per_cycle_window", pa.float64()),         # median over the cycles of the section's window
]
#: ``analysis.attractor.classify``'s answer and evidence
ATTRACTOR_FIELDS = [
    ("attractor", pa.string()), ("period", pa.int64()), ("attractor_points", pa.int64()),
    ("attractor_spread", pa.float64()), ("attractor_recurrence", pa.float64()), ("attractor_mismatch", pa.float64()),
    ("attractor_drift", pa.float64()), ("attractor_rotation", pa.float64()), ("lyapunov", pa.float64()),
    ("stick_fraction", pa.float64()), ("attractor_energy_change", pa.float64()), ("attractor_note", pa.string()),
]
OUTCOME_FIELDS = [
    ("verdict", pa.string()), ("diagnostics", pa.string()), ("error", pa.string()), ("error_type", pa.string()),
    ("wall_time_s", pa.float64()), ("cpu_time_s", pa.float64()), ("worker", pa.string()), ("worker_pid", pa.int64()),
    ("model_loads", pa.int64()), ("attempts", pa.int64()),
]
def array_schema(nq: int = 2) -> pa.Schema:
    """The per-run arrays of a chain of nq links: t, the state, energy, H."""
    state = [f"theta{i + 1}" for i in range(nq)] + [f"omega{i + 1}" for i in range(nq)]
    return pa.schema([("index", pa.int64()), ("key", pa.string())] +
                     [(n, pa.list_(pa.float64())) for n in ("t", *state, "energy", "momentum")])


ARRAY_SCHEMA = array_schema(2)


PART = re.compile(r"^part-(\d{6})\.parquet$")
TEMPORARY = re.compile(r"^\.(part-\d{6}\.parquet|sweep\.json|spec\.toml|(bifurcation|start_map)\.(png|svg|pdf))\..*")
FIGURES = tuple(f"{name}.{ext}" for name in ("bifurcation", "start_map") for ext in ("png", "svg", "pdf"))
MIN_FREE = 1 << 20     # bytes: a filesystem with less room left is refused before a sweep writes to it
NAME_MAX = 255         # bytes of one name in a path (Linux, macOS)


class DatasetError(Exception):
    """The dataset folder cannot be used as asked, or a file of it cannot be read: the message names the file
    and what is allowed. Raised before any run starts (exit 2)."""


class WriteError(Exception):
    """A file of the dataset could not be written after runs were computed (a full or failing disk): the
    message names the file; the parts written before are whole and ``--resume`` continues from them."""


def run_schema(parameters: list[str], nq: int = 2) -> pa.Schema:
    """Identity (index, key, refine_round, scene, mode, t_end, start, p_<parameter>, opt_<solver option>, the
    swept values and the settings as given), summary, attractor, outcome. ``refine_round``: 0 for the plan's
    runs, r for those the r-th refinement round added."""
    fields = [("index", pa.int64()), ("key", pa.string()), ("refine_round", pa.int64()), ("scene", pa.string()),
              ("mode", pa.string()), ("t_end", pa.float64())]
    fields += [(n, pa.float64()) for n in starts0(nq)]
    # continuation: the branch (up | down; null without), the index of the run whose end state this one started
    # from (null: the spec's start), and whether a compliant start was taken as it is (simulate --start-inside)
    fields += [("branch", pa.string()), ("continued_from", pa.int64()), ("start_inside", pa.bool_())]
    fields += [(f"p_{n}", pa.float64()) for n in sorted(parameters)]
    fields += [(f"opt_{n}", t) for n, t in OPTION_TYPES.items()]
    fields += [("axes", NAMED_VALUES), ("settings_given", NAMED_VALUES)]
    return pa.schema(fields + SUMMARY_FIELDS + ATTRACTOR_FIELDS + OUTCOME_FIELDS)


def write_parquet(table: pa.Table, path: Path) -> Path:
    """A Parquet file written atomically, with page checksums (a reader finds a flipped byte)."""
    return atomic_write(path, lambda fh: pq.write_table(table, fh, write_page_checksum=True))


# ---------------------------------------------------------------------------------------------- reading


def read_meta(folder: str | Path) -> dict:
    """The dataset's ``sweep.json``, a JSON object; DatasetError naming the file otherwise."""
    path = Path(folder) / "sweep.json"
    allowed = "allowed the sweep.json a sweep wrote (a JSON object: format, name, scene, mode, ...)"
    try:
        if not path.is_file():
            raise DatasetError(f"{path}: {'missing' if not os.path.lexists(path) else 'not a file'}; {allowed}")
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DatasetError(f"{path}: cannot be read as a sweep's metadata ({_why(exc)}); {allowed}") from None
    if not isinstance(data, dict):
        raise DatasetError(f"{path}: holds a JSON {type(data).__name__}, not a sweep's metadata; {allowed}")
    return data


def parts(folder: Path) -> list[Path]:
    """The part files of a runs/ or arrays/ folder, in order (none if it does not exist). DatasetError naming
    the first entry that is no part this module writes; hidden files (temporaries) are passed over."""
    if not os.path.lexists(folder):
        return []
    if folder.is_symlink() or not folder.is_dir():
        raise DatasetError(f"{folder}: not a folder; a sweep dataset's {folder.name}/ is a folder of part files: "
                           f"allowed a dataset a sweep wrote (move {folder} away, or use another --out)")
    found = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith("."):
            continue
        if not PART.match(entry.name) or entry.is_symlink() or not entry.is_file():
            raise DatasetError(f"{entry}: not a part a sweep wrote; allowed only {folder.name}/part-NNNNNN.parquet "
                               "files there (move it away, or use another --out)")
        found.append(entry)
    return found


def read_part(path: Path, columns: list[str] | None = None) -> pa.Table:
    """One part file; DatasetError naming it when it is corrupt or truncated."""
    try:
        return pq.read_table(path, columns=columns, page_checksum_verification=True)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise DatasetError(f"{path}: cannot be read ({_why(exc)}): a corrupt or truncated part; allowed whole "
                           "parts only (move it away: --resume then runs its points again)") from None


def _concat(tables: list[pa.Table], files: list[Path]) -> pa.Table:
    for table, path in zip(tables[1:], files[1:]):
        if not table.schema.equals(tables[0].schema):
            raise DatasetError(f"{path}: its columns differ from those of {files[0]} (another scene or format?); "
                               "allowed the parts of one sweep")
    return pa.concat_tables(tables)


def read_runs(folder: str | Path, columns: list[str] | None = None) -> pa.Table:
    """Every row of a dataset folder (or of its runs/ subfolder); DatasetError naming a file it cannot read."""
    folder = Path(folder)
    runs = folder / "runs" if os.path.lexists(folder / "sweep.json") or os.path.lexists(folder / "runs") else folder
    files = parts(runs)
    if not files:
        raise DatasetError(f"{folder}: no sweep rows (runs/part-*.parquet) there")
    return _concat([read_part(p, columns) for p in files], files)


def read_arrays(folder: str | Path) -> pa.Table:
    """Every run's arrays (an empty table when the sweep recorded none)."""
    files = parts(Path(folder) / "arrays")
    return _concat([read_part(p) for p in files], files) if files else ARRAY_SCHEMA.empty_table()


# ---------------------------------------------------------------------------------------------- checking


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _holder(lock: Path) -> int:
    """The live process holding ``lock``, or 0."""
    try:
        pid = int(lock.read_text().strip() or 0)
    except (OSError, ValueError):
        return 0
    return pid if pid > 0 and _pid_alive(pid) else 0


def _content(folder: Path) -> list[Path]:
    """What a folder holds, apart from a sweep's lock and temporaries."""
    return [p for p in folder.iterdir() if p.name != ".lock" and not TEMPORARY.match(p.name)]


def writable(place: Path, where: str) -> None:
    """Refuse a folder the sweep cannot write into, or whose filesystem is (nearly) full."""
    try:
        st = os.statvfs(place)
    except OSError:
        st = None
    readonly = st is not None and bool(st.f_flag & os.ST_RDONLY)
    if readonly or not os.access(place, os.W_OK | os.X_OK):
        raise DatasetError(f"{where}: {place} is {'on a read-only filesystem' if readonly else 'not writable'}; "
                           "allowed a folder the sweep can write into")
    if st is not None and st.f_bavail * st.f_frsize < MIN_FREE:
        raise DatasetError(f"{where}: the filesystem holding {place} has {st.f_bavail * st.f_frsize / 1024:.0f} kB "
                           f"free; allowed a place with at least {MIN_FREE // 1024} kB free")


@dataclass
class Found:
    """What ``check`` found in a dataset folder."""

    exists: bool                                 # it holds a dataset (to be resumed or replaced)
    keys: set[str] = field(default_factory=set)  # the runs already in it (when resumed)
    refined: set[str] = field(default_factory=set)   # those of them a refinement round added
    next_part: int = 0                           # the number of the next runs part


def _place(f: Path, where: str) -> bool:
    """Refuse a path the sweep cannot make or write into; whether it is an existing folder."""
    long = [len(os.fsencode(part)) for part in f.parts if len(os.fsencode(part)) > NAME_MAX]
    if "\x00" in str(f) or long:
        what = f"a name of {long[0]} bytes" if long else "a NUL character"
        raise DatasetError(f"{where}: {what} in the path; allowed a folder path without NUL whose names have up to "
                           f"{NAME_MAX} bytes")
    if os.path.lexists(f) and not f.is_dir():
        raise DatasetError(f"{where}: exists and is not a folder; allowed a new folder or a sweep dataset")
    if f.exists():
        writable(f, where)
        return True
    parent = f.absolute().parent
    while not os.path.lexists(parent):
        parent = parent.parent
    if not parent.is_dir():
        raise DatasetError(f"{where}: {parent} is a file, not a folder; allowed a folder path whose existing part is "
                           "a folder")
    writable(parent, where)
    return False


def _layout(f: Path) -> None:
    """Refuse a dataset whose folders or files a sweep writes are something else (a file, a link, a folder)."""
    for sub in ("runs", "arrays", "figures"):
        path = f / sub
        if os.path.lexists(path) and (path.is_symlink() or not path.is_dir()):
            raise DatasetError(f"{path}: not a folder; a sweep dataset's {sub}/ is a folder it writes: allowed a "
                               f"dataset a sweep wrote (move {path} away, or use another --out)")
    for name in ("spec.toml", *(f"figures/{n}" for n in FIGURES)):
        path = f / name
        if os.path.lexists(path) and not path.is_symlink() and not path.is_file():
            raise DatasetError(f"{path}: not a file; a sweep writes its {name} there: allowed a dataset a sweep wrote "
                               f"(move {path} away, or use another --out)")


def _resumable(f: Path, old: dict, meta: dict, schema: pa.Schema | None, runs: list[Path], arrays: list[Path]
               ) -> tuple[set[str], set[str]]:
    """The keys of a dataset to be resumed and those of its refinement rows, every runs part read whole;
    DatasetError naming what differs."""
    for k in ("format", "scene", "scene_sha256", "mode", "record", "analysis"):
        if old.get(k) != meta.get(k):
            what = "scene's content (sha256)" if k == "scene_sha256" else k
            raise DatasetError(f"--resume into {str(f)!r}: the dataset's {what} is {_short(old.get(k))}, this "
                               f"spec's {_short(meta.get(k))}; allowed --resume with the same {what}, or --force "
                               "(or another --out)")
    keys: set[str] = set()
    refined: set[str] = set()
    for part in runs:
        table = read_part(part)
        if schema is not None and not table.schema.equals(schema):
            raise DatasetError(f"{part}: its columns differ from this sweep's (another scene version or format?); "
                               "allowed --resume into the dataset of the same scene, or --force")
        part_keys = table.column("key").to_pylist()
        keys |= set(part_keys)
        if "refine_round" in table.column_names:
            refined |= {k for k, r in zip(part_keys, table.column("refine_round").to_pylist()) if r}
    for part in arrays:
        if (f / "runs" / part.name).exists():
            try:
                pq.read_metadata(part)
            except (pa.ArrowException, OSError, ValueError) as exc:
                raise DatasetError(f"{part}: cannot be read ({_why(exc)}): a corrupt or truncated part; allowed whole "
                                   "parts only (move it and its runs part away)") from None
    return keys, refined


def _short(value) -> str:
    """A metadata value in a message: its repr, cut to 80 characters."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def check(folder: str | Path, meta: dict, schema: pa.Schema | None = None, *, resume: bool = False,
          force: bool = False, locked: bool = False) -> Found:
    """Check, reading only, that a sweep can write ``meta``'s dataset into ``folder`` as asked: new (a new or an
    empty folder), ``resume`` (the same scene, mode, record and format; every runs part readable with ``schema``)
    or ``force`` (replace a dataset: only files a sweep writes are in its runs/ and arrays/). ``locked``: the
    caller holds the folder's lock. DatasetError naming the file and what is allowed otherwise."""
    f = Path(folder)
    where = f"--out {str(f)[:200]!r}"
    try:
        if not _place(f, where):
            return Found(False)
        lock = f / ".lock"
        if not locked and os.path.lexists(lock) and (pid := _holder(lock)) and pid != os.getpid():
            raise DatasetError(f"{where}: in use by process {pid} (.lock); allowed one sweep per dataset at a time")
        if not _content(f):
            return Found(False)
        if not os.path.lexists(f / "sweep.json"):
            raise DatasetError(f"{where}: a non-empty folder that is not a sweep dataset (no sweep.json); allowed a "
                               "new folder or an existing sweep dataset")
        if not (resume or force):
            raise DatasetError(f"{where}: already holds a sweep dataset; allowed --resume (run what is missing), "
                               "--force (replace it) or another --out")
        old = read_meta(f)
        _layout(f)
        runs, arrays = parts(f / "runs"), parts(f / "arrays")
        found = Found(True, next_part=max((int(PART.match(p.name).group(1)) for p in runs), default=-1) + 1)
        if resume:
            found.keys, found.refined = _resumable(f, old, meta, schema, runs, arrays)
        return found
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{where}: cannot be used ({_why(exc)}); allowed a readable, writable folder") from None


# ---------------------------------------------------------------------------------------------- writing


class Writer:
    """Opens (new, resume or force) a dataset folder, holds its lock, and appends parts. What it opens is
    ``check``ed first; if opening fails, what it made is removed again."""

    def __init__(self, folder: str | Path, meta: dict, schema: pa.Schema, *, resume: bool = False,
                 force: bool = False):
        self.folder = Path(folder)
        self.schema = schema
        self.meta = meta
        self.runs = self.folder / "runs"
        self.arrays = self.folder / "arrays"
        self.keys: set[str] = set()
        self.refined: set[str] = set()     # the keys of refinement rows found when resumed
        self.duplicates = 0
        self.written = 0
        self._lockfile: Path | None = None
        self._made: list[Path] = []
        self._number = 0
        try:
            self._open(resume, force)
        except BaseException:
            self._undo()
            raise

    def _open(self, resume: bool, force: bool) -> None:
        check(self.folder, self.meta, self.schema, resume=resume, force=force)   # before anything is made
        try:
            self._make(self.folder)
            self._lock()
            found = check(self.folder, self.meta, self.schema, resume=resume, force=force, locked=True)
            self.keys, self.refined, self._number = found.keys, found.refined, found.next_part
            if found.exists and force and not resume:
                self._replace()
            elif found.exists:
                self._clean()
            self._make(self.runs)
            self._make(self.arrays)
            write_json(self.folder / "sweep.json", self.meta)
        except OSError as exc:
            raise DatasetError(f"--out {str(self.folder)!r}: cannot be written ({_why(exc)}); allowed a writable "
                               "folder with room for the dataset") from None

    def _make(self, folder: Path) -> None:
        """mkdir -p, remembering each folder it made (removed again if opening fails)."""
        missing = []
        p = folder
        while not os.path.lexists(p):
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            d.mkdir()
            self._made.append(d)

    def _undo(self) -> None:
        self.release()
        for d in reversed(self._made):
            with contextlib.suppress(OSError):
                d.rmdir()
        self._made = []

    def _lock(self) -> None:
        lock = self.folder / ".lock"
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pid = _holder(lock)
                if pid:
                    raise DatasetError(f"--out {str(self.folder)!r}: in use by process {pid} (.lock); allowed one "
                                       "sweep per dataset at a time") from None
                lock.unlink(missing_ok=True)   # left by a sweep that died
                continue
            self._lockfile = lock
            try:
                os.write(fd, str(os.getpid()).encode())
            finally:
                os.close(fd)
            return
        raise DatasetError(f"--out {str(self.folder)!r}: cannot take the lock {lock}")

    def release(self) -> None:
        lock = self._lockfile
        if lock is not None:
            with contextlib.suppress(OSError):
                lock.unlink(missing_ok=True)
            self._lockfile = None

    def _replace(self) -> None:
        """--force: remove what a sweep wrote (``check`` made sure runs/ and arrays/ hold nothing else)."""
        for sub in (self.runs, self.arrays):
            for entry in sub.iterdir() if sub.is_dir() else []:
                if PART.match(entry.name) or TEMPORARY.match(entry.name):
                    entry.unlink()
        figures = self.folder / "figures"
        for name in FIGURES if figures.is_dir() else ():
            (figures / name).unlink(missing_ok=True)
        (self.folder / "spec.toml").unlink(missing_ok=True)
        self._number = 0

    def _clean(self) -> None:
        """Drop what a crashed sweep left: temporaries, and arrays parts whose runs part never landed."""
        for sub in (self.folder, self.runs, self.arrays, self.folder / "figures"):
            for entry in sub.iterdir() if sub.is_dir() else []:
                if TEMPORARY.match(entry.name) and entry.is_file():
                    entry.unlink()
        if self.arrays.is_dir():
            for part in self.arrays.glob("part-*.parquet"):
                if not (self.runs / part.name).exists():
                    part.unlink()

    def append(self, rows: list[dict], arrays: list[dict] | None = None) -> int:
        """Write one part from ``rows`` (dicts by column name); returns the rows written. WriteError naming the
        part when it cannot be written (nothing of it is left)."""
        fresh, seen = [], set()
        for r in rows:
            if r["key"] in self.keys or r["key"] in seen:
                self.duplicates += 1
                continue
            seen.add(r["key"])
            fresh.append(r)
        if not fresh:
            return 0
        part = self.runs / f"part-{self._number:06d}.parquet"
        arrays = [a for a in (arrays or []) if a["key"] in seen]
        table = pa.Table.from_pylist(fresh, schema=self.schema)
        made, target = None, part
        try:
            if arrays:
                nq = sum(1 for name in self.schema.names if name.startswith("theta") and name.endswith("_0"))
                target = self.arrays / part.name
                made = write_parquet(pa.Table.from_pylist(arrays, schema=array_schema(nq)), target)
            target = part
            write_parquet(table, part)
        except OSError as exc:
            if made is not None:
                with contextlib.suppress(OSError):
                    made.unlink()        # its rows never landed: no arrays without their rows
            raise WriteError(f"{target}: could not be written ({_why(exc)}); the dataset's {len(self.keys)} runs "
                             f"before it are kept whole in {self.folder}: make room and rerun with --resume") from None
        self._number += 1
        self.keys |= seen
        self.written += len(fresh)
        return len(fresh)
