"""Run a sweep on a dask cluster and stream its rows into the dataset: ``run(spec, points, client, out, ...)``.

The client submits every point not already in the dataset, takes results as they finish, and writes them in
atomic parts (at least every ``flush_seconds``); with ``refine_options`` (``refine.Refine``) it then bisects,
round by round, the intervals of one axis where neighbouring rows differ, into the same dataset. A point whose
worker dies is rescheduled by the scheduler; if the scheduler gives up on it (``KilledWorker``) the client
submits it again, up to ``MAX_ATTEMPTS`` times, then records the error. A point is written once: the writer
keys rows by the run's key. The same code runs on a LocalCluster (``connect(None, n)``) or on a scheduler by
address.
"""

from __future__ import annotations

import math
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from . import dataset, refine, task
from .atomic import why
from .cluster import ClusterError, check_address, check_timeout, connect
from .spec import SECTION, SOLVER_KEYS, START, Point, Spec, SpecError, point_key, start_coordinates

__all__ = ["ClusterError", "Outcome", "Progress", "check_address", "check_dataset", "check_timeout", "connect",
           "meta", "prepare", "run", "scene_sha256"]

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
    refined: int = 0                                       # runs the refinement rounds added
    rounds: int = 0                                        # refinement rounds that ran
    located: list = field(default_factory=list)            # refine.Change: the intervals still differing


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


def prepare(spec: Spec, points: list[Point], refine_round: int = 0) -> tuple[list[str], list[dict]]:
    """Check every point against the scene before anything runs (exit 2 material: SpecError) and build the
    identity part of each row. Returns the scene's parameter names and one identity dict per point.

    A row's p_<name> is the value given where the point sets that parameter (the very float that ran; the model's
    resolved chi of a given chi is the round trip through c, 0.4999999999999999 for 0.5), else the model's."""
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
    _check_section(spec, model)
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
        given = dict(p.settings)
        row = {"index": p.index, "key": key, "refine_round": refine_round, "scene": spec.scene, "mode": spec.mode,
               "t_end": p.t_end, **dict(zip(starts0, p.x0)), "branch": p.branch or None, "continued_from": None,
               "start_inside": False,
               **{f"p_{n}": float(given[n] if n in given else values[n]) for n in names if n in values},
               **{f"opt_{n}": opts.get(n) for n in SOLVER_KEYS},
               "axes": [{"name": k, "value": v} for k, v in p.axes],
               "settings_given": [{"name": k, "value": v} for k, v in p.settings]}
        rows.append(row)
    return names, rows


def _check_section(spec: Spec, model) -> None:
    """analysis.section names a coordinate of this scene's links."""
    name = spec.analysis.section
    m = SECTION.match(name)
    link = 2 if m and m.group(3) and m.group(3).startswith("knee") else int(m.group(2) or m.group(4))
    if link > model.nq:
        raise SpecError(f"analysis.section = {name!r}: scene {spec.scene!r} has {model.nq} links; allowed "
                        f"theta1..theta{model.nq}, omega1..omega{model.nq}"
                        + (f", phi2..phi{model.nq} and their rates" if model.nq > 1 else ""))


def _task(spec: Spec, p: Point, digest: str | None = None, start_inside: bool = False) -> dict:
    return {"scene": spec.scene, "scene_sha256": digest, "mode": spec.mode, "settings": dict(p.settings),
            "x0": list(p.x0), "t_end": p.t_end, "solver": dict(p.solver), "record": asdict(spec.record),
            "analysis": asdict(spec.analysis), "start_inside": start_inside}


def scene_sha256(spec: Spec) -> str:
    """The content hash of the spec's scene (``task.scene_digest``); SpecError when it cannot be read."""
    from selfimpact.runtime import SettingError

    try:
        return task.scene_digest(spec.scene)
    except SettingError as exc:
        raise SpecError(f"scene = {spec.scene!r}: {exc}") from None


def meta(spec: Spec, planned: int, *, digest: str | None = None, quick: bool = False, stride: int = 1,
         x0=None, refine_options: refine.Refine | None = None) -> dict:
    """sweep.json: what the dataset holds. ``digest``: the scene's content hash (computed when None); ``x0``:
    the start the plan is built on (the spec's, else the scene's)."""
    return {"format": dataset.FORMAT, "name": spec.name, "scene": spec.scene,
            "scene_sha256": digest or scene_sha256(spec), "mode": spec.mode, "record": asdict(spec.record),
            "analysis": spec.analysis.identity(), "section": spec.analysis.section, "axes": list(spec.axes),
            "figures": list(spec.figures), "planned": planned, "spec": spec.source and Path(spec.source).name,
            "description": spec.description, "settings": dict(spec.settings), "solver": dict(spec.solver),
            "t_end": min(spec.t_end, spec.quick.t_end) if quick else spec.t_end,
            "x0": [float(v) for v in x0] if x0 is not None else (list(spec.x0) if spec.x0 is not None else None),
            "quick": bool(quick), "stride": int(stride),
            "refine": asdict(refine_options) if refine_options is not None else None,
            "continuation": asdict(spec.continuation) if spec.continuation is not None else None}


