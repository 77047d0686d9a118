"""Work-precision of the rigid-impact mode (issue 16): the runtime's rigid mode (CVODES between events) at a few
rtol, the generated C step (runtime.cstep, fixed h, RK4 with in-step events) at a few h, and a scipy event-driven
rigid baseline (solve_ivp with terminal events, DOP853 and LSODA) on the same generated model functions.

Paper scene, x0 = (-1, -1, 0, 0), 20 s, chi = 0.8 and 0.3. Error: the state at the horizon (max abs over the four
components, rad and rad/s) and the impact times (worst |dt| over the reference's impacts closing faster than
0.05 rad/s, each matched to the nearest impact of the run) against a tight reference (scipy DOP853, rtol 1e-13),
whose own floor is shown by the runtime rigid mode at rtol 1e-13. CPU time (time.process_time), median of 3, in
one process; the model is loaded once. The ratio of each row is the scipy baseline's CPU time at the row's error
(DOP853's work-precision curve interpolated in log-log on the state error; ``~`` marks an extrapolation) over the
row's CPU time. Run: ``python -m selfimpact.bench.rigid [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from selfimpact.runtime.cbuild import CModel
from selfimpact.runtime.cstep import CStep
from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.plant import Plant
from selfimpact.runtime.simulators.rigid import RESTING_SPEED, RigidSimulator
from selfimpact.runtime.simulate import simulate

SCENE = "paper"
T_END = 20.0
VMIN = 0.05        # rad/s: impacts faster than this are compared
REF_RTOL = 1e-13
HORIZON = {0.3: 2.0}   # s, per chi (default T_END); see rigid_ratios
TIME_LIMIT = 30.0  # s CPU per scipy run (LSODA at rtol 1e-12 crawled without end here)


def _fast(f):
    """The compiled C function ``f`` (a cbuild.CFunction, p bound) called on one state through its own ctypes
    buffers, without CFunction's checks and copies: y -> a list of the outputs."""
    fn, pointers, x, out = f._fn, f._pointers, f._buffers[f._slots[0]], f._out

    def call(y):
        x[:] = y
        fn(*pointers)
        return out.tolist()

    return call


