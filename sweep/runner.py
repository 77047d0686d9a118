"""Run a sweep on a dask cluster and stream its rows into the dataset: ``run(spec, client, out, ...)``.

The client submits every point not already in the dataset, takes results as they finish, and writes
them in atomic parts (at least every ``flush_seconds``). A point whose worker dies is rescheduled by the
scheduler; if the scheduler gives up on it (``KilledWorker``) the client submits it again, up to
``MAX_ATTEMPTS`` times, then records the error. A point is written once: the writer keys rows by the
run's key. The same code runs on a LocalCluster (``connect(None, n)``) or on a scheduler by address.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from . import dataset, task
from .atomic import why
from .cluster import ClusterError, check_address, check_timeout, connect
from .spec import SOLVER_KEYS, START, Point, Spec, SpecError, point_key, start_coordinates

__all__ = ["ClusterError", "Outcome", "Progress", "check_address", "check_dataset", "check_timeout", "connect",
           "meta", "prepare", "run"]

MAX_ATTEMPTS = 3
FAILED = ("error", "fail")


@dataclass
class Outcome:
    planned: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    wall: float = 0.0
    verdicts: Counter = field(default_factory=Counter)
    duplicates: int = 0
    resubmitted: int = 0


class Progress:
    """Done / total, failures and the time left, on stderr: one line rewritten on a terminal, else a line
    at most every ``every`` seconds (and the last)."""

    def __init__(self, total: int, stream=None, every: float = 10.0):
        self.total, self.stream, self.every = total, stream or sys.stderr, every
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, done: int, failed: int, final: bool = False) -> None:
        now = time.perf_counter()
        if not (final or self.tty or now - self.last >= self.every):
            return
        self.last = now
        elapsed = now - self.t0
        left = elapsed / done * (self.total - done) if done else math.nan
        eta = "?" if not math.isfinite(left) else _duration(left)
        width = len(str(self.total))
        text = f"[{done:>{width}}/{self.total}] {failed} failed, {_duration(elapsed)} elapsed, ~{eta} left"
        if self.tty:
            self.stream.write("\r" + text + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def _duration(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s // 60:.0f} min {s % 60:.0f} s"
    return f"{s // 3600:.0f} h {s % 3600 // 60:.0f} min"


def _link_of(name: str) -> int:
    """The link a start coordinate names (theta3, omega3, phi3: 3; knee: 2)."""
    m = START.match(name)
    return 2 if name == "knee" else int(m.group(2) or m.group(3))


def prepare(spec: Spec, points: list[Point]) -> tuple[list[str], list[dict]]:
    """Check every point against the scene before anything runs (exit 2 material: SpecError) and build the
    identity part of each row. Returns the scene's parameter names and one identity dict per point."""
    from selfimpact.runtime import SettingError, SolverOptions
    from selfimpact.runtime.simulate import check_engine, check_horizon, check_start

    try:
        model = task.model(spec.scene)
    except SettingError as exc:
        raise SpecError(f"scene = {spec.scene!r}: {exc}") from None
    names = sorted(model.parameters({}).values)
    beyond = [n for n in start_coordinates(spec.axes) if _link_of(n) > model.nq]
    if beyond:
        raise SpecError(f"axis {beyond[0]!r}: scene {spec.scene!r} has {model.nq} links ({', '.join(model.links)}); "
                        f"allowed start coordinates theta1..theta{model.nq}, omega1..omega{model.nq}"
                        + (f", phi2..phi{model.nq}" if model.nq > 1 else ""))
    starts0 = dataset.starts0(model.nq)
    rows, seen = [], {}
    for p in points:
        where = f"point {p.index} ({', '.join(f'{k} = {v:g}' for k, v in p.axes)})"
        if len(p.x0) != model.nx:
            raise SpecError(f"x0 = {list(p.x0)}: {len(p.x0)} numbers; scene {spec.scene!r} has {model.nq} links "
                            f"({', '.join(model.links)}): allowed {model.nx} numbers, every link's angle, then every "
                            "link's rate")
        try:
            params = model.parameters(dict(p.settings))
            values = params.values
            options = SolverOptions(**dict(p.solver)).check()
            check_horizon(p.t_end, options.dt_out)     # a run without one output interval is no run
            check_engine(model, spec.mode, options)
            check_start(model, params, list(p.x0))
        except SettingError as exc:
            raise SpecError(f"{where}: {exc}") from None
        except (ArithmeticError, ValueError, RuntimeError) as exc:   # the model could not take these values
            shown = ", ".join(f"{k} = {v:g}" for k, v in p.settings) or "the scene's own"
            raise SpecError(f"{where}: the scene {spec.scene!r} cannot be set up with settings {shown} "
                            f"({exc.__class__.__name__}: {str(exc).strip()[:200]}); allowed settings the scene's "
                            "model accepts (selfimpact simulate SCENE --set NAME=VALUE tries one)") from None
        key = point_key(spec, p)
        if key in seen:
            raise SpecError(f"{where}: the same run as point {seen[key]}; allowed each run once (repeated values "
                            "in an axis?)")
        seen[key] = p.index
        opts = dict(p.solver)
        row = {"index": p.index, "key": key, "scene": spec.scene, "mode": spec.mode, "t_end": p.t_end,
               **dict(zip(starts0, p.x0)), **{f"p_{n}": float(values[n]) for n in names if n in values},
               **{f"opt_{n}": opts.get(n) for n in SOLVER_KEYS}}
        rows.append(row)
    return names, rows