def check_dataset(spec: Spec, points: list[Point], out: str | Path, identities: list[dict], schema=None, *,
                  resume: bool = False, force: bool = False, info: dict | None = None) -> dataset.Found:
    """Refuse, reading only and before a cluster starts, an output folder the sweep cannot use (DatasetError):
    one ``dataset.check`` refuses, or a resumed dataset holding runs this plan does not name (refinement rows
    are the plan's: they are found again from its rows). ``info``: sweep.json as ``meta`` makes it."""
    found = dataset.check(out, info or meta(spec, len(points)), schema, resume=resume, force=force)
    foreign = found.keys - found.refined - {r["key"] for r in identities} if resume else set()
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
        flush_seconds: float = 5.0, stream=None, on_row=None, info: dict | None = None,
        refine_options: refine.Refine | None = None) -> Outcome:
    """Run ``points`` on ``client`` into the dataset at ``out``, then the refinement rounds of
    ``refine_options``. ``on_row(row)`` is called after each result (tests use it to kill a worker mid-sweep);
    ``info``: sweep.json as ``meta`` makes it (default: ``meta(spec, len(points))``). DatasetError before anything
    runs (the folder, the plan); WriteError when a part cannot be written (the sweep stops: what was written before
    is kept)."""
    stream = stream or sys.stderr
    names, identities = prepare(spec, points)
    run_schema = schema(names, points)
    info = info or meta(spec, len(points), refine_options=refine_options)
    check_dataset(spec, points, out, identities, run_schema, resume=resume, force=force, info=info)
    writer = dataset.Writer(out, info, run_schema, resume=resume, force=force)
    try:
        foreign = writer.keys - {r["key"] for r in identities} - writer.refined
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
        details = client.scheduler_info(n_workers=-1)
        dashboard = client.dashboard_link if "dashboard" in details.get("services", {}) else \
            "not served (the scheduler has no bokeh; install the sweep extra there)"
        stream.write(f"sweep {spec.name}: {len(points)} runs of scene {spec.scene} ({outcome.skipped} already in "
                     f"{out}), {len(todo)} to run on {len(details['workers'])} workers at {client.scheduler.address}\n"
                     f"dashboard: {dashboard}\n")
        stream.flush()
        t0 = time.perf_counter()
        job = _Job(spec, client, writer, outcome, stream, flush_seconds, on_row, info["scene_sha256"])
        if spec.continuation is not None:
            _continue(spec, points, identities, job, out)
        else:
            job.execute(todo)
        if refine_options is not None:
            _refine(spec, points, job, refine_options, out, stream)
        outcome.wall = time.perf_counter() - t0
        outcome.duplicates = writer.duplicates
        return outcome
    finally:
        writer.release()


def _refine(spec: Spec, points: list[Point], job: _Job, options: refine.Refine, out, stream) -> None:
    """The refinement rounds: bisect, round by round, the intervals whose neighbours differ, into the dataset."""
    base = task.model(spec.scene).initial_state if spec.x0 is None else spec.x0
    for r in range(1, options.rounds + 1):
        rows = refine.rows(out)
        start = max([p.index for p in points] + [row["index"] for row in rows], default=-1) + 1
        new = refine.midpoints(spec, options, rows, start, tuple(float(v) for v in base))
        if not new:
            stream.write(f"refinement: nothing left to bisect on {options.axis} after {r - 1} rounds\n")
            break
        _, identities = prepare(spec, new, refine_round=r)
        todo = [(p, ident) for p, ident in zip(new, identities) if ident["key"] not in job.writer.keys]
        stream.write(f"refinement round {r}/{options.rounds}: {len(todo)} midpoints on {options.axis}\n")
        stream.flush()
        job.execute(todo)
        job.outcome.refined += len(todo)
        job.outcome.rounds = r
    job.outcome.located = refine.changes(refine.rows(out), options)


