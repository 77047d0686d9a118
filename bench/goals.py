"""Issue 16's speed goals, each as a ratio or a time measured in this one process (``selfimpact bench``).

CPU time (``time.process_time``) of the calling process, median of ``repeats``, the runs of one goal
interleaved: these machines are shared, so wall time and absolute figures are noise; ratios within one
command are what is compared. Every goal row says what was run, the target and whether it was met; where
a goal is not met the row's ``detail`` names what bounds it (measured in the same row).
"""

from __future__ import annotations

import math
import statistics

import casadi as ca
import numpy as np

from selfimpact.runtime.integrate import Integrator, SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.simulate import simulate

from .methods import Case, Methods
from .rigid import _cpu as cpu_median

#: the restitutions of the chi goal ("every chi from 1e-3 to 1"); quick runs the ends and the middle
CHIS = (1e-3, 0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)
CHIS_QUICK = (1e-3, 0.8, 1.0)


def _cpu(fn):
    """CPU seconds of one call and its result."""
    return cpu_median(fn, 1)


def _interleaved(fns: dict, repeats: int) -> tuple[dict[str, float], dict]:
    """Median CPU seconds of each callable, the calls interleaved (a, b, c, a, b, c, ...)."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    last = {}
    for _ in range(repeats):
        for k, fn in fns.items():
            t, last[k] = _cpu(fn)
            times[k].append(t)
    return {k: statistics.median(v) for k, v in times.items()}, last


def handwritten(model: Model, settings: dict, t_end: float, rtol: float = 1e-10, atol: float = 1e-12,
                dt: float = 1e-3, impulse: bool = False):
    """A hand-written CasADi CVODES integration of the scene's ODE (no chunks, no analysis): one integrator,
    one call, outputs every dt; with ``impulse`` the contact impulses as quadratures, as in the runtime.
    Returns the callable."""
    params = model.parameters(settings)
    p = list(params.vector)
    x = ca.SX.sym("x", model.nx)
    u = [ca.DM.zeros(len(model.inputs))] if model.inputs else []
    dae = {"x": x, "ode": model.function("ode")(x, *u, p)}
    if impulse:
        dae["quad"] = ca.vertcat(*[c.torque_sx(x) for c in model.contacts(params)])
    grid = list(dt * np.arange(1, round(t_end / dt) + 1))
    F = ca.integrator("F", "cvodes", dae, 0.0, grid, {"reltol": rtol, "abstol": atol, "max_num_steps": 200_000})
    x0 = list(model.initial_state)
    return lambda: F(x0=x0)


#: the default run's goal against the hand-written CVODES script
HAND_GOAL = 1.0


def overhead(quick: bool) -> list[dict]:
    """The default run (impacts measured) against the project's bare integration and a hand-written one: the
    paper scene at chi 0.8 over 20 s, and leg3 (three links, two stoppers) at its own settings and horizon
    beside it."""
    rows = []
    for scene, settings, t_end in (("paper", {"chi": 0.8}, 20.0), ("leg3", {}, None)):
        model = Model.load(scene)
        t_end = model.t_end if t_end is None else t_end
        params = model.parameters(settings)
        fns = {"default": lambda m=model, s=settings, t=t_end: simulate(m, s, t_end=t),
               "bare": lambda m=model, s=settings, t=t_end: simulate(m, s, t_end=t, impacts=False),
               "integrator": lambda m=model, p=params, t=t_end: Integrator(m, p).run(m.initial_state, t),
               "hand+P": handwritten(model, settings, t_end, impulse=True),
               "hand": handwritten(model, settings, t_end)}
        med, last = _interleaved(fns, 3)
        run = last["default"]
        h = med["hand"]
        what = f"{scene} " + (f"chi {settings['chi']:g}, " if "chi" in settings else "nominal settings, ")
        detail = (f"{what}{t_end:g} s, rtol 1e-10, medians of 3 interleaved: default {med['default']:.3f} s CPU "
                  f"({len(run.impacts)} impacts), bare {med['bare']:.3f} s, hand-written {h:.3f} s")
        bound = (f"{what}{t_end:g} s; where the time goes, as multiples of the hand-written run: + the impulse "
                 f"quadrature {med['hand+P'] / h:.2f}, + 0.5 s chunks with the recorder (the project's "
                 f"Integrator.run) {med['integrator'] / h:.2f}, + the sticking mode's checks, the outputs and the "
                 f"run's checks (bare simulate) {med['bare'] / h:.2f}, + impact measurement (default) "
                 f"{med['default'] / h:.2f}")
        rows += [
            {"goal": f"{scene}: default simulate / bare simulate (impacts=False)",
             "value": med["default"] / med["bare"], "target": "<= 1.3",
             "met": med["default"] / med["bare"] <= 1.3, "detail": detail},
            {"goal": f"{scene}: default simulate / hand-written CasADi CVODES", "value": med["default"] / h,
             "target": f"<= {HAND_GOAL:g}", "met": med["default"] / h <= HAND_GOAL, "detail": bound},
        ]
    return rows


def cli_start(quick: bool) -> list[dict]:
    """Wall time of ``selfimpact simulate paper --t-end 0.1`` in a fresh interpreter (imports, loading the
    scene, the run, its checks and summary): the median of 3 (5 in the full run), as a user's Python runs it
    (bytecode cached; here in a private PYTHONPYCACHEPREFIX, warmed by one run first), and beside it with
    PYTHONDONTWRITEBYTECODE (every module compiled on each start: ~0.3 s more) and a bare ``import casadi, numpy``."""
    import os
    import subprocess
    import sys
    import tempfile
    import time

    cmd = [sys.executable, "-m", "selfimpact.cli", "simulate", "paper", "--t-end", "0.1"]

    def walls(env, args, n):
        out, code = [], 0
        for _ in range(n):
            start = time.perf_counter()
            code = subprocess.run(args, capture_output=True, text=True, env=env).returncode or code
            out.append(time.perf_counter() - start)
        return out, code

    with tempfile.TemporaryDirectory(prefix="selfimpact-pyc-") as prefix:
        cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        cached["PYTHONPYCACHEPREFIX"] = prefix
        walls(cached, cmd, 1)                                   # writes the bytecode
        user, code = walls(cached, cmd, 3 if quick else 5)
        compiled, _ = walls({**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}, cmd, 3)
        bare, _ = walls(cached, [sys.executable, "-c", "import casadi, numpy"], 3)
    t = statistics.median(user)
    return [{"goal": "selfimpact simulate paper --t-end 0.1, wall [s]", "value": t, "target": "<= 0.5 s",
             "met": t <= 0.5 and code == 0,
             "detail": f"bytecode cached: {', '.join(f'{w:.3f}' for w in user)} s (exit {code}); every module "
                       f"compiled at start (PYTHONDONTWRITEBYTECODE): {statistics.median(compiled):.3f} s; a fresh "
                       f"interpreter importing casadi and numpy alone: {statistics.median(bare):.3f} s"}]


def lsoda(quick: bool) -> list[dict]:
    """The default run against scipy LSODA at equal measured error (2 s, chi 0.8, the work-precision case):
    errors at the horizon against CVODES at rtol 1e-13; LSODA's time is that of its cheapest run at least as
    accurate as ours."""
    model = Model.load("paper")
    case = Case(chi=0.8, horizon=2.0)
    params = model.parameters(case.settings)
    ref = Integrator(model, params, SolverOptions(rtol=1e-13, atol=1e-15)).run(model.initial_state, case.horizon)
    x_ref = ref.trajectory.x[-1]
    methods = Methods(model, repeats=1, time_limit=30.0)
    ours = {}
    for rtol in (1e-8, 1e-10):
        opts = SolverOptions(rtol=rtol, atol=rtol / 100)
        t, run = _cpu(lambda o=opts: simulate(model, case.settings, t_end=case.horizon, options=o))
        ours[rtol] = (t, float(np.max(np.abs(run.trajectory.x[-1] - x_ref))))
    pts = []
    for rtol in ((1e-8, 1e-10, 1e-12) if quick else (1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)):
        t, res = _cpu(lambda r=rtol: methods.run("scipy-LSODA", case, r))
        if res.ok:
            pts.append((rtol, t, float(np.max(np.abs(res.x[-1] - x_ref)))))
    rows = []
    for rtol, (t, err) in ours.items():
        t_l = _at_error(pts, err)
        best = min(pts, key=lambda p: p[2]) if pts else None
        if t_l is None:
            value, met = (best[1] / t if best else math.nan), None
            detail = (f"LSODA never reached our error {err:.2g} (its best {best[2]:.2g} at rtol {best[0]:g} in "
                      f"{best[1]:.3f} s): the ratio is a lower bound" if best else "LSODA failed at every rtol")
        else:
            value, met = t_l / t, t_l / t >= 3.0
            detail = f"ours rtol {rtol:g}: {t:.3f} s CPU, error {err:.2g}; LSODA at that error {t_l:.3f} s"
        detail += "; LSODA points (rtol, s, error): " + ", ".join(f"({r:g}, {s:.3f}, {e:.2g})" for r, s, e in pts)
        rows.append({"goal": f"scipy LSODA / default simulate at equal error (ours at rtol {rtol:g})",
                     "value": value, "target": ">= 3", "met": met, "detail": detail})
    return rows


def _at_error(pts: list[tuple[float, float, float]], err: float) -> float | None:
    """LSODA's CPU time to reach ``err``: its cheapest run whose error is at most err (its errors are not
    monotone in rtol near the reference's floor, so no interpolation); None when none reaches it."""
    times = [t for _, t, e in pts if e <= err]
    return min(times) if times else None


