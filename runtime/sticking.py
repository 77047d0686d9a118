"""Compliant model with a sticking mode: every chi at k = 1e12 without the integrator crawling.

For chi below ~0.6 the knee chatters and then sticks: the stopper carries the links' relative load
at a static penetration of ~1e-14 rad (tens of ulps of theta), and plain CVODES crawls (measured at
chi = 0.4: 2.5M steps for 3 s; at chi = 0.2: CV_TOO_MUCH_WORK at t = 1.17 s after 5.9M steps).

Here the compliant model runs as usual until, at an output sample, the links are in contact
(gap > 0, contact law k delta + c delta' > 0), their relative speed |delta'| is below
``LOCK_SPEED`` and the free motion presses them together (sticking torque T_s = I e^T a_free > 0).
Then the constrained system of the rigid mode takes over (links locked, one degree of freedom, the
stopper torque T_s as the output), until T_s falls through zero, located to 1e-14 N m; the compliant
model resumes from that state (on the stopper, at rest relative to each other).

Bookkeeping at the switch into sticking: the remaining relative speed is removed by a plastic impact
along M^-1 e (angular momentum unchanged; kinetic energy I delta'^2 / 2 lost, with delta' below
``LOCK_SPEED``), the penetration is set to zero (its elastic energy k delta^2 / 2 lost). Both are
reported per sticking phase; nothing is gained anywhere.
"""

from __future__ import annotations

import numpy as np

from . import events
from .integrate import Integrator, SolverFailure, SolverOptions, next_chunk, uniform
from .model import Model, Parameters
from .result import STAT_KEYS, IntegrationError, ModeSwitch, Phase, Recorder, SimResult
from .rigid import RigidModel, RigidSimulator

LOCK_SPEED = 1e-3   # rad/s; measured: the loss I v^2/2 at the switch is then < 4e-11 J
CASCADE_BUDGET = 5_000    # compliant steps per output interval before a chatter cascade is handed over
# a failure counts as a chatter cascade only near the stopper and slow; measured at the 62 handovers of
# chi = 0.2..0.6 over 20 s: |delta| <= 1.1e-5 rad, |delta'| <= 0.058 rad/s at the last good sample
CASCADE_GAP = 1e-3        # rad
CASCADE_SPEED = 0.5       # rad/s