def _continued_start(row: dict | None, nx: int) -> tuple[float, ...] | None:
    """The start a continued run takes from its predecessor's row: the predecessor's end state when it ran to its
    horizon without an error, else None (the line starts again from the spec's start)."""
    if row is None or row.get("error") is not None:
        return None
    x, reached = row.get("x_final") or [], row.get("t_reached")
    if len(x) != nx or not all(math.isfinite(v) for v in x) or reached is None or \
            not reached >= row["t_end"] * (1 - 1e-12):
        return None
    return tuple(float(v) for v in x)


def _continue(spec: Spec, points: list[Point], identities: list[dict], job: _Job, out) -> None:
    """Natural-parameter continuation: run the plan in waves, each run once its predecessor's row is written,
    from that row's end state (compliant runs take it as it is, compressed or not: ``start_inside``). The rows
    of a resumed dataset are read back for their end states."""
    by_key = {r["key"]: r for r in dataset.read_runs(out).to_pylist()} if job.writer.keys else {}
    done = {p.index: by_key[ident["key"]] for p, ident in zip(points, identities) if ident["key"] in by_key}
    waiting = [(p, ident) for p, ident in zip(points, identities) if p.index not in done]
    nx = len(points[0].x0) if points else 0
    progress, counts = Progress(len(waiting), job.stream), (0, 0)
    while waiting:
        ready = [(p, ident) for p, ident in waiting if p.previous is None or p.previous in done]
        if not ready:   # cannot happen for a plan from Spec.plan: every predecessor comes earlier
            raise SpecError("continuation: runs wait on predecessors that are not in the plan")
        todo = []
        for p, ident in ready:
            start = _continued_start(done.get(p.previous), nx) if p.previous is not None else None
            if start is not None:
                p = replace(p, x0=start)
                ident = {**ident, **dict(zip(dataset.starts0(nx // 2), start)), "continued_from": p.previous,
                         "start_inside": spec.mode == "compliant"}
            elif p.previous is not None:
                job.stream.write(f"continuation: run {p.index} starts from the spec's start (run {p.previous} did "
                                 "not reach its horizon)\n")
            todo.append((p, ident))
        counts = job.execute(todo, progress, counts, last=len(todo) == len(waiting))
        for p, ident in ready:
            done[p.index] = job.rows[ident["key"]]
        waiting = [(p, ident) for p, ident in waiting if p.index not in done]


class _Job:
    """Submits (point, identity) pairs, takes their results as they finish, writes them in parts; ``rows``: the
    rows it wrote, by key."""

    def __init__(self, spec, client, writer, outcome, stream, flush_seconds, on_row, digest):
        self.spec, self.client, self.writer, self.outcome = spec, client, writer, outcome
        self.stream, self.flush_seconds, self.on_row, self.digest = stream, flush_seconds, on_row, digest
        self.rows: dict[str, dict] = {}

    def _submit(self, p: Point, ident: dict, attempt: int):
        return self.client.submit(task.run_point, _task(self.spec, p, self.digest, ident["start_inside"]),
                                  key=f"sweep-{ident['key']}-a{attempt}", pure=False)

    def execute(self, todo: list[tuple[Point, dict]], progress: Progress | None = None, offset=(0, 0),
                last: bool = True) -> tuple[int, int]:
        """Run ``todo``; returns (done, failed) counted into ``progress`` after ``offset`` (a continuation
        shows one count over its waves; ``last``: this call ends it)."""
        from distributed import as_completed

        outcome, writer = self.outcome, self.writer
        progress = progress or Progress(len(todo), self.stream)
        by_future, attempts = {}, {}
        done, failed = offset
        for p, ident in todo:
            by_future[self._submit(p, ident, 1)] = (p, ident)
            attempts[ident["key"]] = 1
        if not todo:
            return done, failed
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
                        new = self._submit(p, ident, n + 1)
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
                self.rows[ident["key"]] = row
                pending_rows.append(row)
                if arrays is not None:
                    pending_arrays.append({"index": ident["index"], "key": ident["key"], **arrays})
                outcome.done += 1
                done += 1
                outcome.verdicts[row["verdict"]] += 1
                outcome.failed += row["verdict"] in FAILED
                failed += row["verdict"] in FAILED
                if time.perf_counter() - last_flush >= self.flush_seconds or not by_future:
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
                progress.update(done, failed, final=last and not by_future)
                if self.on_row is not None:
                    self.on_row(row)
        finally:
            if not broken:
                writer.append(pending_rows, pending_arrays)   # whatever arrived is kept, even on Ctrl-C
            for f in by_future:
                f.cancel()
        return done, failed