def chi_sweep(quick: bool) -> list[dict]:
    """Every chi at k = 1e12 for 20 s: the default run's CPU time, and the bare integration's beside it
    (what bounds the default: the chatter and sticking cascades the integrator itself has to step through)."""
    model = Model.load("paper")
    rows = []
    for chi in (CHIS_QUICK if quick else CHIS):
        t, run = _cpu(lambda c=chi: simulate(model, {"chi": c}, t_end=20.0))
        tb, bare = _cpu(lambda c=chi: simulate(model, {"chi": c}, t_end=20.0, impacts=False))
        e = run.series.get("energy")
        rows.append({"goal": f"chi = {chi:g}, 20 s, default simulate [s CPU]", "value": t, "target": "<= 1 s",
                     "met": t <= 1.0,
                     "detail": f"bare {tb:.2f} s ({bare.trajectory.stats.get('nsteps', 0)} steps); "
                               f"{len(run.impacts)} impacts, {len(run.stick_switches)} stick phases, "
                               f"{len(run.handovers)} rigid handovers; E(20 s) = {e[-1]:.9g} J; "
                               f"checks {run.verdict.status}"})
    return rows


def derive_row(derive: dict) -> list[dict]:
    # the cold `selfimpact generate` command plus the cold load of what it wrote (generate compiles no C; the
    # runtime compiles on first use, compile_c_s); older bench results carry only derive_and_generate_s
    t = derive.get("generate_and_load_cold_s", derive["derive_and_generate_s"])
    return [{"goal": "derive + emit (+ compile) one scene, cold [s]", "value": t, "target": "<= 2 s",
             "met": t <= 2.0, "detail": ", ".join(f"{k} {v:.3g}" for k, v in derive.items())}]