def _task(spec: Spec, p: Point) -> dict:
    return {"scene": spec.scene, "mode": spec.mode, "settings": dict(p.settings), "x0": list(p.x0),
            "t_end": p.t_end, "solver": dict(p.solver), "record": asdict(spec.record)}


def meta(spec: Spec, planned: int) -> dict:
    return {"format": dataset.FORMAT, "name": spec.name, "scene": spec.scene, "mode": spec.mode,
            "record": asdict(spec.record), "axes": list(spec.axes), "figures": list(spec.figures),
            "planned": planned, "spec": spec.source and Path(spec.source).name}


def check_dataset(spec: Spec, points: list[Point], out: str | Path, identities: list[dict], schema=None, *,
                  resume: bool = False, force: bool = False) -> dataset.Found:
    """Refuse, reading only and before a cluster starts, an output folder the sweep cannot use (DatasetError):
    one ``dataset.check`` refuses, or a resumed dataset holding runs this plan does not name."""
    found = dataset.check(out, meta(spec, len(points)), schema, resume=resume, force=force)
    foreign = found.keys - {r["key"] for r in identities} if resume else set()
    if foreign:
        raise dataset.DatasetError(
            f"--resume into {str(out)!r}: the dataset holds {len(foreign)} runs that this plan does not name "
            "(another spec, --quick or --stride?); allowed --resume with the same plan or one that contains "
            "it, else --force or another --out")
    return found


