"""The work of one sweep point, run on a dask worker (or anywhere): simulate, summarise, never raise.

Each worker process keeps the scenes' Models in a process-wide cache, so a scene is loaded once per
worker however many points it runs (the count is returned with every row, so it can be checked). A worker
loads the scene by the path the spec named and checks its content against the sweep's hash (``scene_digest``)
once: a worker that reads another file at that path makes error rows, not a mixed dataset.
"""

from __future__ import annotations

import hashlib
import os
import threading
import time
import traceback
from pathlib import Path

from . import summary

_MODELS: dict = {}
_LOADS: dict[str, int] = {}
_DIGESTS: dict[str, str] = {}
_LOCK = threading.Lock()


def scene_digest(scene: str) -> str:
    """sha256 of what a scene names: a scene file's bytes; a generated folder's (or a shipped scene's) files, by
    relative path and bytes, Python caches left out. SettingError when it cannot be read."""
    from selfimpact.runtime import SettingError
    from selfimpact.runtime.model import scene_folder

    h = hashlib.sha256()
    try:
        if str(scene).endswith(".toml"):
            h.update(Path(scene).read_bytes())
            return h.hexdigest()
        folder = scene_folder(scene)
        files = sorted(p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
        for p in files:
            h.update(str(p.relative_to(folder)).encode() + b"\0" + p.read_bytes() + b"\0")
    except OSError as exc:
        raise SettingError(f"scene {str(scene)[:200]!r}: cannot be read ({exc.strerror or exc})") from None
    return h.hexdigest()


def _check_digest(scene: str, expected: str | None) -> None:
    if expected is None:
        return
    with _LOCK:
        if scene not in _DIGESTS:
            _DIGESTS[scene] = scene_digest(scene)
        found = _DIGESTS[scene]
    if found != expected:
        raise RuntimeError(f"scene {scene!r} on this worker has content sha256 {found[:16]}..., the sweep's is "
                           f"{expected[:16]}...: every worker must read the same scene (a shared file system, or the "
                           "same file at the same path)")


def model(scene: str):
    """The worker's Model of ``scene``, loaded on first use."""
    from selfimpact.runtime import Model

    with _LOCK:
        if scene not in _MODELS:
            _MODELS[scene] = Model.load(scene)
            _LOADS[scene] = _LOADS.get(scene, 0) + 1
        return _MODELS[scene]


def _replace(found, **changes):
    from dataclasses import replace

    return replace(found, **changes)


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return "local"


def run_point(task: dict) -> dict:
    """``task``: scene, scene_sha256, mode, settings, x0, t_end, solver (SolverOptions fields), record (Record
    fields), analysis (Analysis fields), start_inside (a continued compliant run starts from its predecessor's end
    state as it is, compressed or not).

    Returns the summary and attractor columns, the verdict, ``error`` (None or the message), the worker's
    identity and its model-load count, and ``arrays`` (the resampled trajectory, when asked for, else None).
    With ``analysis.lyapunov`` a twin runs from ``attractor.twin_start(x0)`` for the Lyapunov estimate.
    """
    from selfimpact.analysis import attractor
    from selfimpact.runtime import SimulationError, SolverOptions, simulate

    t0, c0 = time.perf_counter(), time.process_time()
    out: dict = {"error": None, "error_type": None, "arrays": None}
    rec = task["record"]
    an = task.get("analysis") or {}
    transient = an.get("transient", 0.5)
    try:
        _check_digest(task["scene"], task.get("scene_sha256"))
        m = model(task["scene"])

        def once(x0):
            try:
                return simulate(m, task["settings"], t_end=task["t_end"], x0=list(x0),
                                options=SolverOptions(**task["solver"]), mode=task["mode"],
                                start_inside=bool(task.get("start_inside"))), None
            except SimulationError as exc:
                return exc.run, exc

        run, failed = once(task["x0"])
        if failed is not None:
            out["error"], out["error_type"] = str(failed), "SimulationError"
        out.update(summary.summarise(run, min_impact_speed=rec["min_impact_speed"], transient=transient))
        twin = None
        if an.get("lyapunov") and failed is None:
            twin, twin_failed = once(attractor.twin_start(task["x0"]))
            twin = None if twin_failed is not None else twin
        found = attractor.classify(run, transient=transient, tolerance=an.get("tolerance", 1e-3),
                                   max_period=an.get("max_period", 12), twin=twin)
        if an.get("lyapunov") and failed is None and twin is None:
            found = _replace(found, note=found.note + "; the twin run failed: no Lyapunov estimate")
        out.update(summary.attractor_columns(found))
        if out["error"] is not None:
            out["verdict"] = "error"
        if rec["trajectory"]:
            out["arrays"] = summary.resample(run, rec["dt"])
    except Exception as exc:   # a failing point is a row, never a lost sweep
        out["error"] = f"{exc.__class__.__name__}: {exc}\n{traceback.format_exc(limit=6)}"
        out["error_type"] = exc.__class__.__name__
        out["verdict"] = "error"
        out["diagnostics"] = "the run raised before it could be summarised"
    out["wall_time_s"] = time.perf_counter() - t0
    out["cpu_time_s"] = time.process_time() - c0   # the worker's CPU: the cost of the point on a shared machine
    out["worker"] = _worker_name()
    out["worker_pid"] = os.getpid()
    out["model_loads"] = _LOADS.get(task["scene"], 0)
    return out
