"""Work-precision of the rigid mode on a chain with several stoppers (leg3: 3 links, 4 stoppers) against a scipy
event-driven baseline (solve_ivp, DOP853, terminal events), at equal error; and the paper scene's rigid and compliant
20 s runs beside it, in the same process.

The baseline computes the same model as ``runtime/simulators/rigid.py``, from the engine's ``Mechanics``: between
events the chain moves with a set S of its contacts locked (``Mechanics.locked(S).rhs``; S empty is free flight),
integrated by scipy's DOP853 with its own event location (brentq on the dense output). Events, all terminal: each
free contact's gap rising through zero (direction +1) and each locked contact's torque lambda falling through zero
(direction -1; ``LockedSet.events``). The laws at an event are the engine's: an impact is ``Mechanics.impact`` over
the touching contacts (gap > -1e-12, the locked ones among them); the contacts left with less than RESTING_SPEED of
rate and pressed in (``Mechanics.pressed``) are made plastic (the impact re-solved with chi = 0 there) and lock; a
release keeps locked those of the rest still at rest and pressed; a located gap that is not closing (a graze, or a
contact resting on its stop) locks when at rest and pressed, else the flight goes on (``Mechanics.lock``). A free
flight never starts with a free gap above -1e-15 rad (the distal sub-chain is turned by the difference, as the
paper's baseline in ``bench.rigid`` does): DOP853 only sees sign changes between its steps, and a start at g >= 0
would miss the next closing of the same stopper.

scipy gets the right-hand sides and the event functions as compiled C: the CasADi Functions themselves, emitted by
CasADi's code generator, built with ``runtime.cbuild`` and called through ctypes (~2 us a call; calling the CasADi
Functions from Python costs ~30 us, more than DOP853's own work per stage). The impact and release laws are the
engine's Python methods in both. CPU time (``time.process_time``), median of 3, in one process, the model loaded
once; ours is the whole ``simulate(model, t_end=20, x0=x0, mode="rigid", options=SolverOptions(rtol, atol))``
(outputs and checks included). atol = rtol / 100 for both. Error: max |x(t_end) - x_ref(t_end)| over the state.

Run: ``selfimpact bench --chain-rigid [--quick]`` or ``python -m selfimpact.bench.chain_rigid [--quick]
[--out FILE.md]``; results are recorded in ``bench/CHAIN_RIGID_RESULTS.md``.
"""

from __future__ import annotations

import argparse
import ctypes
import itertools
import json
import math
import platform
import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from selfimpact.runtime import cbuild
from selfimpact.runtime.contact import START_PENETRATION
from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.plant import Plant
from selfimpact.runtime.simulate import simulate
from selfimpact.runtime.simulators.rigid import MAX_EVENTS, RESTING_SPEED, TOUCH, RigidSimulator

SCENE = "leg3"
T_END = 20.0
#: a start that closes two stoppers at once: the knee and the ankle's plantarflexion stop, both at gap 0 and closing
X0_TWO = (-0.3, -0.3, -0.3 + 0.6981, 0.0, 1.0, -1.0)
RTOLS = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
RTOLS_QUICK = (1e-8, 1e-10)
REF_RTOL = 1e-13
#: s CPU per scipy run before it is given up
TIME_LIMIT = 120.0
#: rad: a free flight starts with every free gap at most this (see the module docstring)
OPEN_GAP = -1e-15


# -- the engine's CasADi Functions as compiled C ---------------------------------------------------------------


