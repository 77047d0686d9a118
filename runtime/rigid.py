"""Event-driven rigid-impact mode: the k -> infinity reference for the compliant model.

Built only from the scene's generated Functions (no SymPy): the mass matrix M(q) is the Jacobian of
the implicit residual with respect to the accelerations (exact, the residual is linear in them); the
contact-free accelerations come from the residual with the contact torque removed.

Three pieces, with e = d(delta)/dq = (-1, 1) the impact direction (delta = theta2 - theta1 - phi_s):

- free flight: M a = Q - h without contact, until delta crosses 0 closing (event located to
  |delta| < 1e-14 rad by Newton steps on re-integrations);
- impact (Newton's law): v+ = v- - (1 + chi) I (e^T v-) M^-1 e, I = 1/(e^T M^-1 e), so
  e^T v+ = -chi e^T v-; the impulse is internal, so the angular momentum about the hip is unchanged,
  and the energy lost is I (1 - chi^2) (e^T v-)^2 / 2 >= 0;
- sticking: when an impact leaves less than ``stick_speed`` of opening speed while the free motion
  presses the knee into the stopper, the last impact is made plastic and the links move as one body:
  a = a_free + M^-1 e lambda with lambda chosen so that e^T a = 0; the stopper then carries the torque
  T_s = I e^T a_free >= 0. The links separate when T_s falls through zero (never adhesive).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .impacts import Impact
from .integrate import IntegrationError, Integrator, SolverOptions, Trajectory, _ChunkFailed
from .model import Model, Parameters, SettingError

STICK_SPEED = 1e-5   # rad/s: below this opening speed after an impact, with the knee pressed in, stick
EVENT_TOL = 1e-14    # rad (gap) or N m (sticking torque) at a located event


@dataclass(frozen=True)
class Phase:
    """A stretch of one mode: 'free' flight or 'stick' (links locked at the stopper). Times in s."""

    mode: str
    t0: float
    t1: float
    energy0: float   # J at the start and the end of the phase
    energy1: float


@dataclass
class RigidRun:
    """The rigid-mode result: samples (grid plus both sides of each event), impacts, phases."""

    trajectory: Trajectory
    impacts: list[Impact] = field(default_factory=list)
    phases: list[Phase] = field(default_factory=list)


class RigidModel:
    """Free flight, impact map and sticking of a scene, as CasADi Functions of x (fixed parameters)."""

    def __init__(self, model: Model, params: Parameters, chi: float | None = None, u=None):
        if not model.stopper:
            raise SettingError(f"scene {model.scene!r} has no stopper: the rigid-impact mode needs one")
        self.model, self.params = model, params
        self.chi = float(params.values.get("chi") if chi is None else chi)
        if not (0 <= self.chi <= 1):
            raise SettingError(f"chi = {self.chi!r}: allowed 0 <= chi <= 1")
        self.phi_s = params.values["phi_s"]
        x = ca.SX.sym("x", 4)
        a = ca.SX.sym("a", 2)
        free_values = {**params.values, "k": 0.0, "c": 0.0}
        exact = "k" in model.free and ("c" in model.free or params.values.get("c", 0.0) == 0.0)
        p = ca.DM([free_values[n] for n in model.free] if exact else list(params.vector))
        uargs = [ca.DM(list(np.zeros(len(model.inputs)) if u is None else u))] if model.inputs else []
        res = model.function("dae_res")(x, ca.vertcat(x[2], x[3], a), *uargs, p)[2:]
        mass = ca.jacobian(res, a)
        bias = ca.substitute(res, a, ca.DM.zeros(2))           # h - Q
        if not exact:
            # k is baked: take the compliant contact out again. Exact while delta < 0 (where the rigid
            # mode lives); past contact the difference of two large torques is noise, so events must
            # be caught at the samples, which they are.
            if not model.has("contact_torque"):
                raise SettingError(f"scene {model.scene!r}: with k baked the rigid mode needs the "
                                   "contact_torque output (add it to the scene's outputs)")
            torque = model.function("contact_torque")(x, p)
            bias = bias + ca.vertcat(torque, -torque)          # Q_contact = (T, -T) = -T e
        e = ca.DM([-1.0, 1.0])
        a_free = -ca.solve(mass, bias)
        minv_e = ca.solve(mass, e)
        inertia = 1.0 / ca.dot(e, minv_e)
        stick_torque = inertia * ca.dot(e, a_free)
        a_stick = a_free - minv_e * stick_torque
        delta = x[1] - x[0] - self.phi_s
        f_free = ca.vertcat(x[2], x[3], a_free)
        f_stick = ca.vertcat(x[2], x[3], a_stick)
        self.free_rhs = ca.Function("free", [x], [f_free])
        self.stick_rhs = ca.Function("stick", [x], [f_stick])
        self.gap = ca.Function("gap", [x], [delta, ca.jacobian(delta, x) @ f_free])
        self.torque = ca.Function("stick_torque", [x], [stick_torque, ca.jacobian(stick_torque, x) @ f_stick])
        self.inertia = ca.Function("inertia", [x], [inertia])
        self.minv_e = ca.Function("minv_e", [x], [minv_e])
        self.energy = model.function("energy") if model.has("energy") else None
        self.momentum = model.function("angular_momentum") if model.has("angular_momentum") else None
        self._p = list(params.vector)

    def impact(self, x: np.ndarray, chi: float) -> tuple[np.ndarray, float]:
        """Post-impact state and impulse [N m s] for restitution chi (Newton's law along M^-1 e)."""
        v_rel = x[3] - x[2]
        inertia = float(self.inertia(x))
        impulse = (1.0 + chi) * inertia * v_rel
        dv = -impulse * np.array(self.minv_e(x)).ravel()
        return np.concatenate([x[:2], x[2:] + dv]), impulse

    def momentum_of(self, x: np.ndarray) -> float:
        return float(self.momentum(x, self._p)) if self.momentum is not None else float("nan")

    def energy_of(self, x: np.ndarray) -> float:
        return float(self.energy(x, self._p)) if self.energy is not None else float("nan")


class RigidSimulator:
    """Integrates the rigid mode with CVODES between events; see the module docstring."""

    def __init__(self, model: Model, params: Parameters, options: SolverOptions | None = None,
                 chi: float | None = None, stick_speed: float = STICK_SPEED, max_events: int = 1_000_000,
                 u=None):
        self.rm = RigidModel(model, params, chi, u)
        options = options or SolverOptions()
        if options.solver != "cvodes":
            options = SolverOptions(**{**options.__dict__, "solver": "cvodes"})
        self.options = options.check()
        self.free = Integrator(model, params, self.options, rhs=self.rm.free_rhs)
        self.stick = Integrator(model, params, self.options, rhs=self.rm.stick_rhs)
        self.stick_speed = stick_speed
        self.max_events = max_events

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None, until_separation: bool = False) -> RigidRun:
        """Integrate to t_end (or, with ``until_separation``, to the end of the first sticking phase)."""
        x = np.asarray(x0, dtype=float)
        rm = self.rm
        ts, xs = [t0], [x.copy()]
        impacts: list[Impact] = []
        phases: list[Phase] = []
        mode = self._initial_mode(x)
        phase_t0, phase_e0 = t0, rm.energy_of(x)
        stats = {"nsteps": 0, "nfevals": 0, "netfails": 0, "nncfails": 0, "events": 0}
        start = time.perf_counter()
        t = t0
        o = self.options
        while t < t_end - 1e-15:
            span = min(o.chunk, t_end - t)
            n = max(1, math.ceil(span / o.dt_out - 1e-9))
            integ = self.free if mode == "free" else self.stick
            try:
                xf, _, st = integ.sample(x, span, n)
            except _ChunkFailed as exc:
                self._fail(t, x, t + span, exc.at(t), ts, xs, stats, start, impacts, phases)
            for k in ("nsteps", "nfevals", "netfails", "nncfails"):
                stats[k] += st.get(k, 0)
            grid = t + span * np.arange(1, n + 1) / n
            hit = self._first_event(mode, x, xf, span / n)
            if hit is None:
                ts += list(grid)
                xs += list(xf)
                t, x = grid[-1], xf[-1]
                if progress is not None:
                    progress(t)
                continue
            k = hit
            ta, xa = (t, x) if k == 0 else (grid[k - 1], xf[k - 1])
            # samples up to ta are kept; the event lies in (ta, grid[k]]
            ts += list(grid[:k])
            xs += list(xf[:k])
            te, xe = self._locate(mode, integ, ta, xa, grid[k])
            ts.append(te)
            xs.append(xe.copy())
            stats["events"] += 1
            if stats["events"] > self.max_events:
                self._fail(te, xe, te, f"more than {self.max_events} events (an accumulation the sticking "
                           "switch did not catch)", ts, xs, stats, start, impacts, phases)
            phases.append(Phase(mode, phase_t0, te, phase_e0, rm.energy_of(xe)))
            if mode == "free":
                x, mode = self._impact(te, xe, impacts)
            else:
                x, mode = xe, "free"
            phase_t0, phase_e0 = te, rm.energy_of(x)
            ts.append(te)
            xs.append(x.copy())
            t = te
            if until_separation and phases[-1].mode == "stick":
                break
        phases.append(Phase(mode, phase_t0, t, phase_e0, rm.energy_of(x)))
        traj = Trajectory(np.array(ts), np.array(xs), None, stats, time.perf_counter() - start)
        return RigidRun(traj, impacts, phases)

    def _initial_mode(self, x: np.ndarray) -> str:
        delta, _ = (float(v) for v in self.rm.gap(x))
        if delta > 1e-12:
            raise SettingError(f"initial state {tuple(x)}: penetration theta2 - theta1 - phi_s = {delta:.3g} rad; "
                               "the rigid mode needs delta <= 0")
        v_rel = x[3] - x[2]
        pressing = float(self.rm.torque(x)[0]) > 0
        return "stick" if (delta > -1e-12 and abs(v_rel) < self.stick_speed and pressing) else "free"

    def _first_event(self, mode: str, x: np.ndarray, xf: np.ndarray, h: float) -> int | None:
        """Index of the first sample past an event: the gap turns positive (free flight) or the sticking
        torque negative. In free flight a gap that rises above zero and falls back between two samples
        is caught from the cubic through the samples' gaps and rates."""
        f = self.rm.gap if mode == "free" else self.rm.torque
        both = np.vstack([x, xf])
        g, d = (np.array(v).ravel() for v in f.map(len(both))(both.T))
        if mode != "free":
            below = np.nonzero(g[1:] < 0)[0]
            return int(below[0]) if len(below) else None
        for k in range(1, len(g)):
            if g[k] > 0:
                return k - 1
            if d[k - 1] > 0 > d[k] and _cubic_max(g[k - 1], g[k], d[k - 1] * h, d[k] * h) > 0:
                return k - 1
        return None

    def _locate(self, mode, integ, ta, xa, tb):
        """Event time and state in (ta, tb]: secant/Newton steps on re-integrations from (ta, xa)."""
        f = self.rm.gap if mode == "free" else self.rm.torque
        g0, d0 = (float(v) for v in f(xa))
        lo, hi = ta, tb
        te = ta - g0 / d0 if d0 != 0 and lo < ta - g0 / d0 < hi else 0.5 * (lo + hi)
        xe = xa
        for _ in range(40):
            xe = integ.sample(xa, te - ta, 1)[0][-1] if te > ta else xa
            g, d = (float(v) for v in f(xe))
            before = (g <= 0) if mode == "free" else (g >= 0)
            if before:
                lo = te
            else:
                hi = te
            if abs(g) < EVENT_TOL or hi - lo < 1e-15 * max(1.0, abs(hi)):
                break
            step = te - g / d if d != 0 else None
            te = step if step is not None and lo < step < hi else 0.5 * (lo + hi)
        if mode == "free":
            # the state just before contact: if the last iterate overshot, step back to the bracket's low end
            if float(self.rm.gap(xe)[0]) > EVENT_TOL:
                xe = integ.sample(xa, lo - ta, 1)[0][-1] if lo > ta else xa
                te = lo
        return te, xe

    def _impact(self, te: float, xe: np.ndarray, impacts: list[Impact]):
        rm = self.rm
        v_before = xe[3] - xe[2]
        chi = rm.chi
        x_plus, impulse = rm.impact(xe, chi)
        mode = "free"
        if abs(x_plus[3] - x_plus[2]) < self.stick_speed and float(rm.torque(x_plus)[0]) > 0:
            x_plus, impulse = rm.impact(xe, 0.0)     # end the accumulation: plastic, then stick
            mode = "stick"
        v_after = x_plus[3] - x_plus[2]
        impacts.append(Impact(
            t=float(te), duration=0.0, theta1=float(xe[0]), theta2=float(xe[1]),
            v_before=float(v_before), v_after=float(v_after),
            chi=float(-v_after / v_before) if v_before else float("nan"),
            energy_lost=rm.energy_of(xe) - rm.energy_of(x_plus), impulse=float(impulse), max_penetration=0.0,
            momentum_change=rm.momentum_of(x_plus) - rm.momentum_of(xe)))
        return x_plus, mode

    def _fail(self, t, x, t_next, reason, ts, xs, stats, start, impacts, phases):
        from .integrate import Failure

        failure = Failure(t, np.asarray(x).copy(), t_next, reason)
        traj = Trajectory(np.array(ts), np.array(xs), None, stats, time.perf_counter() - start, failure)
        err = IntegrationError(failure, traj)
        err.rigid = RigidRun(traj, impacts, phases)
        raise err


def _cubic_max(g0: float, g1: float, d0: float, d1: float, n: int = 64) -> float:
    """Largest value on [0, 1] of the cubic Hermite with end values g0, g1 and end slopes d0, d1
    (slopes per unit interval: rates times the interval length)."""
    s = np.linspace(0.0, 1.0, n)
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return float(np.max(h00 * g0 + h10 * d0 + h01 * g1 + h11 * d1))
