"""The work of one sweep point, run on a dask worker (or anywhere): simulate, summarise, never raise.

Each worker process keeps the scenes' Models in a process-wide cache, so a scene is loaded once per
worker however many points it runs (the count is returned with every row, so it can be checked).
"""

from __future__ import annotations

import os
import threading
import time
import traceback

from . import summary

_MODELS: dict = {}
_LOADS: dict[str, int] = {}
_LOCK = threading.Lock()


def model(scene: str):
    """The worker's Model of ``scene``, loaded on first use."""
    from selfimpact.runtime import Model

    with _LOCK:
        if scene not in _MODELS:
            _MODELS[scene] = Model.load(scene)
            _LOADS[scene] = _LOADS.get(scene, 0) + 1
        return _MODELS[scene]


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return "local"


def run_point(task: dict) -> dict:
    """``task``: scene, mode, settings, x0, t_end, solver (SolverOptions fields), record (Record fields).

    Returns the summary columns, the verdict, ``error`` (None or the message), the worker's identity and
    its model-load count, and ``arrays`` (the resampled trajectory, when asked for, else None).
    """
    from selfimpact.runtime import SimulationError, SolverOptions, simulate

    t0, c0 = time.perf_counter(), time.process_time()
    out: dict = {"error": None, "error_type": None, "arrays": None}
    rec = task["record"]
    try:
        m = model(task["scene"])
        try:
            run = simulate(m, task["settings"], t_end=task["t_end"], x0=list(task["x0"]),
                           options=SolverOptions(**task["solver"]), mode=task["mode"])
        except SimulationError as exc:
            run = exc.run
            out["error"], out["error_type"] = str(exc), "SimulationError"
        out.update(summary.summarise(run, min_impact_speed=rec["min_impact_speed"]))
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
