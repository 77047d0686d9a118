"""Compliant model with a sticking mode: every chi at k = 1e12 without the integrator crawling.

For chi below ~0.6 the knee chatters and then sticks: the stopper carries the links' relative load
at a static penetration of ~1e-14 rad (tens of ulps of theta), and plain CVODES crawls (measured at
chi = 0.4: 2.5M steps for 3 s; at chi = 0.2: CV_TOO_MUCH_WORK at t = 1.17 s after 5.9M steps).

Here the compliant model runs as usual until, at an output sample, the links are in contact
(delta > 0, contact force k delta + c delta' > 0), their relative speed |delta'| is below
``stick_speed`` and the free motion presses them together (sticking torque T_s = I e^T a_free > 0).
Then the constrained system of the rigid mode takes over (links locked, one degree of freedom, the
stopper torque T_s as the output), until T_s falls through zero, located to 1e-14 N m; the compliant
model resumes from that state (on the stopper, at rest relative to each other).

Bookkeeping at the switch into sticking: the remaining relative speed is removed by a plastic impact
along M^-1 e (angular momentum unchanged; kinetic energy I delta'^2 / 2 lost, with delta' below
``stick_speed``), the penetration is set to zero (its elastic energy k delta^2 / 2 lost). Both are
reported per sticking phase; nothing is gained anywhere.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .integrate import Failure, IntegrationError, Integrator, SolverOptions, Trajectory, _ChunkFailed
from .model import Model, Parameters
from .rigid import Phase, RigidModel, RigidSimulator

STICK_SPEED = 1e-3   # rad/s; measured: the loss I v^2/2 at the switch is then < 4e-11 J
CASCADE_BUDGET = 5_000    # compliant steps per output interval before a chatter cascade is handed over
# a failure counts as a chatter cascade only near the stopper and slow; measured at the 62 handovers of
# chi = 0.2..0.6 over 20 s: |delta| <= 1.1e-5 rad, |delta'| <= 0.058 rad/s at the last good sample
CASCADE_GAP = 1e-3        # rad
CASCADE_SPEED = 0.5       # rad/s


@dataclass(frozen=True)
class Handover:
    """A chatter cascade the compliant integration could not afford, integrated in the rigid mode from
    t0 (the last good compliant sample) to t1 (separation after sticking); ``reason``: the solver's."""

    t0: float
    t1: float
    reason: str
    impacts: int
    penetration: float   # rad, set to zero at the handover
    energy_lost: float   # J, by that projection (the rigid impacts' losses are in the impacts)


@dataclass(frozen=True)
class StickSwitch:
    """What entering a sticking phase removed: relative speed [rad/s], penetration [rad], energy [J]."""

    t: float
    speed: float
    penetration: float
    energy_lost: float