class ScipyRigid:
    """Event-driven rigid model with scipy's solve_ivp: free flight M a = f until the gap closes (terminal event,
    rising), Newton's impact law along M^-1 e, sticking when an impact leaves less than ``resting_speed`` with the
    links pressed (as the runtime rigid mode), separation where the sticking torque falls through zero. The right-hand
    side is the scene's compiled C (mass_matrix, forcing, knee_gap, knee_direction) through ctypes."""

    def __init__(self, model: Model, chi: float, resting_speed: float = RESTING_SPEED):
        params = model.parameters({"chi": chi})
        self.c = CModel(model.scene, params.vector)
        self.chi, self.resting_speed = chi, resting_speed
        self._M, self._f = _fast(self.c.function("mass_matrix")), _fast(self.c.function("forcing"))
        self._gap, self._e = _fast(self.c.function("knee_gap")), _fast(self.c.function("knee_direction"))
        self.deadline = math.inf

    def _parts(self, y):
        m11, m12, m21, m22 = self._M(y)
        f1, f2 = self._f(y)
        det = m11 * m22 - m12 * m21
        a1, a2 = (m22 * f1 - m12 * f2) / det, (m11 * f2 - m21 * f1) / det
        e1, e2 = self._e(y)
        b1, b2 = (m22 * e1 - m12 * e2) / det, (m11 * e2 - m21 * e1) / det      # M^-1 e
        inertia = 1.0 / (e1 * b1 + e2 * b2)
        return a1, a2, b1, b2, inertia * (e1 * a1 + e2 * a2), inertia

    def _check(self):
        if time.process_time() > self.deadline:
            raise RuntimeError(f"gave up after {TIME_LIMIT:g} s CPU")

    def free_rhs(self, t, y):
        m11, m12, m21, m22 = self._M(y)
        f1, f2 = self._f(y)
        det = m11 * m22 - m12 * m21
        return [y[2], y[3], (m22 * f1 - m12 * f2) / det, (m11 * f2 - m21 * f1) / det]

    def stick_rhs(self, t, y):
        a1, a2, b1, b2, ts, _ = self._parts(y)
        return [y[2], y[3], a1 - b1 * ts, a2 - b2 * ts]

    def impact(self, y, chi):
        _, _, b1, b2, _, inertia = self._parts(y)
        rate = self._gap(y)[1]
        p = (1.0 + chi) * inertia * rate
        return np.array([y[0], y[1], y[2] - p * b1, y[3] - p * b2])

    def run(self, x0, t_end: float, method: str, rtol: float, atol: float):
        """(final state, [(t, v_before)], number of solve_ivp calls)."""
        from scipy.integrate import solve_ivp

        def gap_event(t, y):
            self._check()
            return self._gap(y)[0]

        def torque_event(t, y):
            self._check()
            return self._parts(y)[4]

        gap_event.terminal, gap_event.direction = True, 1.0
        torque_event.terminal, torque_event.direction = True, -1.0
        self.deadline = time.process_time() + TIME_LIMIT
        t, y, mode = 0.0, np.asarray(x0, dtype=float), "free"
        impacts, calls = [], 0
        while t < t_end:
            rhs, event = (self.free_rhs, gap_event) if mode == "free" else (self.stick_rhs, torque_event)
            sol = solve_ivp(rhs, (t, t_end), y, method=method, rtol=rtol, atol=atol, events=event)
            calls += 1
            if sol.status == -1:
                raise RuntimeError(f"scipy {method} failed at t = {sol.t[-1]}: {sol.message}")
            if sol.status == 0:
                return sol.y[:, -1], impacts, calls
            t, y = float(sol.t_events[0][0]), sol.y_events[0][0]
            if mode == "stick":
                mode, y = "free", self._open(y)
                continue
            rate = self._gap(y)[1]
            yp = self.impact(y, self.chi)
            if abs(self._gap(yp)[1]) < self.resting_speed and self._parts(yp)[4] > 0:
                yp, mode = self.impact(y, 0.0), "stick"
            impacts.append((t, rate))
            y = yp if mode == "stick" else self._open(yp)
        return y, impacts, calls

    def _open(self, y):
        """y with the gap set to -1e-15 rad if it reads more (rounding, or brentq's root on the far side): a
        free flight that starts at g >= 0 never sees the sign change of its next impact and passes through
        the stopper (measured: at chi = 0.3 the bounces of a chatter cascade were lost so)."""
        g = self._gap(y)[0]
        if g > -1e-15:
            y = np.array(y, dtype=float)
            y[1] -= (g + 1e-15) / self._e(y)[1]
        return y


