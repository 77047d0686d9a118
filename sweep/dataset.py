"""The sweep's Parquet dataset: one row per run, written in atomic part files as results arrive.

Layout of a dataset folder::

    sweep.json            what it holds: spec name, scene, mode, record options, the spec's text
    runs/part-NNNNNN.parquet     one row per run (schema: ``run_schema``)
    arrays/part-NNNNNN.parquet   per-run arrays when the spec records trajectories (``ARRAY_SCHEMA``)

Each part is written to a hidden temporary file and renamed into place (``os.replace``), so a reader or a
crash never sees half a part; an arrays part is renamed before the runs part of the same number, so a row
implies its arrays. Readers (``pyarrow.dataset``) skip the hidden temporaries. A run's ``key`` is unique
in ``runs/``: the writer drops a second result for a key it has written.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.dataset as pds
import pyarrow.parquet as pq

#: 2: the per-stopper chi_eff column (chi_eff_by_stopper); a dataset of format 1 is not resumed into
FORMAT = 2


def starts0(nq: int = 2) -> tuple[str, ...]:
    """The start columns of a chain of nq links: theta1_0 .. thetaN_0, omega1_0 .. omegaN_0."""
    return tuple(f"theta{i + 1}_0" for i in range(nq)) + tuple(f"omega{i + 1}_0" for i in range(nq))
OPTION_TYPES = {"solver": pa.string(), "rtol": pa.float64(), "atol": pa.float64(), "max_step": pa.float64(),
                "max_num_steps": pa.int64(), "max_order": pa.int64(), "method": pa.string(),
                "linear_solver": pa.string(), "dt_out": pa.float64()}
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


class DatasetError(Exception):
    """The output folder cannot be used as asked (exists, holds another sweep, is locked)."""


def run_schema(parameters: list[str], nq: int = 2) -> pa.Schema:
    """Identity (index, key, scene, mode, t_end, start, p_<parameter>, opt_<solver option>), summary, outcome."""
    fields = [("index", pa.int64()), ("key", pa.string()), ("scene", pa.string()), ("mode", pa.string()),
              ("t_end", pa.float64())]
    fields += [(n, pa.float64()) for n in starts0(nq)]
    fields += [(f"p_{n}", pa.float64()) for n in sorted(parameters)]
    fields += [(f"opt_{n}", t) for n, t in OPTION_TYPES.items()]
    return pa.schema(fields + SUMMARY_FIELDS + OUTCOME_FIELDS)


def read_runs(folder: str | Path, columns: list[str] | None = None) -> pa.Table:
    """Every row of a dataset folder (or of its runs/ subfolder)."""
    folder = Path(folder)
    runs = folder / "runs" if (folder / "runs").is_dir() else folder
    if not any(runs.glob("part-*.parquet")):
        raise DatasetError(f"{folder}: no sweep rows (runs/part-*.parquet) there")
    return pds.dataset(runs, format="parquet").to_table(columns=columns)


def read_arrays(folder: str | Path) -> pa.Table:
    arrays = Path(folder) / "arrays"
    parts = sorted(arrays.glob("part-*.parquet"))
    schema = pq.read_schema(parts[0]) if parts else ARRAY_SCHEMA
    return pds.dataset(arrays, format="parquet", schema=schema).to_table()


def _atomic_write(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


def copy_atomic(src: Path, dst: Path) -> None:
    tmp = dst.with_name(f".{dst.name}.tmp-{os.getpid()}")
    tmp.write_bytes(src.read_bytes())
    os.replace(tmp, dst)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Writer:
    """Opens (new, resume or force) a dataset folder, holds its lock, and appends parts."""

    def __init__(self, folder: str | Path, meta: dict, schema: pa.Schema, *, resume: bool = False,
                 force: bool = False):
        self.folder = Path(folder)
        self.schema = schema
        self.meta = meta
        self.runs = self.folder / "runs"
        self.arrays = self.folder / "arrays"
        self._open(resume, force)
        self.keys: set[str] = self._existing_keys()
        self.duplicates = 0
        self.written = 0

    def _open(self, resume: bool, force: bool) -> None:
        f = self.folder
        info = f / "sweep.json"
        if f.exists() and not f.is_dir():
            raise DatasetError(f"--out {str(f)!r}: exists and is not a folder; allowed a new or a sweep folder")
        existing = f.is_dir() and any(f.iterdir())
        if existing and not info.exists():
            raise DatasetError(f"--out {str(f)!r}: a non-empty folder that is not a sweep dataset (no sweep.json); "
                               "allowed a new folder or an existing sweep dataset")
        if existing and not (resume or force):
            raise DatasetError(f"--out {str(f)!r}: already holds a sweep dataset; allowed --resume (run what is "
                               "missing), --force (replace it) or another --out")
        f.mkdir(parents=True, exist_ok=True)
        self._lock()
        if existing and force and not resume:
            for sub in (self.runs, self.arrays):
                shutil.rmtree(sub, ignore_errors=True)
            info.unlink()
        elif existing and resume:
            old = json.loads(info.read_text())
            for k in ("format", "scene", "mode", "record"):
                if old.get(k) != self.meta.get(k):
                    self.release()
                    raise DatasetError(f"--resume into {str(f)!r}: the dataset's {k} is {old.get(k)!r}, this spec's "
                                       f"{self.meta.get(k)!r}; allowed --resume with the same {k}, or --force")
            self._clean()
        self.runs.mkdir(exist_ok=True)
        self.arrays.mkdir(exist_ok=True)
        _write_json(info, self.meta)

    def _lock(self) -> None:
        lock = self.folder / ".lock"
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    pid = int(lock.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and _pid_alive(pid):
                    raise DatasetError(f"--out {str(self.folder)!r}: in use by process {pid} (.lock); allowed one "
                                       "sweep per dataset at a time") from None
                lock.unlink(missing_ok=True)   # left by a sweep that died
                continue
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            self._lockfile = lock
            return
        raise DatasetError(f"--out {str(self.folder)!r}: cannot take the lock {lock}")

    def release(self) -> None:
        lock = getattr(self, "_lockfile", None)
        if lock is not None:
            lock.unlink(missing_ok=True)
            self._lockfile = None

    def _clean(self) -> None:
        """Drop what a crashed sweep left: temporaries, and arrays parts whose runs part never landed."""
        for sub in (self.runs, self.arrays):
            for tmp in sub.glob(".part-*") if sub.is_dir() else []:
                tmp.unlink()
        if self.arrays.is_dir():
            for part in self.arrays.glob("part-*.parquet"):
                if not (self.runs / part.name).exists():
                    part.unlink()

    def _existing_keys(self) -> set[str]:
        if not any(self.runs.glob("part-*.parquet")):
            return set()
        return set(read_runs(self.folder, ["key"]).column("key").to_pylist())

    def _next_part(self) -> Path:
        numbers = [int(p.stem.split("-")[1]) for p in self.runs.glob("part-*.parquet")]
        return self.runs / f"part-{(max(numbers) + 1) if numbers else 0:06d}.parquet"

    def append(self, rows: list[dict], arrays: list[dict] | None = None) -> int:
        """Write one part from ``rows`` (dicts by column name); returns the rows written."""
        fresh, seen = [], set()
        for r in rows:
            if r["key"] in self.keys or r["key"] in seen:
                self.duplicates += 1
                continue
            seen.add(r["key"])
            fresh.append(r)
        if not fresh:
            return 0
        part = self._next_part()
        arrays = [a for a in (arrays or []) if a["key"] in seen]
        if arrays:
            nq = sum(1 for name in self.schema.names if name.startswith("theta") and name.endswith("_0"))
            _atomic_write(pa.Table.from_pylist(arrays, schema=array_schema(nq)), self.arrays / part.name)
        _atomic_write(pa.Table.from_pylist(fresh, schema=self.schema), part)
        self.keys |= seen
        self.written += len(fresh)
        return len(fresh)