class CompiledFunctions:
    """CasADi Functions of one vector argument, emitted by CasADi's code generator into one C file, built by
    ``runtime.cbuild`` (private cache, verified hashes) and called through ctypes with preallocated buffers.
    ``self[name]`` is y -> the (dense) output as a float64 array that the next call overwrites."""

    def __init__(self, functions: dict[str, ca.Function], stem: str):
        cg = ca.CodeGenerator(f"{stem}.c", {"with_header": False, "casadi_int": "long long int"})
        for f in functions.values():
            cg.add(f)
        text = cg.dump()
        with tempfile.TemporaryDirectory() as tmp:
            lib = cbuild.build(Path(tmp) / f"{stem}.c", source=text)
        self._lib = cbuild.load(lib, cbuild.source_hash(text, ""))
        self._calls = {name: self._bind(f) for name, f in functions.items()}

    def _bind(self, f: ca.Function):
        dp = ctypes.POINTER(ctypes.c_double)
        fn = getattr(self._lib, f.name())
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.POINTER(dp), ctypes.POINTER(dp), ctypes.POINTER(ctypes.c_longlong), dp, ctypes.c_int]
        x, out = np.zeros(f.nnz_in(0)), np.zeros(f.nnz_out(0))
        arg = (dp * max(f.sz_arg(), 1))()
        res = (dp * max(f.sz_res(), 1))()
        arg[0], res[0] = x.ctypes.data_as(dp), out.ctypes.data_as(dp)
        iw = (ctypes.c_longlong * max(f.sz_iw(), 1))()
        w = (ctypes.c_double * max(f.sz_w(), 1))()
        keep = (arg, res, iw, w)

        def call(y, _keep=keep):
            x[:] = y
            fn(arg, res, iw, w, 0)
            return out

        return call

    def __getitem__(self, name: str):
        return self._calls[name]


# -- the scipy baseline ----------------------------------------------------------------------------------------


@dataclass
class Log:
    """What one run met: events handled, impacts (t, contact index, closing rate), the locked set after each
    event (t, S), the largest shift ``_open`` applied [rad], the solve_ivp calls."""

    events: int = 0
    impacts: list = field(default_factory=list)
    sets: list = field(default_factory=list)
    max_open: float = 0.0
    calls: int = 0