class StickingSimulator:
    """Compliant integration (CVODES or IDAS) with the rigid sticking mode; see the module docstring."""

    def __init__(self, model: Model, params: Parameters, options: SolverOptions | None = None,
                 stick_speed: float = STICK_SPEED, u=None):
        """``u``: the scene's joint torques [N m], held constant over the run."""
        self.options = (options or SolverOptions()).check()
        budget = min(self.options.max_num_steps, CASCADE_BUDGET)
        self.compliant = Integrator(model, params, SolverOptions(**{**self.options.__dict__, "max_num_steps": budget}),
                                    u=u)
        self.rigid = RigidSimulator(model, params, self.options, u=u)
        # the caller's own step budget, for failures that are not chatter cascades (a BDF order cap or a
        # very tight tolerance can need more than CASCADE_BUDGET steps for one ordinary impact)
        self.full = Integrator(model, params, self.options, u=u) if budget < self.options.max_num_steps else None
        self.rm: RigidModel = self.rigid.rm
        self.stick_speed = stick_speed
        v = params.values
        self.k, self.c, self.phi_s = v["k"], v["c"], v["phi_s"]
        self.switches: list[StickSwitch] = []
        self.handovers: list[Handover] = []
        self.rigid_impacts: list = []

    def _stick_index(self, xs: np.ndarray) -> int | None:
        delta = xs[:, 1] - xs[:, 0] - self.phi_s
        rate = xs[:, 3] - xs[:, 2]
        cand = np.nonzero((delta > 0) & (self.k * delta + self.c * rate > 0) & (np.abs(rate) < self.stick_speed))[0]
        for i in cand:
            if float(self.rm.torque(xs[i])[0]) > 0:
                return int(i)
        return None

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None) -> tuple[Trajectory, list[Phase]]:
        x = np.asarray(x0, dtype=float)
        o = self.options
        ts, xs, ps = [t0], [x.copy()], [0.0]
        phases: list[Phase] = []
        stats = dict.fromkeys(("nsteps", "nfevals", "netfails", "nncfails"), 0)
        stats["stick_phases"] = 0
        start = time.perf_counter()
        t, impulse, mode = t0, 0.0, "compliant"
        phase_t0, phase_e0 = t0, self.rm.energy_of(x)
        while t < t_end - 1e-15:
            span = min(o.chunk, t_end - t)
            n = max(1, math.ceil(span / o.dt_out - 1e-9))
            grid = t + span * np.arange(1, n + 1) / n
            integ = self.compliant if mode == "compliant" else self.rigid.stick
            try:
                xf, qf, st = integ.sample(x, span, n)
            except _ChunkFailed as exc:
                if mode != "compliant":
                    self._fail(t, x, t + span, exc.at(t), ts, xs, ps, stats, start, phases)
                failure, part = self.compliant._replay(x, t, tuple(grid - t))
                t, x, impulse = _take(part, t, x, impulse, ts, xs, ps, stats)
                if failure is None:
                    continue
                if not self._cascade_like(x):
                    if self.full is not None:
                        rest = tuple(g for g in grid - t if g > 1e-15)
                        again, part = self.full._replay(x, t, rest)
                        t, x, impulse = _take(part, t, x, impulse, ts, xs, ps, stats)
                        if again is None:
                            continue
                        failure = again
                    failure.reason += (" -- not a chatter cascade (the knee is not slow at the stopper), so "
                                       "not handed to the rigid mode")
                    self._fail(failure.t, failure.x, failure.t_next, failure.reason, ts, xs, ps, stats, start,
                               phases)
                phases.append(Phase("compliant", phase_t0, t, phase_e0, self.rm.energy_of(x)))
                t, x = self._cascade(t, x, t_end, failure.reason, ts, xs, ps, impulse, stats, phases, start)
                phase_t0, phase_e0 = t, self.rm.energy_of(x)
                if progress is not None:
                    progress(t)
                continue
            for key in ("nsteps", "nfevals", "netfails", "nncfails"):
                stats[key] += st.get(key, 0)
            if mode == "compliant":
                qf = impulse + (qf if qf is not None else np.zeros(n))
                k = self._stick_index(xf)
                if k is None:
                    ts += list(grid)
                    xs += list(xf)
                    ps += list(qf)
                    t, x, impulse = grid[-1], xf[-1], qf[-1]
                else:
                    ts += list(grid[:k + 1])
                    xs += list(xf[:k + 1])
                    ps += list(qf[:k + 1])
                    t, impulse = grid[k], qf[k]
                    phases.append(Phase("compliant", phase_t0, t, phase_e0, self.rm.energy_of(xf[k])))
                    x = self._enter_stick(t, xf[k])
                    ts.append(t)
                    xs.append(x.copy())
                    ps.append(impulse)
                    mode, phase_t0, phase_e0 = "stick", t, self.rm.energy_of(x)
                    stats["stick_phases"] += 1
            else:
                torque = np.array(self.rm.torque.map(n)(xf.T)[0]).ravel()
                below = np.nonzero(torque < 0)[0]
                if not len(below):
                    ts += list(grid)
                    xs += list(xf)
                    ps += [impulse] * n
                    t, x = grid[-1], xf[-1]
                else:
                    k = int(below[0])
                    ta, xa = (t, x) if k == 0 else (grid[k - 1], xf[k - 1])
                    ts += list(grid[:k])
                    xs += list(xf[:k])
                    ps += [impulse] * k
                    te, xe = self.rigid._locate("stick", integ, ta, xa, grid[k])
                    ts.append(te)
                    xs.append(xe.copy())
                    ps.append(impulse)
                    phases.append(Phase("stick", phase_t0, te, phase_e0, self.rm.energy_of(xe)))
                    t, x, mode = te, xe, "compliant"
                    phase_t0, phase_e0 = te, self.rm.energy_of(xe)
            if progress is not None:
                progress(t)
        phases.append(Phase(mode, phase_t0, t, phase_e0, self.rm.energy_of(x)))
        traj = Trajectory(np.array(ts), np.array(xs), np.array(ps), stats, time.perf_counter() - start)
        return traj, phases

    def _cascade_like(self, x: np.ndarray) -> bool:
        return abs(x[1] - x[0] - self.phi_s) < CASCADE_GAP and abs(x[3] - x[2]) < CASCADE_SPEED

    def _cascade(self, t, x, t_end, reason, ts, xs, ps, impulse, stats, phases, start):
        """Hand a chatter cascade to the rigid mode until the links separate after sticking."""
        delta = float(x[1] - x[0] - self.phi_s)
        e0 = self.rm.energy_of(x)
        if delta > 0:   # inside a contact: finish it as a rigid impact at zero penetration
            rate = x[3] - x[2]
            y = x.copy()
            y[1] = y[0] + self.phi_s
            x, _ = self.rm.impact(y, self.rigid.rm.chi if rate > 0 else 0.0)
        lost = e0 - self.rm.energy_of(x)
        try:
            rr = self.rigid.run(x, t_end, t0=t, until_separation=True)
        except IntegrationError as exc:
            rr = exc.rigid
            self._fail(t, x, t_end, f"rigid mode after a failed compliant cascade: {exc}", ts, xs, ps, stats,
                       start, phases)
        tr = rr.trajectory
        ts += list(tr.t[1:])
        xs += list(tr.x[1:])
        ps += [impulse] * (len(tr.t) - 1)
        for key in ("nsteps", "nfevals", "netfails", "nncfails"):
            stats[key] += tr.stats.get(key, 0)
        stats["handovers"] = stats.get("handovers", 0) + 1
        self.rigid_impacts += rr.impacts
        phases += [Phase(f"rigid-{p.mode}", p.t0, p.t1, p.energy0, p.energy1) for p in rr.phases]
        self.handovers.append(Handover(t, float(tr.t[-1]), reason, len(rr.impacts), max(delta, 0.0), lost))
        return float(tr.t[-1]), tr.x[-1].copy()

    def _fail(self, t, x, t_next, reason, ts, xs, ps, stats, start, phases):
        failure = Failure(t, np.asarray(x).copy(), t_next, reason)
        traj = Trajectory(np.array(ts), np.array(xs), np.array(ps), stats, time.perf_counter() - start, failure)
        err = IntegrationError(failure, traj)
        err.phases = phases
        raise err from None

    def _enter_stick(self, t: float, x: np.ndarray) -> np.ndarray:
        """Lock the links: plastic impact on the remaining relative speed, penetration set to zero."""
        e_before = self.rm.energy_of(x)
        speed = float(x[3] - x[2])
        delta = float(x[1] - x[0] - self.phi_s)
        locked, _ = self.rm.impact(x, 0.0)
        locked[1] = locked[0] + self.phi_s
        self.switches.append(StickSwitch(t, speed, delta, e_before - self.rm.energy_of(locked)))
        return locked


def _take(part, t, x, impulse, ts, xs, ps, stats):
    """Append a replayed stretch (t, x, impulse, stats) to the run; return the new (t, x, impulse)."""
    pt, px, pq, st = part
    for key in ("nsteps", "nfevals", "netfails", "nncfails"):
        stats[key] += st.get(key, 0)
    if not len(pt):
        return t, x, impulse
    ts += list(pt)
    xs += list(px)
    ps += list(impulse + pq)
    return pt[-1], px[-1], impulse + pq[-1]