def _cpu(fn, repeats: int):
    """Median CPU time [s] of ``repeats`` calls and the last result (one call when it takes over 3 s)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
        if times[0] > 3.0:
            break
    return statistics.median(times), out


def impact_time_error(ref: list, impacts: list) -> float:
    """Worst |t - t_ref| [s] over the reference's impacts closing faster than VMIN, each matched to the run's
    nearest impact."""
    ts = np.array([t for t, _ in impacts])
    worst = 0.0
    for t, v in ref:
        if v > VMIN and len(ts):
            worst = max(worst, float(np.min(np.abs(ts - t))))
    return worst if len(ts) else math.inf


def _loglog(points: list[tuple[float, float]], err: float) -> tuple[float, bool]:
    """CPU time at ``err`` on the work-precision curve ``points`` [(error, cpu)], interpolated in log-log
    (the curve made monotone: the cheapest run at least as accurate); (value, extrapolated)."""
    pts = sorted((e, c) for e, c in points if e > 0 and math.isfinite(e))
    if len(pts) < 2:
        return math.nan, True
    le = np.log([e for e, _ in pts])
    lc = np.log([c for _, c in pts])
    lc = np.maximum.accumulate(lc[::-1])[::-1]   # smaller error never cheaper
    x = math.log(err)
    if x < le[0] or x > le[-1]:
        i = 0 if x < le[0] else len(le) - 2
        slope = (lc[i + 1] - lc[i]) / (le[i + 1] - le[i]) if le[i + 1] != le[i] else 0.0
        return math.exp(lc[i] + slope * (x - le[i])), True
    return math.exp(np.interp(x, le, lc)), False


def rigid_ratios(quick: bool, chis: tuple[float, ...] | None = None) -> list[dict]:
    """Rows: method, chi, setting, cpu_s, error (state at the horizon), impact_dt, impacts, ratio (scipy DOP853's
    CPU time at equal state error over the row's), extrapolated. ``quick``: 2 s, fewer settings, one repeat."""
    model = Model.load(SCENE)
    x0 = model.initial_state
    repeats = 1 if quick else 3
    chis = chis or ((0.8,) if quick else (0.8, 0.3))
    rtols_scipy = (1e-8, 1e-10, 1e-12) if quick else (1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
    rtols_rigid = (1e-8, 1e-10) if quick else (1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
    hs = (1e-3, 1e-4) if quick else (1e-3, 5e-4, 2e-4, 1e-4, 5e-5)    # t_end / h whole: the last sample is t_end
    rows: list[dict] = []
    for chi in chis:
        # chi = 0.3 over 20 s does not converge: which bounce of a chatter cascade ends it (resting_speed) changes
        # with the tolerance and the runs part (O(1) state differences at 20 s between rtol 1e-8 and 1e-13)
        t_end = 2.0 if quick else HORIZON.get(chi, T_END)
        sp = ScipyRigid(model, chi)
        x_ref, imp_ref, _ = sp.run(x0, t_end, "DOP853", REF_RTOL, REF_RTOL * 1e-2)
        found = []

        def add(method, setting, cpu, x, impacts, note=""):
            found.append({"method": method, "chi": chi, "t_end": t_end, "setting": setting, "cpu_s": cpu,
                          "error": float(np.max(np.abs(np.asarray(x) - x_ref))),
                          "impact_dt": impact_time_error(imp_ref, impacts), "impacts": len(impacts), "note": note})

        for method in ("DOP853", "LSODA"):
            for rtol in rtols_scipy if method == "DOP853" else [r for r in rtols_scipy if r >= 1e-10]:
                try:
                    cpu, (x, imps, _) = _cpu(lambda: sp.run(x0, t_end, method, rtol, rtol * 1e-2), repeats)
                except (RuntimeError, ValueError) as exc:   # ValueError: scipy's brentq on an event
                    found.append({"method": f"scipy-{method}", "chi": chi, "t_end": t_end, "setting": f"rtol {rtol:g}",
                                  "cpu_s": math.nan, "error": math.nan, "impact_dt": math.nan, "impacts": 0,
                                  "note": str(exc)[:80]})
                    continue
                add(f"scipy-{method}", f"rtol {rtol:g}", cpu, x, imps)
        for rtol in (*rtols_rigid, REF_RTOL):
            opts = SolverOptions(rtol=rtol, atol=rtol * 1e-2)
            cpu, run = _cpu(lambda: simulate(model, {"chi": chi}, t_end=t_end, mode="rigid", options=opts),
                            repeats if rtol != REF_RTOL else 1)
            add("runtime-rigid", f"rtol {rtol:g}", cpu, run.trajectory.x[-1],
                [(im.t, im.v_before) for im in run.impacts], "reference floor" if rtol == REF_RTOL else "")
        for rtol in rtols_rigid if not quick else ():
            # the schedule of integrator calls before issue 16 (every call a full options.chunk)
            opts = SolverOptions(rtol=rtol, atol=rtol * 1e-2)
            sim = RigidSimulator(Plant(model, model.parameters({"chi": chi})), opts, adaptive_chunk=False)
            cpu, res = _cpu(lambda: sim.run(x0, t_end), repeats)
            add("rigid-fixed-chunk", f"rtol {rtol:g}", cpu, res.trajectory.x[-1],
                [(im.t, im.v_before) for im in res.impacts], "RigidSimulator.run only")
        for rtol in rtols_rigid if not quick else ():
            opts = SolverOptions(rtol=rtol, atol=rtol * 1e-2)
            sim = RigidSimulator(Plant(model, model.parameters({"chi": chi})), opts)
            cpu, res = _cpu(lambda: sim.run(x0, t_end), repeats)
            add("rigid-adaptive", f"rtol {rtol:g}", cpu, res.trajectory.x[-1],
                [(im.t, im.v_before) for im in res.impacts], "RigidSimulator.run only")
        for h in hs:
            # the rigid mode run by the generated C step: the whole simulate (outputs and checks included)
            opts = SolverOptions(solver="cstep", step=h)
            cpu, run = _cpu(lambda: simulate(model, {"chi": chi}, t_end=t_end, mode="rigid", options=opts), repeats)
            add("runtime-rigid-cstep", f"h {h:g}", cpu, run.trajectory.x[-1],
                [(im.t, im.v_before) for im in run.impacts], "simulate(mode='rigid', solver 'cstep')")
        cs = CStep(SCENE, "double")
        cs.set(chi=chi)
        for h in hs:
            cpu, (_, xs, imps) = _cpu(lambda: cs.run(x0, t_end, h), repeats)
            add("cstep", f"h {h:g}", cpu, xs[-1], [(im.t, im.v_before) for im in imps])
        curve = [(r["error"], r["cpu_s"]) for r in found if r["method"] == "scipy-DOP853" and math.isfinite(r["cpu_s"])]
        for r in found:
            at, extra = _loglog(curve, r["error"]) if r["error"] > 0 else (math.nan, True)
            r["ratio"], r["extrapolated"] = at / r["cpu_s"], extra
        rows += found
    return rows


def bounds(chi: float = 0.8, rtol: float = 1e-10) -> dict:
    """What the CVODES rigid mode's time is made of (paper scene, 20 s): CPU per CVODES step, per integrator call
    and per CasADi Function call from Python, and the calls and steps per event of one run."""
    from selfimpact.runtime.integrate import _Stderr

    model = Model.load(SCENE)
    sim = RigidSimulator(Plant(model, model.parameters({"chi": chi})), SolverOptions(rtol=rtol, atol=rtol * 1e-2))
    x0 = model.initial_state

    def per(fn, reps):
        fn()
        t0 = time.process_time()
        for _ in range(reps):
            out = fn()
        return (time.process_time() - t0) / reps, out

    c, (_, _, st) = per(lambda: sim.free.sample(x0, 0.2, 1), 20)
    out = {"us_per_step": c / st["nsteps"] * 1e6, "steps_per_s_of_flight": st["nsteps"] / 0.2}
    out["us_per_short_call"] = per(lambda: sim.free.sample(x0, 1e-9, 1), 1000)[0] * 1e6
    F = sim.free._function(1, x0, 1e-9)
    out["us_bare_casadi_integrator_call"] = per(lambda: F(x0=x0, p=1e-9), 1000)[0] * 1e6
    out["us_stats"] = per(F.stats, 1000)[0] * 1e6

    def capture():
        with _Stderr():
            pass

    out["us_stderr_capture"] = per(capture, 1000)[0] * 1e6
    out["us_casadi_function_from_python"] = per(lambda: sim.mech.at(x0), 2000)[0] * 1e6
    counts = {"calls": 0, "steps": 0}
    sample = sim.free.sample

    def counted(x, span, n):
        res = sample(x, span, n)
        counts["calls"] += 1
        counts["steps"] += res[2]["nsteps"]
        return res

    sim.free.sample = counted
    t0 = time.process_time()
    run = sim.run(x0, T_END)
    out["run_cpu_s"] = time.process_time() - t0
    events = run.trajectory.stats["events"]
    out.update(events=events, free_calls_per_event=counts["calls"] / events, free_steps=counts["steps"],
               steps_per_event=counts["steps"] / events,
               cvodes_step_share_s=counts["steps"] * out["us_per_step"] * 1e-6)
    return out


def table(rows: list[dict]) -> str:
    out = ["| chi | t_end s | method | setting | CPU s | state error at horizon | impact dt [s] | impacts | "
           "scipy DOP853 CPU at equal error / CPU | note |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = "" if not math.isfinite(r["ratio"]) else f"{'~' if r['extrapolated'] else ''}{r['ratio']:.2f}"
        out.append(f"| {r['chi']:g} | {r['t_end']:g} | {r['method']} | {r['setting']} | {r['cpu_s']:.4f} | "
                   f"{r['error']:.2e} | {r['impact_dt']:.2e} | {r['impacts']} | {ratio} | {r['note']} |")
    return "\n".join(out)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 s, chi = 0.8, fewer settings, one repeat")
    ap.add_argument("--chi", type=float, action="append", help="chi values (default 0.8 and 0.3)")
    a = ap.parse_args(argv)
    print(table(rigid_ratios(a.quick, tuple(a.chi) if a.chi else None)))
    if not a.quick:
        print("\nWhat the CVODES rigid mode's time is made of (chi = 0.8, rtol 1e-10, 20 s):")
        for key, value in bounds().items():
            print(f"- {key}: {value:.4g}")


if __name__ == "__main__":
    main()