class ScipyChainRigid:
    """The engine's rigid model (``plant.mechanics``) integrated by scipy's solve_ivp between events; see the
    module docstring. ``chi``: as ``RigidSimulator`` (default each stopper's nominal restitution)."""

    def __init__(self, plant: Plant, chi=None, resting_speed: float = RESTING_SPEED):
        self.plant, self.mech = plant, plant.mechanics
        self.chi = plant.restitutions(chi)
        self.resting_speed = resting_speed
        self.m = len(self.mech.contacts)
        self.nq = self.mech.nq
        x = ca.SX.sym("x", self.mech.nx)
        functions = {}
        self.sets = [S for size in range(self.m + 1) for S in itertools.combinations(range(self.m), size)]
        for S in self.sets:
            locked = self.mech.locked(S)
            tag = "".join(str(i) for i in S) or "free"
            functions[("rhs", S)] = ca.Function(f"chain_rhs_{tag}", [x], [ca.densify(locked.rhs(x))])
            functions[("events", S)] = ca.Function(f"chain_events_{tag}", [x], [ca.densify(locked.events(x)[0])])
        scene = plant.model.scene
        self._c = CompiledFunctions({f.name(): f for f in functions.values()}, f"chain_rigid_{scene}")
        self._rhs = {S: self._c[functions[("rhs", S)].name()] for S in self.sets}
        self._ev = {S: self._c[functions[("events", S)].name()] for S in self.sets}
        self.deadline = math.inf

    # -- the engine's laws, as RigidSimulator applies them --------------------------------------------------------

    def lockable(self, x: np.ndarray, candidates) -> tuple[int, ...]:
        """Of the candidates, those at rest on their stoppers that the free motion presses in (sorted)."""
        gap, rate = self.mech.at(x)[:2]
        resting = [i for i in candidates if gap[i] > -TOUCH and abs(rate[i]) < self.resting_speed]
        return tuple(sorted(self.mech.pressed(x, resting)))

    def impact(self, te: float, xe: np.ndarray, S: tuple[int, ...], k: int, log: Log):
        """Newton's law over the touching contacts (the closing one k among them); those left at rest and pressed
        in are made plastic and lock."""
        gap = self.mech.at(xe)[0]
        active = sorted(set(np.nonzero(gap > -TOUCH)[0].tolist()) | set(S) | {k})
        jump = self.mech.impact(xe, active, self.chi)
        new_S = self.lockable(jump.x, active)
        if new_S:
            chi = self.chi.copy()
            chi[list(new_S)] = 0.0
            jump = self.mech.impact(xe, active, chi)
        log.impacts += [(te, i, float(jump.closing[i])) for i in active
                        if jump.impulse[i] > 0 and jump.closing[i] > 0]
        return new_S, jump.x

    def event(self, k: int, S: tuple[int, ...], te: float, xe: np.ndarray, log: Log):
        """(new locked set, state) after event k; (None, None): a graze, the flight goes on from xe."""
        if k in S:     # a release
            return self.lockable(xe, tuple(i for i in S if i != k)), xe
        rate = self.mech.at(xe)[1]
        if rate[k] <= 0:
            new_S = self.lockable(xe, S + (k,)) if abs(rate[k]) < self.resting_speed else ()
            if k not in new_S:
                return None, None
            return new_S, self.mech.lock(xe, new_S)
        return self.impact(te, xe, S, k, log)

    def _open(self, x: np.ndarray, S: tuple[int, ...], log: Log) -> np.ndarray:
        """x with every free gap at most OPEN_GAP: the sub-chain from the contact's distal link on turned by the
        difference (for a joint-angle gap only that joint's angle changes)."""
        y = np.array(x, dtype=float)
        for _ in range(3):
            gap = self.mech.at(y)[0]
            high = [i for i in range(self.m) if i not in S and gap[i] > OPEN_GAP]
            if not high:
                break
            for i in high:
                c = self.mech.contacts[i]
                shift = (gap[i] - OPEN_GAP) / c.direction(y)[c.distal]
                y[c.distal:self.nq] -= shift
                log.max_open = max(log.max_open, abs(shift))
        return y

    # -- a run ----------------------------------------------------------------------------------------------------

    def run(self, x0, t_end: float, rtol: float, atol: float, method: str = "DOP853") -> tuple[np.ndarray, Log]:
        """(the state at t_end, the run's Log)."""
        from scipy.integrate import solve_ivp

        x = np.asarray(x0, dtype=float)
        gap = self.mech.at(x)[0]
        if np.any(gap > START_PENETRATION):
            raise ValueError(f"start inside a stopper: gaps {gap.tolist()}")
        S = self.lockable(x, range(self.m))
        t, log = 0.0, Log(sets=[(0.0, S)])
        self.deadline = time.process_time() + TIME_LIMIT
        while t < t_end - 1e-12 * max(1.0, abs(t_end)):
            x = self._open(x, S, log)
            rhs, events = self._rhs[S], self._event_functions(S)
            sol = solve_ivp(lambda _, y, f=rhs: f(y).copy(), (t, t_end), x, method=method, rtol=rtol, atol=atol,
                            events=events)
            log.calls += 1
            if sol.status == -1:
                raise RuntimeError(f"scipy {method} failed at t = {sol.t[-1]}: {sol.message}")
            if sol.status == 0:
                return sol.y[:, -1], log
            k = min((j for j in range(self.m) if len(sol.t_events[j])), key=lambda j: sol.t_events[j][0])
            te, xe = float(sol.t_events[k][0]), np.array(sol.y_events[k][0])
            log.events += 1
            if log.events > MAX_EVENTS:
                raise RuntimeError(f"more than {MAX_EVENTS} events")
            new_S, x_plus = self.event(k, S, te, xe, log)
            t = te
            if new_S is None:
                x = xe
                continue
            S, x = new_S, x_plus
            log.sets.append((te, S))
        return x, log

    def _event_functions(self, S: tuple[int, ...]) -> list:
        """One scipy event per contact (gap rising for a free one, lambda falling for a locked one), all terminal,
        reading one compiled evaluation of every event per state (scipy asks each event at the same state)."""
        ev = self._ev[S]
        memo = {"t": None, "y": None, "g": None}

        def values(t, y):
            if t != memo["t"] or not np.array_equal(y, memo["y"]):
                if time.process_time() > self.deadline:
                    raise RuntimeError(f"gave up after {TIME_LIMIT:g} s CPU")
                memo["t"], memo["y"], memo["g"] = t, np.array(y), ev(y).copy()
            return memo["g"]

        out = []
        for k in range(self.m):
            def f(t, y, k=k):
                return values(t, y)[k]
            f.terminal, f.direction = True, (-1.0 if k in S else 1.0)
            out.append(f)
        return out


# -- measurements ----------------------------------------------------------------------------------------------


