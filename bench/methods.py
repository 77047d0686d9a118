"""The integrators compared by ``selfimpact bench``, each as ``run(case, rtol) -> Result``.

All integrate the ``paper`` scene from the paper's initial condition over ``case.horizon`` seconds
with outputs every 1 ms and the contact impulse P = int T dt alongside (it locates impacts on the
grid). Timing covers the integration only, median of ``repeats``.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from selfimpact.runtime.cbuild import CModel
from selfimpact.runtime.integrate import Integrator, SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.plant import Plant
from selfimpact.runtime.result import IntegrationError
from selfimpact.runtime.simulators.rigid import RigidSimulator

DT_OUT = 1e-3


@dataclass(frozen=True)
class Case:
    chi: float = 0.8
    k: float = 1e12
    r: float = 1e10
    horizon: float = 2.0

    @property
    def settings(self) -> dict:
        return {"chi": self.chi, "k": self.k, "r": self.r}

    @property
    def label(self) -> str:
        return f"chi={self.chi:g} k={self.k:g} r={self.r:g}"


@dataclass
class Result:
    method: str
    rtol: float
    ok: bool
    wall: float = math.nan
    t: np.ndarray | None = None
    x: np.ndarray | None = None
    impulse: np.ndarray | None = None
    stats: dict = field(default_factory=dict)
    note: str = ""
    rigid_impact_times: list[float] | None = None


def _timed(fn, repeats: int):
    """Median wall time of ``repeats`` calls (one call when it takes over 5 s: the ratio is then stable)."""
    walls, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        if walls[0] > 5.0:
            break
    return out, statistics.median(walls)


class Methods:
    """Every method on one model; scipy's right-hand side is the compiled generated C."""

    def __init__(self, model: Model, repeats: int = 3, time_limit: float = 60.0):
        self.model, self.repeats, self.time_limit = model, repeats, time_limit
        self._c: dict[tuple, CModel] = {}

    def names(self) -> list[str]:
        return ["cvodes-bdf5", "cvodes-bdf2", "cvodes-adams", "idas", "rk4-fixed", "scipy-Radau", "scipy-BDF",
                "scipy-LSODA", "rigid-events"]

    def run(self, name: str, case: Case, rtol: float) -> Result:
        try:
            if name.startswith("cvodes") or name == "idas":
                return self._casadi(name, case, rtol)
            if name == "rk4-fixed":
                return self._rk4(case, rtol)
            if name.startswith("scipy"):
                return self._scipy(name.split("-")[1], case, rtol)
            if name == "rigid-events":
                return self._rigid(case, rtol)
        except Exception as exc:  # a failing method is a result, reported with its reason
            return Result(name, rtol, False, note=f"{type(exc).__name__}: {str(exc)[:200]}")
        raise ValueError(f"method {name!r}: allowed {', '.join(self.names())}")

    def _casadi(self, name: str, case: Case, rtol: float) -> Result:
        opts = {"cvodes-bdf5": {}, "cvodes-bdf2": {"max_order": 2}, "cvodes-adams": {"method": "adams"},
                "idas": {"solver": "idas"}}[name]
        options = SolverOptions(rtol=rtol, atol=rtol * 1e-2, dt_out=DT_OUT, max_num_steps=100_000, **opts)
        params = self.model.parameters(case.settings)
        integ = Integrator(self.model, params, options)
        try:
            res, wall = _timed(lambda: integ.run(self.model.initial_state, case.horizon), self.repeats)
        except IntegrationError as exc:
            p = exc.partial
            return Result(name, rtol, False, t=p.t, x=p.x, impulse=p.impulse, stats=p.stats,
                          note=f"failed at t = {exc.failure.t:.4g} s: {exc.failure.reason[:120]}")
        tr = res.trajectory
        return Result(name, rtol, True, wall, tr.t, tr.x, tr.impulse, tr.stats)

    def _rk4(self, case: Case, rtol: float) -> Result:
        """Fixed-step RK4, the step set by the tolerance through contact: the local error of RK4 on the
        contact oscillation is ~(h omega0)^5 / 120, so h omega0 = (120 rtol)^(1/5), capped at 2.5 (stability)."""
        params = self.model.parameters(case.settings)
        omega0 = math.sqrt(case.k / self.model.inertia(params.values))
        h = min((120 * rtol) ** 0.2, 2.5) / omega0
        steps = case.horizon / h
        if steps > 2e7:
            return Result("rk4-fixed", rtol, False, note=f"not run: stability and accuracy through contact need "
                          f"h = {h:.2g} s, i.e. {steps:.2g} steps for {case.horizon:g} s")
        per = max(1, int(math.ceil(DT_OUT / h)))
        x = ca.SX.sym("x", 4)
        p = list(params.vector)
        dae = {"x": x, "ode": self.model.function("ode")(x, p),
               "quad": self.model.function("contact_torque")(x, p)}
        n = int(round(case.horizon / DT_OUT))
        # casadi 3.8's rk plugin spreads number_of_finite_elements over the whole horizon (at least one per
        # output interval), so the total is passed (measured on x' = -x: 10 outputs x 10 elements took 10 steps)
        F = ca.integrator("F", "rk", dae, 0.0, list(DT_OUT * np.arange(1, n + 1)),
                          {"number_of_finite_elements": per * n})
        out, wall = _timed(lambda: F(x0=self.model.initial_state), self.repeats)
        xs = np.vstack([self.model.initial_state, np.array(out["xf"]).T])
        q = np.concatenate([[0.0], np.array(out["qf"]).ravel()])
        ok = bool(np.all(np.isfinite(xs)))
        return Result("rk4-fixed", rtol, ok, wall, DT_OUT * np.arange(n + 1), xs, q,
                      {"nsteps": per * n, "nfevals": 4 * per * n}, "" if ok else "non-finite state (unstable)")

    def _cmodel(self, case: Case) -> CModel:
        params = self.model.parameters(case.settings)
        key = params.vector
        if key not in self._c:
            self._c[key] = CModel(self.model.scene, params.vector)
        return self._c[key]

    def _scipy(self, method: str, case: Case, rtol: float) -> Result:
        from scipy.integrate import solve_ivp

        c = self._cmodel(case)
        deadline = [0.0]
        nfev = [0]

        def rhs(t, y):
            nfev[0] += 1
            if nfev[0] % 2000 == 0 and time.perf_counter() > deadline[0]:
                raise TimeoutError(f"gave up after {self.time_limit:g} s ({nfev[0]} RHS evaluations)")
            out = np.empty(5)
            out[:4] = c.ode(y[:4])
            out[4] = c.contact_torque(y[:4])
            return out

        def jac(t, y):
            J = np.zeros((5, 5))
            J[:4, :4] = c.jac(y[:4])
            return J

        n = int(round(case.horizon / DT_OUT))
        t_eval = DT_OUT * np.arange(n + 1)
        y0 = np.concatenate([self.model.initial_state, [0.0]])
        kwargs = {"jac": jac} if method in ("Radau", "BDF", "LSODA") else {}

        def solve():
            nfev[0] = 0
            deadline[0] = time.perf_counter() + self.time_limit
            return solve_ivp(rhs, (0.0, case.horizon), y0, method=method, t_eval=t_eval, rtol=rtol,
                             atol=rtol * 1e-2, **kwargs)

        try:
            sol, wall = _timed(solve, self.repeats)
        except TimeoutError as exc:
            return Result(f"scipy-{method}", rtol, False, note=str(exc))
        stats = {"nsteps": int(getattr(sol, "nfev", 0)), "nfevals": int(sol.nfev), "njev": int(sol.njev)}
        if sol.status != 0:
            return Result(f"scipy-{method}", rtol, False, stats=stats, note=f"solver status {sol.status}: "
                          f"{sol.message}")
        return Result(f"scipy-{method}", rtol, True, wall, sol.t, sol.y[:4].T, sol.y[4], stats)

    def _rigid(self, case: Case, rtol: float) -> Result:
        params = self.model.parameters(case.settings)
        sim = RigidSimulator(Plant(self.model, params), SolverOptions(rtol=rtol, atol=rtol * 1e-2, dt_out=DT_OUT))
        rr, wall = _timed(lambda: sim.run(self.model.initial_state, case.horizon), self.repeats)
        tr = rr.trajectory
        return Result("rigid-events", rtol, True, wall, tr.t, tr.x, None, tr.stats,
                      rigid_impact_times=[im.t for im in rr.impacts])