#: the rigid mode on CVODES against scipy DOP853 with events, at equal error
RIGID_GOAL = 2.0


def rigid_rows(quick: bool) -> list[dict]:
    """The rigid mode (and the generated C step the issue also names) against a scipy DOP853 event-driven
    rigid model at equal state error (``bench.rigid``: scipy's CPU time at the row's error, log-log)."""
    from .rigid import bounds, rigid_ratios

    rows = rigid_ratios(quick)
    out = []
    for chi in sorted({r["chi"] for r in rows}, reverse=True):
        mine = [r for r in rows if r["chi"] == chi and r["method"] == "runtime-rigid" and r["setting"] == "rtol 1e-10"]
        steps = [r for r in rows if r["chi"] == chi and r["method"] == "cstep" and math.isfinite(r["ratio"])]
        engine = [r for r in rows if r["chi"] == chi and r["method"] == "runtime-rigid-cstep"
                  and math.isfinite(r["ratio"])]
        for r in mine:
            b = bounds(chi) if not quick else {}
            where = ("; " + ", ".join(f"{k} {v:.3g}" for k, v in b.items() if isinstance(v, (int, float)))) if b else ""
            out.append({"goal": f"scipy event-driven rigid / rigid mode at equal error (chi {chi:g}, {r['t_end']:g} s)",
                        "value": r["ratio"], "target": f">= {RIGID_GOAL:g}", "met": r["ratio"] >= RIGID_GOAL,
                        "detail": f"rigid mode rtol 1e-10: {r['cpu_s']:.3f} s CPU, state error {r['error']:.2g}; "
                                  f"the CVODES rigid mode's cost{where or ' (bench.rigid.bounds in the full run)'}"})
        default = [r for r in engine if r["setting"] == f"h {SolverOptions().step:g}"]
        if default:
            out.append(_step_row(f"rigid mode, solver cstep at equal error (chi {chi:g}, {default[0]['t_end']:g} s, "
                                 f"default {default[0]['setting']})", default[0], engine,
                                 "simulate(mode='rigid', solver 'cstep'), outputs and checks included"))
        if steps:
            best = max(steps, key=lambda r: r["ratio"])
            out.append(_step_row(f"generated C step at equal error (chi {chi:g}, {best['t_end']:g} s, "
                                 f"{best['setting']})", best, steps, "CStep.run alone"))
    return out


def _step_row(what: str, r: dict, every: list[dict], how: str) -> dict:
    """A fixed-step goal row: the ratio of ``r``, and every step size's beside it."""
    return {"goal": f"scipy event-driven rigid / {what}", "value": r["ratio"], "target": ">= 5", "met": r["ratio"] >= 5,
            "detail": f"{how}, {r['setting']}: {r['cpu_s']:.3f} s CPU, state error {r['error']:.2g}; every h: "
                      + ", ".join(f"{e['setting']} x{e['ratio']:.2f} (error {e['error']:.2g})" for e in every)}


def measure(quick: bool, derive: dict) -> list[dict]:
    """Every goal row, in the issue's order."""
    return (overhead(quick) + lsoda(quick) + rigid_rows(quick) + chi_sweep(quick) + derive_row(derive)
            + cli_start(quick))


def table(rows: list[dict]) -> list[str]:
    out = ["| goal | measured | target | met |", "|---|---|---|---|"]
    for r in rows:
        met = {True: "yes", False: "**no**", None: "n/a"}[r["met"]]
        value = "-" if r["value"] is None or not math.isfinite(r["value"]) else f"{r['value']:.3g}"
        out.append(f"| {r['goal']} | {value} | {r['target']} | {met} |")
    return out