class StickingSimulator:
    """Compliant integration (CVODES or IDAS) with the rigid sticking mode; see the module docstring.

    ``run`` returns a SimResult whose phases are 'compliant', 'stick', 'rigid-free' and 'rigid-stick', whose
    switches are the entries into sticking ('stick') and the cascades handed to the rigid mode
    ('handover'), and whose impacts are those of the handovers (the compliant ones are measured
    afterwards by ``impacts.ImpactFinder``)."""

    def __init__(self, model: Model, params: Parameters, options: SolverOptions | None = None,
                 lock_speed: float = LOCK_SPEED, u=None):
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
        self.contact = self.rm.contact
        self.lock_speed = lock_speed

    def _stick_index(self, xs: np.ndarray, impulse: np.ndarray) -> int | None:
        """The first sample in contact, pressed by the contact law, slower than the lock speed and pressed
        in by the free motion. Only samples next to a growth of the impulse (the switched torque is positive
        there) can be in contact, so the contact functions are evaluated on those alone."""
        grew = np.diff(impulse[:, 0], prepend=0.0) > 0      # interval i ends at sample i (chunk-relative P)
        near = np.nonzero(grew | np.append(grew[1:], False))[0]
        if not len(near):
            return None
        sub = xs[near]
        delta, rate = self.contact.gaps(sub).T
        law = self.contact.forces(sub, np.zeros_like(sub))[:, 0]
        cand = np.nonzero((delta > 0) & (law > 0) & (np.abs(rate) < self.lock_speed))[0]
        for i in near[cand]:
            if self.rm.pressing(xs[i]):
                return int(i)
        return None

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None) -> SimResult:
        rec = Recorder(t0, np.asarray(x0, dtype=float), 1, True, "compliant", self.rm.energy_of)
        rec.stats["stick_phases"] = 0
        o = self.options
        while rec.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            t, x = rec.t, rec.x
            grid = next_chunk(t, t0, t_end, o.dt_out, o.chunk)
            span, n = uniform(t, grid)
            integ = self.compliant if rec.mode == "compliant" else self.rigid.stick
            try:
                xf, qf, st = integ.sample(x, span, n)
            except SolverFailure as exc:
                if rec.mode != "compliant":
                    rec.fail(t, x, t + span, exc.at(t))
                self._recover(rec, grid, t_end)
                rec.tick(progress)
                continue
            if rec.mode == "compliant":
                k = self._stick_index(xf, qf)
                if k is None:
                    rec.take_samples(grid, xf, st, qf)
                else:
                    rec.take_samples(grid[:k + 1], xf[:k + 1], st, qf[:k + 1])
                    self._enter_stick(rec)
            else:
                torque = np.array(self.rm.torque.map(n)(xf.T)[0]).ravel()
                below = np.nonzero(torque < 0)[0]
                if not len(below):
                    rec.take_samples(grid, xf, st)
                else:
                    k = int(below[0])
                    rec.take_samples(grid[:k], xf[:k], st)
                    te, xe = events.locate(self.rm.torque, integ, rec.t, rec.x, grid[k], rising=False)
                    rec.extend([te], [xe])
                    rec.switch_mode("compliant")
            rec.tick(progress)
        return rec.result()

    def _recover(self, rec: Recorder, grid: np.ndarray, t_end: float) -> None:
        """A compliant chunk failed: replay it; hand a chatter cascade to the rigid mode, retry anything else
        with the caller's full step budget, and fail (IntegrationError) when that does not get through."""
        # the cascade budget first, then the caller's full one; either may end on a cascade (the full budget
        # got as far as one at chi 0.5, rtol 1e-12, after the cascade budget failed at a fast impact)
        for integ in (self.compliant, self.full) if self.full is not None else (self.compliant,):
            failure, part = integ.replay(rec.x, rec.t, tuple(g for g in grid - rec.t if g > 1e-15))
            rec.take(part)
            if failure is None:
                return
            if self._cascade_like(rec.x):
                self._cascade(rec, t_end, failure.reason + self.compliant.hint(failure))
                return
        rec.fail(failure.t, failure.x, failure.t_next, failure.reason + " -- not a chatter cascade (the knee is "
                 "not slow at the stopper), so not handed to the rigid mode" + self.compliant.hint(failure))

    def _cascade_like(self, x: np.ndarray) -> bool:
        gap, rate = self.contact.gap(x)
        return abs(gap) < CASCADE_GAP and abs(rate) < CASCADE_SPEED

    def _cascade(self, rec: Recorder, t_end: float, reason: str) -> None:
        """Hand a chatter cascade to the rigid mode until the links separate after sticking."""
        t, x = rec.t, rec.x
        gap, rate = self.contact.gap(x)
        e0 = self.rm.energy_of(x)
        start = x
        if gap > 0:   # inside a contact: finish it as a rigid impact at zero penetration
            start, _ = self.rm.impact(self.contact.project(x), self.rm.chi if rate > 0 else 0.0)
        try:
            sub = self.rigid.run(start, t_end, t0=t, until_separation=True)
        except IntegrationError as exc:
            reason = exc.failure.reason
            rec.fail(t, x, t_end, reason if reason.startswith("interrupted") else
                     f"the rigid mode, finishing a chatter cascade from t = {t:.9g} s, failed at "
                     f"t = {exc.failure.t:.9g} s: {reason}")
        tr = sub.trajectory
        rec.phases.append(Phase("compliant", rec.phase_t0, t, rec.phase_e0, e0))
        rec.take_samples(tr.t[1:], tr.x[1:], {k: tr.stats.get(k, 0) for k in STAT_KEYS})
        rec.stats["handovers"] = rec.stats.get("handovers", 0) + 1
        rec.impacts += sub.impacts
        rec.phases += [Phase(f"rigid-{p.mode}", p.t0, p.t1, p.energy0, p.energy1) for p in sub.phases]
        rec.switches.append(ModeSwitch("handover", t, speed=rate, penetration=max(gap, 0.0),
                                       energy_lost=e0 - self.rm.energy_of(start), t_end=float(tr.t[-1]),
                                       impacts=len(sub.impacts), reason=reason, contact=self.contact.name))
        rec.mode, rec.phase_t0, rec.phase_e0 = "compliant", rec.t, self.rm.energy_of(rec.x)

    def _enter_stick(self, rec: Recorder) -> None:
        """Lock the links: plastic impact on the remaining relative speed, penetration set to zero."""
        x = rec.x
        gap, rate = self.contact.gap(x)
        locked, _ = self.rm.impact(x, 0.0)
        locked = self.contact.project(locked)
        rec.switches.append(ModeSwitch("stick", rec.t, speed=rate, penetration=gap,
                                       energy_lost=self.rm.energy_of(x) - self.rm.energy_of(locked),
                                       contact=self.contact.name))
        rec.switch_mode("stick", locked)
        rec.stats["stick_phases"] += 1
