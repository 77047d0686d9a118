"""``selfimpact bench``: error against run time across integrators, tolerances, stiffness and steepness.

Errors at the horizon (a few cycles, where trajectories are still comparable) against two references:
``same model`` (CVODES at rtol 1e-13 on the same k, r, chi) and ``rigid`` (the event-driven
k -> infinity model at rtol 1e-12). Metrics: max |x(T) - x_ref(T)| over the four states, |E(T) - E_ref(T)|,
the impact count, and the largest impact-time difference over matched impacts. Wall times are medians
of repeats in this one process; ratios are against scipy LSODA at the same tolerance in the same run.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from selfimpact.runtime.impacts import ImpactFinder
from selfimpact.runtime.integrate import Integrator, SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.result import IntegrationError, Trajectory

from .methods import Case, Methods, Result


@dataclass
class Row:
    sweep: str
    case: str
    method: str
    rtol: float
    ok: bool
    wall: float
    ratio_to_lsoda: float
    steps: int
    rhs: int
    err_state: float
    err_energy: float
    impacts: int
    impacts_ref: int
    err_impact_time: float
    err_state_rigid: float
    err_energy_rigid: float
    err_impact_time_rigid: float
    note: str


class Bench:
    def __init__(self, quick: bool, progress=None):
        self.quick = quick
        self.model = Model.load("paper")
        self.methods = Methods(self.model, repeats=1 if quick else 3, time_limit=20.0 if quick else 60.0)
        self.progress = progress
        self._refs: dict[Case, tuple] = {}
        self.rows: list[Row] = []

    # -- references ---------------------------------------------------------------------------------
    def reference(self, case: Case):
        if case not in self._refs:
            params = self.model.parameters(case.settings)
            error = None
            for rtol in (1e-13, 1e-12, 1e-11):   # the tightest reference that gets through
                integ = Integrator(self.model, params,
                                   SolverOptions(rtol=rtol, atol=rtol * 1e-2, max_num_steps=500_000))
                try:
                    tr = integ.run(self.model.initial_state, case.horizon).trajectory
                    break
                except IntegrationError as exc:
                    error = exc
            else:
                raise error
            times = [im.t for im in ImpactFinder(integ).find(tr)]
            rm = Methods(self.model, repeats=1).run("rigid-events", case, 1e-12)
            self._refs[case] = (tr, times, rm)
        return self._refs[case]

    def energy(self, case: Case, x: np.ndarray) -> float:
        return float(self.model.function("energy")(x, list(self.model.parameters(case.settings).vector)))

    # -- one measurement ------------------------------------------------------------------------------
    def measure(self, sweep: str, case: Case, method: str, rtol: float, lsoda_wall: float | None) -> Row:
        res = self.methods.run(method, case, rtol)
        try:
            ref, ref_times, rigid = self.reference(case)
        except Exception as exc:
            row = Row(sweep, case.label, method, rtol, False, res.wall, math.nan, int(res.stats.get("nsteps", 0)),
                      int(res.stats.get("nfevals", 0)), *([math.nan] * 2), -1, -1, *([math.nan] * 4),
                      f"no reference: {str(exc)[:100]}")
            self.rows.append(row)
            return row
        row = Row(sweep, case.label, method, rtol, res.ok, res.wall, math.nan, int(res.stats.get("nsteps", 0)),
                  int(res.stats.get("nfevals", 0)), math.nan, math.nan, -1, len(ref_times), math.nan, math.nan,
                  math.nan, math.nan, res.note)
        if res.ok and res.x is not None and abs(res.t[-1] - case.horizon) < 1e-9:
            xT = res.x[-1]
            row.err_state = float(np.max(np.abs(xT - ref.x[-1])))
            row.err_energy = abs(self.energy(case, xT) - self.energy(case, ref.x[-1]))
            row.err_state_rigid = float(np.max(np.abs(xT - rigid.x[-1])))
            row.err_energy_rigid = abs(self.energy(case, xT) - self.energy(case, rigid.x[-1]))
            times = self.impact_times(case, res)
            row.impacts = len(times)
            row.err_impact_time = _time_error(times, ref_times)
            row.err_impact_time_rigid = _time_error(times, rigid.rigid_impact_times)
            if lsoda_wall and math.isfinite(lsoda_wall):
                row.ratio_to_lsoda = res.wall / lsoda_wall
        elif res.ok:
            row.ok, row.note = False, f"stopped at t = {res.t[-1]:.4g} s"
        self.rows.append(row)
        if self.progress:
            self.progress(len(self.rows))
        return row

    def impact_times(self, case: Case, res: Result) -> list[float]:
        if res.rigid_impact_times is not None:
            return res.rigid_impact_times
        params = self.model.parameters(case.settings)
        integ = Integrator(self.model, params, SolverOptions())
        tr = Trajectory(res.t, res.x, np.reshape(res.impulse, (len(res.t), -1)))
        return [im.t for im in ImpactFinder(integ).find(tr)]

    # -- sweeps ---------------------------------------------------------------------------------------
    def plan(self) -> list[tuple[str, Case, list[str], list[float]]]:
        q = self.quick
        tols = [1e-6, 1e-9] if q else [1e-4, 1e-6, 1e-8, 1e-10, 1e-12]
        h = 1.0 if q else 2.0
        every = self.methods.names()
        casadi = ["cvodes-bdf5", "cvodes-bdf2", "idas", "scipy-LSODA", "rigid-events"]
        plan = [("tolerance", Case(0.8, horizon=h), (["cvodes-bdf5", "idas", "scipy-LSODA", "rigid-events",
                                                        "rk4-fixed", "cvodes-adams"] if q else every), tols)]
        if not q:
            # chi = 0.3 sticks from t ~ 0.32 s on, where plain integrators crawl (see the sticking cost table):
            # its horizon stops before, at 0.3 s, after the first three impacts
            plan += [("tolerance", Case(1.0, horizon=h), casadi, tols),
                     ("tolerance", Case(0.3, horizon=0.3), casadi, tols)]
        for k in ((1e6, 1e12) if q else (1e6, 1e9, 1e12)):
            # quick leaves out fixed-step RK4 here: at k = 1e6 it needs ~2e6 steps (13 s) per second
            plan.append(("stiffness", Case(0.8, k=k, horizon=h),
                         ["cvodes-bdf5", "scipy-LSODA"] + ([] if q else ["rk4-fixed"]),
                         [1e-8] if q else [1e-6, 1e-8, 1e-10]))
        if not q:
            # fixed-step RK4 needs a switch wider than its step: at k = 1e6 with r = 1e7 (r v / omega0 ~ 1e3)
            plan.append(("stiffness", Case(0.8, k=1e6, r=1e7, horizon=h), ["cvodes-bdf5", "scipy-LSODA", "rk4-fixed"],
                         [1e-6, 1e-8, 1e-10]))
        for r in ((1e6, 1e10) if q else (1e6, 1e8, 1e10, 1e12, 1e14)):
            plan.append(("steepness", Case(0.8, r=r, horizon=h), ["cvodes-bdf5"], [1e-10]))
        return plan

    def count(self) -> int:
        return sum(len(m) * len(t) + (len(t) if "scipy-LSODA" not in m else 0) for _, _, m, t in self.plan())

    def run(self) -> list[Row]:
        for sweep, case, methods, tols in self.plan():
            for rtol in tols:
                lsoda = self.measure(sweep, case, "scipy-LSODA", rtol, None) if "scipy-LSODA" in methods else None
                base = lsoda.wall if lsoda is not None and lsoda.ok else None
                if lsoda is not None and base:
                    lsoda.ratio_to_lsoda = 1.0
                for m in methods:
                    if m != "scipy-LSODA":
                        self.measure(sweep, case, m, rtol, base)
        return self.rows


def _time_error(times: list[float], ref: list[float]) -> float:
    if not times or not ref:
        return math.nan
    n = min(len(times), len(ref))
    return float(np.max(np.abs(np.array(times[:n]) - np.array(ref[:n]))))


def sticking_cost(quick: bool) -> list[dict]:
    """issue 8: cost of the low-chi runs (sticking mode) next to chi = 0.8, same horizon."""
    from selfimpact.runtime.simulate import simulate

    out = []
    T = 2.0 if quick else 20.0
    for chi, sticking in ((0.8, True), (0.4, True), (0.2, True), (1e-3, True), (0.4, False)):
        t0 = time.perf_counter()
        try:
            run = simulate("paper", {"chi": chi}, t_end=min(T, 3.0) if not sticking else T, sticking=sticking,
                           impacts=False)
            status, reached, steps = "ok", float(run.trajectory.t[-1]), run.trajectory.stats.get("nsteps", 0)
            handovers, sticks = len(run.handovers), sum(p.mode.endswith("stick") for p in run.phases)
        except Exception as exc:
            run = getattr(exc, "run", None)
            status = f"failed: {str(exc)[:100]}"
            reached = float(run.trajectory.t[-1]) if run else 0.0
            steps = run.trajectory.stats.get("nsteps", 0) if run else 0
            handovers = sticks = 0
        out.append({"chi": chi, "sticking_mode": sticking, "horizon": min(T, 3.0) if not sticking else T,
                    "reached": reached, "wall": time.perf_counter() - t0, "steps": int(steps),
                    "stick_phases": int(sticks), "rigid_handovers": int(handovers), "status": status})
    return out


def write(rows: list[Row], extra: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(asdict(rows[0])))
        w.writeheader()
        for r in rows:
            w.writerow(asdict(r))
    from selfimpact.runtime.results import _clean

    data = _clean({"rows": [asdict(r) for r in rows], **extra})
    (out / "results.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