def schema(names: list[str], points: list[Point]):
    """The runs schema of a plan: the scene's parameters and its links (from the points' starts)."""
    return dataset.run_schema(names, len(points[0].x0) // 2 if points else 2)


def run(spec: Spec, points: list[Point], client, out: str | Path, *, resume: bool = False, force: bool = False,
        flush_seconds: float = 5.0, stream=None, on_row=None) -> Outcome:
    """Run ``points`` on ``client`` into the dataset at ``out``. ``on_row(row)`` is called after each result
    (tests use it to kill a worker mid-sweep). DatasetError before anything runs (the folder, the plan);
    WriteError when a part cannot be written (the sweep stops: what was written before is kept)."""
    from distributed import as_completed

    stream = stream or sys.stderr
    names, identities = prepare(spec, points)
    run_schema = schema(names, points)
    check_dataset(spec, points, out, identities, run_schema, resume=resume, force=force)
    writer = dataset.Writer(out, meta(spec, len(points)), run_schema, resume=resume, force=force)
    try:
        foreign = writer.keys - {r["key"] for r in identities}
        if foreign:   # the folder changed between the check and the lock
            raise dataset.DatasetError(f"--resume into {str(out)!r}: the dataset holds {len(foreign)} runs that this "
                                       "plan does not name; allowed --resume with the same plan, else --force")
        if spec.source and Path(spec.source).is_file():
            try:
                dataset.copy_atomic(Path(spec.source), writer.folder / "spec.toml")
            except OSError as exc:
                raise dataset.WriteError(f"{writer.folder / 'spec.toml'}: could not be written "
                                         f"({why(exc)}); nothing was run") from None
        todo = [(p, r) for p, r in zip(points, identities) if r["key"] not in writer.keys]
        outcome = Outcome(planned=len(points), skipped=len(points) - len(todo))
        info = client.scheduler_info(n_workers=-1)
        dashboard = client.dashboard_link if "dashboard" in info.get("services", {}) else \
            "not served (the scheduler has no bokeh; install the sweep extra there)"
        stream.write(f"sweep {spec.name}: {len(points)} runs of scene {spec.scene} ({outcome.skipped} already in "
                     f"{out}), {len(todo)} to run on {len(info['workers'])} workers at {client.scheduler.address}\n"
                     f"dashboard: {dashboard}\n")
        stream.flush()
        t0 = time.perf_counter()
        progress = Progress(len(todo), stream)
        by_future, attempts = {}, {}
        for p, ident in todo:
            f = client.submit(task.run_point, _task(spec, p), key=f"sweep-{ident['key']}-a1", pure=False)
            by_future[f] = (p, ident)
            attempts[ident["key"]] = 1
        pending_rows, pending_arrays, last_flush = [], [], time.perf_counter()
        queue = as_completed(list(by_future))
        broken = False   # a part could not be written: stop, and do not try again on the way out
        try:
            for fut in queue:
                p, ident = by_future.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:   # KilledWorker, a lost scheduler connection, ...
                    n = attempts[ident["key"]]
                    if n < MAX_ATTEMPTS and not isinstance(exc, (OSError, TimeoutError)):
                        attempts[ident["key"]] = n + 1
                        new = client.submit(task.run_point, _task(spec, p), key=f"sweep-{ident['key']}-a{n + 1}",
                                            pure=False)
                        by_future[new] = (p, ident)
                        queue.add(new)
                        outcome.resubmitted += 1
                        continue
                    result = {"verdict": "error", "error": f"{exc.__class__.__name__}: {exc}",
                              "error_type": exc.__class__.__name__, "arrays": None,
                              "diagnostics": f"the cluster could not run it ({n} attempts)"}
                fut.release()
                arrays = result.pop("arrays", None)
                row = {**ident, **result, "attempts": attempts[ident["key"]]}
                pending_rows.append(row)
                if arrays is not None:
                    pending_arrays.append({"index": ident["index"], "key": ident["key"], **arrays})
                outcome.done += 1
                outcome.verdicts[row["verdict"]] += 1
                outcome.failed += row["verdict"] in FAILED
                if time.perf_counter() - last_flush >= flush_seconds or not by_future:
                    rows, arrays_now = pending_rows, pending_arrays
                    pending_rows, pending_arrays, last_flush = [], [], time.perf_counter()
                    broken = True
                    try:
                        writer.append(rows, arrays_now)
                    except dataset.WriteError as exc:
                        lost, left = outcome.done - writer.written, len(by_future)
                        raise dataset.WriteError(f"{exc} ({lost} finished runs were not written, {left} not "
                                                 "run)") from None
                    broken = False
                progress.update(outcome.done, outcome.failed, final=not by_future)
                if on_row is not None:
                    on_row(row)
        finally:
            if not broken:
                writer.append(pending_rows, pending_arrays)   # whatever arrived is kept, even on Ctrl-C
            for f in by_future:
                f.cancel()
        outcome.wall = time.perf_counter() - t0
        outcome.duplicates = writer.duplicates
        return outcome
    finally:
        writer.release()