def cpu_median(fn, repeats: int):
    """(median CPU seconds of ``repeats`` calls, the last result)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), out


def loglog(points: list[tuple[float, float]], err: float) -> tuple[float, bool]:
    """CPU time at ``err`` on the work-precision curve ``points`` [(error, cpu)], interpolated in log-log (the
    curve made monotone: a smaller error never cheaper); (value, extrapolated). As ``bench.rigid._loglog``."""
    pts = sorted((e, c) for e, c in points if e > 0 and math.isfinite(e) and math.isfinite(c))
    if len(pts) < 2 or not (err > 0 and math.isfinite(err)):
        return math.nan, True
    le = np.log([e for e, _ in pts])
    lc = np.maximum.accumulate(np.log([c for _, c in pts])[::-1])[::-1]
    xe = math.log(err)
    if xe < le[0] or xe > le[-1]:
        i = 0 if xe < le[0] else len(le) - 2
        slope = (lc[i + 1] - lc[i]) / (le[i + 1] - le[i]) if le[i + 1] != le[i] else 0.0
        return math.exp(lc[i] + slope * (xe - le[i])), True
    return math.exp(np.interp(xe, le, lc)), False


def _ours(model: Model, x0, t_end: float, rtol: float, atol: float):
    run = simulate(model, t_end=t_end, x0=x0, mode="rigid", options=SolverOptions(rtol=rtol, atol=atol))
    sets = [(float(p.t0), p.locked) for p in run.phases]
    return run.trajectory.x[-1].copy(), {"events": int(run.trajectory.stats["events"]),
                                         "impacts": len(run.impacts) + len(run.below_resolution),
                                         "stick": sum(p.mode == "stick" for p in run.phases),
                                         "sets": sets, "verdict": run.verdict.status, "run": run}


def _run_only(sim: RigidSimulator, x0, t_end: float):
    res = sim.run(x0, t_end)
    return res.trajectory.x[-1].copy(), {"events": int(res.trajectory.stats["events"]), "impacts": len(res.impacts),
                                         "stick": sum(p.mode == "stick" for p in res.phases)}


def _theirs(sp: ScipyChainRigid, x0, t_end: float, rtol: float, atol: float):
    x, log = sp.run(x0, t_end, rtol, atol)
    stick = sum(1 for _, S in log.sets if S)
    return x, {"events": log.events, "impacts": len(log.impacts), "stick": stick, "log": log}


def work_precision(model: Model, sp: ScipyChainRigid, x0, t_end: float, rtols, repeats: int,
                   default_rtol: float | None = None) -> dict:
    """Both methods at every rtol and at REF_RTOL (the two interleaved: ours, scipy, ours, ...); the reference, the
    rows and the ratios at equal error. ``default_rtol``: also time ``RigidSimulator.run`` alone there."""
    x0 = np.asarray(model.initial_state if x0 is None else x0, dtype=float)
    found: dict[str, dict] = {"ours": {}, "scipy": {}, "ours-run-only": {}}
    for rtol in (REF_RTOL, *rtols):
        reps = 1 if rtol == REF_RTOL else repeats
        atol = rtol * 1e-2
        fns = {"ours": lambda r=rtol, a=atol: _ours(model, x0, t_end, r, a),
               "scipy": lambda r=rtol, a=atol: _theirs(sp, x0, t_end, r, a)}
        if rtol == default_rtol:
            sim = RigidSimulator(Plant(model, model.parameters({})), SolverOptions(rtol=rtol, atol=atol))
            fns["ours-run-only"] = lambda s=sim: _run_only(s, x0, t_end)
        times: dict[str, list[float]] = {k: [] for k in fns}
        last, failed = {}, {}
        for _ in range(reps):
            for name, fn in fns.items():
                if name in failed:
                    continue
                try:
                    cpu, last[name] = cpu_median(fn, 1)
                except (RuntimeError, ValueError) as exc:
                    failed[name] = str(exc)[:100]
                    continue
                times[name].append(cpu)
        for name in fns:
            if name in failed:
                found[name][rtol] = {"cpu": math.nan, "x": np.full(len(x0), np.nan), "note": failed[name],
                                     "events": 0, "impacts": 0, "stick": 0}
            else:
                x, info = last[name]
                found[name][rtol] = {"cpu": statistics.median(times[name]), "x": x, **info, "note": ""}
    ref_ours, ref_sp = found["ours"][REF_RTOL]["x"], found["scipy"][REF_RTOL]["x"]
    tight = min(rtols)
    # the tighter reference: the one closer to its own method at the next looser rtol (its error estimate)
    est = {"ours": float(np.max(np.abs(found["ours"][tight]["x"] - ref_ours))),
           "scipy": float(np.max(np.abs(found["scipy"][tight]["x"] - ref_sp)))}
    ref_name = min(est, key=lambda k: est[k] if math.isfinite(est[k]) else math.inf)
    x_ref = ref_ours if ref_name == "ours" else ref_sp
    rows = []
    labels = {"scipy": "scipy-DOP853", "ours": "runtime-rigid", "ours-run-only": "RigidSimulator.run only"}
    for name in ("scipy", "ours", "ours-run-only"):
        for rtol, r in found[name].items():
            rows.append({"method": labels[name], "rtol": rtol,
                         "cpu_s": r["cpu"], "error": float(np.max(np.abs(r["x"] - x_ref))),
                         "error_other_ref": float(np.max(np.abs(r["x"] - (ref_sp if ref_name == "ours"
                                                                            else ref_ours)))),
                         "events": r["events"], "impacts": r["impacts"], "stick": r["stick"],
                         "note": r["note"] + ("reference" if rtol == REF_RTOL and name == ref_name else ""),
                         "max_open": r["log"].max_open if "log" in r else math.nan})
    curve = [(r["error"], r["cpu_s"]) for r in rows if r["method"] == "scipy-DOP853" and r["rtol"] != REF_RTOL]
    for r in rows:
        at, extra = loglog(curve, r["error"])
        r["ratio"], r["extrapolated"] = at / r["cpu_s"], extra
    return {"t_end": t_end, "x0": x0.tolist(), "rows": rows, "ref": ref_name, "ref_estimates": est,
            "refs_agree": float(np.max(np.abs(ref_ours - ref_sp))), "found": found}


def divergence(a, b, at=(1, 2, 4, 6, 8, 10, 15, 20)) -> dict:
    """max |x_a - x_b| on the output grid (every 1e-3 s) at the times ``at`` of two of our runs, and the first grid
    time each threshold is passed: where two runs part."""
    def grid(run):
        t, x = run.trajectory.t, run.trajectory.x
        k = np.round(t / 1e-3)
        on = np.abs(t - k * 1e-3) < 1e-12
        return dict(zip(k[on].astype(int).tolist(), x[on]))
    ga, gb = grid(a), grid(b)
    keys = sorted(set(ga) & set(gb))
    d = np.array([np.max(np.abs(ga[k] - gb[k])) for k in keys])
    out = {"at": {s: float(d[keys.index(round(s * 1000))]) for s in at if round(s * 1000) in keys}, "first": {}}
    for thr in (1e-8, 1e-6, 1e-4, 1e-2):
        i = np.nonzero(d > thr)[0]
        out["first"][thr] = keys[i[0]] * 1e-3 if len(i) else None
    return out


def cascade(model: Model, sp: ScipyChainRigid, rtols, window=(1.24, 1.26), contact: str = "ankle_plantar") -> list:
    """The ankle's first chatter cascade from the scene's start (1.24 .. 1.26 s): per method and rtol the bounces,
    the time the contact locks and the rebound ratios v_before[k+1] / (chi v_before[k]) (the return speed of each
    free flight over its leaving speed; ~1 for flights this short)."""
    j = sp.mech.names.index(contact)
    chi = float(sp.chi[j])
    out = []
    for rtol in rtols:
        run = simulate(model, t_end=window[1], mode="rigid", options=SolverOptions(rtol=rtol, atol=rtol * 1e-2))
        ours = [im.v_before for im in run.impacts if window[0] < im.t < window[1] and im.contact == contact]
        lock_ours = next((float(p.t0) for p in run.phases if p.mode == "stick" and p.t0 > window[0]), math.nan)
        _, log = sp.run(model.initial_state, window[1], rtol, rtol * 1e-2)
        theirs = [v for t, i, v in log.impacts if window[0] < t < window[1] and i == j]
        lock_theirs = next((t for t, S in log.sets if S and t > window[0]), math.nan)
        for name, vs, lock in (("runtime-rigid", ours, lock_ours), ("scipy-DOP853", theirs, lock_theirs)):
            ratios = [b / (chi * a) for a, b in zip(vs, vs[1:])]
            out.append({"method": name, "rtol": rtol, "bounces": len(vs), "locks_at": lock,
                        "last_v": vs[-1] if vs else math.nan, "ratios": ratios,
                        "min_ratio": min(ratios) if ratios else math.nan})
    return out


def paper_runs(repeats: int, t_end: float = 20.0) -> list[dict]:
    """The paper scene over t_end at default options: the rigid mode at chi 0.8 and 0.3 and the default compliant
    run at chi 0.8; medians of ``repeats``, interleaved, each run once before timing."""
    model = Model.load("paper")
    fns = {"rigid chi 0.8": lambda: simulate(model, {"chi": 0.8}, t_end=t_end, mode="rigid"),
           "rigid chi 0.3": lambda: simulate(model, {"chi": 0.3}, t_end=t_end, mode="rigid"),
           "compliant chi 0.8": lambda: simulate(model, {"chi": 0.8}, t_end=t_end)}
    times: dict[str, list[float]] = {k: [] for k in fns}
    last = {k: fn() for k, fn in fns.items()}
    for _ in range(repeats):
        for k, fn in fns.items():
            t, last[k] = cpu_median(fn, 1)
            times[k].append(t)
    return [{"run": k, "t_end": t_end, "cpu_s": statistics.median(v), "all": v, "impacts": len(last[k].impacts),
             "events": last[k].trajectory.stats.get("events"), "steps": last[k].trajectory.stats.get("nsteps"),
             "verdict": last[k].verdict.status} for k, v in times.items()]


def measure(quick: bool = False) -> dict:
    """Everything of one run of the bench. ``quick``: 2 s, the scene's start, two tolerances, one repeat, the
    paper runs over 2 s (a few seconds in all)."""
    t0 = time.process_time()
    model = Model.load(SCENE)
    plant = Plant(model, model.parameters({}))
    sp = ScipyChainRigid(plant)
    build_cpu = time.process_time() - t0
    repeats = 1 if quick else 3
    t_end = 2.0 if quick else T_END
    cases = [("scene start", None)] if quick else [("scene start", None), ("two stoppers closing", X0_TWO)]
    out = {"quick": quick, "build_cpu_s": build_cpu, "cases": [], "machine": machine()}
    for label, x0 in cases:
        wp = work_precision(model, sp, x0, t_end, RTOLS_QUICK if quick else RTOLS, repeats,
                            None if quick else SolverOptions().rtol)
        wp["label"] = label
        if not quick:
            ours = wp["found"]["ours"]
            wp["divergence"] = divergence(ours[REF_RTOL]["run"], ours[min(RTOLS)]["run"])
        out["cases"].append(wp)
    if not quick:
        # the scene's start over a horizon short of the stick-release cascade at t = 4.2 s, where the runs part
        wp = work_precision(model, sp, None, 4.0, RTOLS, repeats, SolverOptions().rtol)
        wp["label"] = "scene start, 4 s"
        out["cases"].append(wp)
        out["cascade"] = cascade(model, sp, RTOLS + (REF_RTOL,))
    for case in out["cases"]:
        for runs in case["found"].values():
            for r in runs.values():
                r.pop("run", None)
    out["paper"] = paper_runs(repeats, 2.0 if quick else 20.0)
    out["total_cpu_s"] = time.process_time() - t0
    return out


def machine() -> dict:
    import os

    import scipy
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor() or platform.machine()
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "runtime", "derive",
                                "generated"], capture_output=True, text=True, check=True).stdout.strip()
        commit += " (engine files modified)" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return {"commit": commit, "python": platform.python_version(), "platform": platform.platform(),
            "cores": os.cpu_count(),
            "cpu": cpu, "scipy": scipy.__version__,
            "casadi": ca.__version__, "numpy": np.__version__}


# -- the report ------------------------------------------------------------------------------------------------


def table(case: dict) -> list[str]:
    out = [f"### {case['label']}: x0 = {tuple(round(v, 4) for v in case['x0'])}, {case['t_end']:g} s",
           "", f"Reference: {'our rigid mode' if case['ref'] == 'ours' else 'scipy DOP853'} at rtol "
           f"{REF_RTOL:g} (its distance to its own method at rtol {min(RTOLS):g}: ours "
           f"{case['ref_estimates']['ours']:.2e}, scipy {case['ref_estimates']['scipy']:.2e}); the two references "
           f"differ by {case['refs_agree']:.2e}.", "",
           "| method | rtol | CPU s | error at t_end | error vs the other ref | events | impacts | stick phases | "
           "scipy CPU at equal error / CPU | note |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in case["rows"]:
        ratio = "" if not math.isfinite(r["ratio"]) else f"{'~' if r['extrapolated'] else ''}{r['ratio']:.2f}"
        out.append(f"| {r['method']} | {r['rtol']:g} | {r['cpu_s']:.3f} | {r['error']:.2e} | "
                   f"{r['error_other_ref']:.2e} | {r['events']} | {r['impacts']} | {r['stick']} | {ratio} | "
                   f"{r['note']} |")
    ours = [r for r in case["rows"] if r["method"] == "runtime-rigid" and r["rtol"] != REF_RTOL
            and math.isfinite(r["ratio"])]
    if ours:
        ratios = sorted(r["ratio"] for r in ours)
        default = next((r for r in ours if r["rtol"] == SolverOptions().rtol), None)
        out += ["", "scipy DOP853 CPU at equal error over ours (runtime-rigid rows): median "
                f"{statistics.median(ratios):.2f}, range {ratios[0]:.2f} .. {ratios[-1]:.2f}"
                + (f"; at the default rtol {default['rtol']:g}: {default['ratio']:.2f} (error {default['error']:.2e}, "
                   f"{default['cpu_s']:.3f} s CPU)" if default else "") + "."]
    if "divergence" in case:
        d = case["divergence"]
        out += ["", f"Our rigid mode at rtol {REF_RTOL:g} against rtol {min(RTOLS):g}, max |dx| on the output grid: "
                + ", ".join(f"t = {s:g} s: {v:.1e}" for s, v in d["at"].items()) + "; first passes "
                + ", ".join(f"{thr:g} at {f'{s:.3f} s' if s is not None else 'never'}"
                            for thr, s in d["first"].items()) + "."]
    return out


def markdown(res: dict) -> str:
    lines = [f"Machine: {res['machine']}; baseline build (codegen + compile, once) {res['build_cpu_s']:.2f} s CPU; "
             f"whole bench {res['total_cpu_s']:.0f} s CPU.", ""]
    for case in res["cases"]:
        lines += table(case) + [""]
    if "cascade" in res:
        lines += ["### The ankle's first chatter cascade (scene start, 1.24 .. 1.26 s)", "",
                  "Rebound ratio: the closing speed of each bounce over chi times the previous one's, i.e. the "
                  "speed a free flight of a few microseconds returns with over the speed it left with (~1).", "",
                  "| method | rtol | bounces | locks at [s] | last closing speed [rad/s] | smallest rebound ratio | "
                  "rebound ratios of the last 6 |", "|---|---|---|---|---|---|---|"]
        for c in res["cascade"]:
            lines.append(f"| {c['method']} | {c['rtol']:g} | {c['bounces']} | {c['locks_at']:.7f} | "
                         f"{c['last_v']:.2e} | {c['min_ratio']:.3f} | "
                         f"{' '.join(f'{r:.2f}' for r in c['ratios'][-6:])} |")
        lines.append("")
    lines += ["### The paper scene, default options", "",
              "| run | t_end s | CPU s (median) | all | impacts | events | CVODES steps | verdict |",
              "|---|---|---|---|---|---|---|---|"]
    for p in res["paper"]:
        lines.append(f"| {p['run']} | {p['t_end']:g} | {p['cpu_s']:.3f} | "
                     f"{', '.join(f'{v:.3f}' for v in p['all'])} | {p['impacts']} | {p['events']} | {p['steps']} | "
                     f"{p['verdict']} |")
    return "\n".join(lines) + "\n"


def run(out: str | Path, quick: bool = False) -> tuple[Path, str]:
    """``selfimpact bench --chain-rigid``: measure, write ``out``/CHAIN_RIGID.md and CHAIN_RIGID.json; (the markdown's
    path, its text)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = measure(quick)
    text = markdown(res)
    (out / "CHAIN_RIGID.md").write_text(text)
    (out / "CHAIN_RIGID.json").write_text(_json(res))
    return out / "CHAIN_RIGID.md", text


def _json(res: dict) -> str:
    keep = {**res, "cases": [{k: v for k, v in c.items() if k != "found"} for c in res["cases"]]}
    return json.dumps(keep, indent=1, default=float) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 s, two tolerances, one repeat (a few seconds)")
    ap.add_argument("--out", type=Path, help="also write the tables to this markdown file")
    ap.add_argument("--json", type=Path, help="also write the measurements (rows, paper runs) to this JSON file")
    a = ap.parse_args(argv)
    res = measure(a.quick)
    text = markdown(res)
    print(text)
    if a.out:
        a.out.write_text(text)
    if a.json:
        a.json.write_text(_json(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
