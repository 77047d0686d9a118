"""Compliant runs with a sticking mode: every chi at k = 1e12 without the integrator crawling.

For chi below ~0.6 a stopper chatters and then sticks: it carries the links' relative load at a static
penetration of ~1e-14 rad (tens of ulps of theta), and plain CVODES crawls (measured on the paper's knee at
chi = 0.4: 2.5M steps for 3 s; at chi = 0.2: CV_TOO_MUCH_WORK at t = 1.17 s after 5.9M steps).

Here the compliant model runs as usual until, at an output sample, some contacts are in contact (gap > 0, contact
law k delta + c delta' > 0), slower than ``LOCK_SPEED`` and pressed in by the free motion (the acceleration LCP of
``runtime.mechanics``). Those are locked (the rigid model's constrained dynamics, their torques lambda as the
outputs) until one of the torques falls through zero or another contact closes, located to 1e-14; the compliant
model resumes from that state (the locked contacts on their stoppers, at rest relative to them).

Bookkeeping at the switch into sticking: the remaining relative speeds are removed by a plastic impulse along
M^-1 E (angular momentum unchanged; kinetic energy below I delta'^2 / 2 per contact lost, delta' below
``LOCK_SPEED``), the penetrations are set to zero (their elastic energy k delta^2 / 2 lost). Both are reported per
switch; nothing is gained anywhere.

Chatter cascades are handed to the rigid mode (the registry's, with the caller's solver) until every contact it
locked is released, or, having locked none, every contact is CASCADE_GAP clear. Each compliant call is planned by
a look-ahead of the free flight (RK4, every contact open) that finds the next impact: the call ends an output
interval after it, or sooner, so that a cascade after it cannot reach its slow end inside the call; an impact that
will close slower than its contact's handover speed, min(BAND_SPEED, 10 omega0 / r), is the rigid mode's, from
the last sample before it. Below that speed the switch smears the impact (NUMERICS trap 3) and CVODES crawls
through the ones after it (measured on the paper's knee at chi = 0.6 over 20 s: 26 cascades, 6.4 s CPU when each
was found by the integrator's failure, 1.5-2.5 s handed over before their slow impacts, the energy at 20 s within
1.3e-8 J of the rigid reference, where it was 1.1e-6 J). A cascade the look-ahead misses is still handed over when
the compliant integrator cannot afford it (``CASCADE_BUDGET``; ``_recover``).
"""

from __future__ import annotations

import math

import numpy as np

from .. import events
from ..bracket import cubic_root
from ..checks import BAND_SPEED, SHARP_WARN
from ..errors import SettingError
from ..integrate import Integrator, SolverFailure, SolverOptions, next_chunk, uniform
from ..plant import Plant
from ..result import STAT_KEYS, Failure, IntegrationError, ModeSwitch, Phase, Recorder, SimResult, Stretch
from .base import register, select
from .rigid import RESTING_SPEED, TOUCH

LOCK_SPEED = 1e-3   # rad/s; measured: the loss I v^2/2 at the switch is then < 4e-11 J
CASCADE_BUDGET = 5_000    # compliant steps per output interval before a chatter cascade is handed over
# a failure counts as a chatter cascade only near a stopper and slow; measured at the 62 handovers of
# chi = 0.2..0.6 over 20 s: |delta| <= 1.1e-5 rad, |delta'| <= 0.058 rad/s at the last good sample
CASCADE_GAP = 1e-3        # rad
CASCADE_SPEED = 0.5       # rad/s
#: a cascade is handed over before its next impact would close slower than HANDOVER_SHARPNESS omega0 / r (the
#: switch's own speed, NUMERICS trap 3; ``checks.SHARP_WARN``), and never above ``checks.BAND_SPEED``
HANDOVER_SHARPNESS = SHARP_WARN
#: a cascade predicted to need more impacts than this from its handover to the lock speed is handed over
HANDOVER_BOUNCES = 2
#: s: the step of the free-flight look-ahead that finds the next impact (RK4; omega h ~ 0.02 on the paper's swing)
AHEAD_STEP = 2e-3
#: the look-ahead's largest gap acceleration times this bounds a cascade's
AHEAD_MARGIN = 2.0
#: a contact's impacts are instants when they last less than this part of an output interval (k = 1e12 on the
#: paper's knee: 2.4e-8 s, 2.4e-5 of 1 ms)
INSTANT = 1e-3
#: rad: a contact lying on its stopper has left it once its look-ahead gap is below -LEFT
LEFT = 1e-9


@register("sticking", ("cvodes", "idas"))
class StickingSimulator:
    """Compliant integration (CVODES or IDAS) with the rigid sticking mode; see the module docstring.

    ``run`` returns a SimResult whose phases are 'compliant', 'stick', 'rigid-free' and 'rigid-stick', whose
    switches are the entries into sticking ('stick', one per contact locked) and the cascades handed to the rigid
    mode ('handover'), and whose impacts are those of the handovers (the compliant ones are measured afterwards by
    ``impacts.ImpactFinder`` on ``measurer``)."""

    mode = "compliant"

    def __init__(self, plant: Plant, options: SolverOptions | None = None, lock_speed: float = LOCK_SPEED):
        self.options = (options or SolverOptions()).check()
        model, params = plant.model, plant.params
        budget = min(self.options.max_num_steps, CASCADE_BUDGET)
        self.compliant = Integrator(model, params, SolverOptions(**{**self.options.__dict__, "max_num_steps": budget}),
                                    u=plant.u)
        # the cascades it is handed end as the compliant model's own sticking does: a bounce closing slower than
        # lock_speed is made plastic (leaving less than chi lock_speed), not followed down its accumulation; the
        # rigid mode's own RESTING_SPEED is the floor
        chi = plant.restitutions()
        resting = max(RESTING_SPEED, float(np.min(chi)) * lock_speed) if len(chi) else RESTING_SPEED
        self.rigid = select("rigid", self.options.solver)(plant, self.options, resting_speed=resting)
        # the caller's own step budget, for failures that are not chatter cascades (a BDF order cap or a
        # very tight tolerance can need more than CASCADE_BUDGET steps for one ordinary impact)
        self.full = Integrator(model, params, self.options, u=plant.u) if budget < self.options.max_num_steps else None
        #: the integrator the compliant impacts' windows are re-integrated with (the caller's step budget)
        self.measurer = self.full or self.compliant
        self.plant, self.mech, self.contacts = plant, plant.mechanics, plant.contacts
        self.lock_speed = lock_speed

    def describe(self) -> dict:
        return {"simulator": "sticking", "solver": self.options.solver, "contacts": len(self.contacts)}

    def _stick_at(self, xs: np.ndarray, impulse: np.ndarray):
        """(sample, locked set) of the first sample with contacts in contact, pressed by their law, slower than the
        lock speed and pressed in by the free motion; None when there is none. Only samples next to a growth of a
        contact's impulse (its switched torque positive there) can be in contact, so the contacts are probed there
        alone."""
        grew = np.diff(impulse, axis=0, prepend=np.zeros((1, impulse.shape[1]))) > 0   # interval i ends at sample i
        near_each = grew | np.vstack([grew[1:], np.zeros((1, grew.shape[1]), dtype=bool)])
        near = np.nonzero(near_each.any(axis=1))[0]
        if not len(near):
            return None
        sub = xs[near]
        slow = np.zeros((len(near), len(self.contacts)), dtype=bool)
        inside = np.zeros_like(slow)
        for j, c in enumerate(self.contacts):
            delta, rate = c.gaps(sub).T
            law = c.forces(sub, np.zeros_like(sub))[:, 0]
            inside[:, j] = delta > 0
            slow[:, j] = inside[:, j] & (law > 0) & (np.abs(rate) < self.lock_speed)
        for row in np.nonzero(slow.any(axis=1))[0]:
            if np.any(inside[row] & ~slow[row]):
                continue    # another contact is in the middle of an impact: the compliant model finishes it
            candidates = np.nonzero(slow[row])[0].tolist()
            S = tuple(sorted(self.mech.pressed(xs[near[row]], candidates)))
            if S and len(S) == len(candidates):
                return int(near[row]), S
            # a slow contact inside but not pressed by the free motion is leaving its stopper: the compliant model
            # finishes it (locked beside it, the others would leave it penetrating with no force)
        return None

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None) -> SimResult:
        rec = Recorder(t0, np.asarray(x0, dtype=float), len(self.contacts), True, "compliant", self.mech.energy)
        rec.stats["stick_phases"] = 0
        o = self.options
        S: tuple[int, ...] = ()
        while rec.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            t, x = rec.t, rec.x
            chunk = o.chunk
            if not S:
                slow, chunk = self._plan(x)
                if slow is not None:
                    self._cascade(rec, t_end, slow[1], slow[0])
                    rec.tick(progress)
                    continue
            grid = next_chunk(t, t0, t_end, o.dt_out, chunk)
            span, n = uniform(t, grid)
            integ = self.compliant if not S else self.rigid.integrator(S)
            try:
                xf, qf, st = integ.sample(x, span, n)
            except SolverFailure as exc:
                if S:
                    rec.fail(t, x, t + span, exc.at(t))
                self._recover(rec, grid, t_end, exc)
                rec.tick(progress)
                continue
            if not S:
                hit = self._stick_at(xf, qf)
                if hit is None:
                    rec.take_samples(grid, xf, st, qf)
                else:
                    k, S = hit
                    rec.take_samples(grid[:k + 1], xf[:k + 1], st, qf[:k + 1])
                    self._enter_stick(rec, S)
            else:
                S = self._locked_chunk(rec, S, integ, grid, xf, st)
            rec.tick(progress)
        return rec.result()

    def _locked_chunk(self, rec: Recorder, S, integ, grid, xf, st) -> tuple[int, ...]:
        """Take a locked chunk up to its first event (a torque falling through zero, another contact closing);
        at the event the compliant model resumes (returns ())."""
        locked = self.mech.locked(S)
        hit = events.first_event(locked, rec.x, xf, float(grid[0] - rec.t))
        if hit is None:
            rec.take_samples(grid, xf, st)
            return S
        k, which = hit
        rec.take_samples(grid[:k], xf[:k], st)
        # located from the chunk's start alone (no Hermite guess from the sample past it)
        te, xe, _ = events.earliest(locked, integ, rec.t, rec.x, grid[k], [(j, None) for j, _ in which])
        rec.extend([te], [xe])
        rec.switch_mode("compliant")
        return ()

    def _recover(self, rec: Recorder, grid: np.ndarray, t_end: float, exc: SolverFailure | None = None) -> None:
        """A compliant chunk failed: replay it; hand a chatter cascade to the rigid mode, retry anything else
        with the caller's full step budget, and fail (IntegrationError) when that does not get through.

        Where the solver said how far it got (``exc.offset``), the output times before that are integrated again
        in one call (the failed call's own steps) and, when the state there is a chatter cascade, handed over at
        once, without trying the failing interval again from a restart: replaying the chunk interval by interval
        (a restart at every sample) and then that interval burnt the step budget a second time (measured at
        chi = 0.6 over 20 s: 26 cascades, 5.3 s of the run's 8.6 s CPU in this replay). Anything else, and a call
        that does not get as far as the solver said, is replayed as before."""
        t_call = rec.t
        ahead = tuple(g for g in grid - rec.t if g > 1e-15)
        if exc is not None and exc.offset is not None:
            # SUNDIALS prints the scaled time to 6 digits: an output time within 1e-6 of the span before it may
            # not have been reached
            done = [g for g in ahead if g < exc.offset - 1e-6 * ahead[-1]]
            reached = True     # the call's first interval started afresh from rec.x, as a replay's would
            if done:
                try:
                    xf, qf, st = self.compliant.sample(rec.x, done[-1], len(done))
                    rec.take(Stretch(rec.t + np.array(done), xf, qf, st))
                    ahead = ahead[len(done):]
                except SolverFailure:
                    reached = False    # not where the solver said it got: replay as below
            if reached and ahead and self._cascading(rec.x) is not None:
                self._cascade(rec, t_end, exc.at(t_call) + self.compliant.hint(
                    Failure(rec.t, rec.x, rec.t + ahead[0], exc.text)))
                return
        # the cascade budget first, then the caller's full one; either may end on a cascade (the full budget
        # got as far as one at chi 0.5, rtol 1e-12, after the cascade budget failed at a fast impact)
        for integ in (self.compliant, self.full) if self.full is not None else (self.compliant,):
            failure, part = integ.replay(rec.x, rec.t, tuple(g for g in grid - rec.t if g > 1e-15))
            rec.take(part)
            if failure is None:
                return
            if self._cascading(rec.x) is not None:
                self._cascade(rec, t_end, failure.reason + self.compliant.hint(failure))
                return
        rec.fail(failure.t, failure.x, failure.t_next, failure.reason + " -- not a chatter cascade (no stopper is "
                 "slow at its limit), so not handed to the rigid mode" + self.compliant.hint(failure))

    def _plan(self, x: np.ndarray) -> tuple[tuple[int, str] | None, float]:
        """The next compliant call from x: (handover, seconds). A look-ahead of the free flight (RK4 at
        AHEAD_STEP, every contact open) finds the next impact; the call ends an output interval after it, so that
        each impact of a chatter cascade starts a call of its own. An impact that will close slower than its
        contact's handover speed is the rigid mode's: the call ends on the last sample before it, and from that
        sample (contact, reason) hands the cascade over (the compliant model would resolve it with a smeared
        switch, and CVODES crawl through the slower ones after it). Inside a contact: one output interval."""
        o = self.options
        gap, rate = self.mech.at(x)[:2]
        if np.any(gap > 0):
            return None, o.dt_out
        n = max(1, math.ceil(o.chunk / AHEAD_STEP))
        G, R = self.mech.ahead(x, AHEAD_STEP, n)
        G, R = np.vstack([gap, G]), np.vstack([rate, R])
        # a contact lying on its stopper (at the start, just released) brings no impact until it has left it: the
        # sticking switch takes it at the samples while it stays
        for j in np.nonzero((np.abs(gap) <= TOUCH) & (np.abs(rate) < self.lock_speed))[0]:
            left = np.nonzero(G[:, j] < -LEFT)[0]
            G[:left[0] if len(left) else len(G), j] = -np.inf
        rows = np.nonzero(np.any(G[1:] > 0, axis=1))[0]
        if not len(rows):
            return None, o.chunk
        i = int(rows[0])        # the crossing lies in step i (from row i to row i + 1)
        best = None
        for j in np.nonzero(G[i + 1] > 0)[0]:
            ta, tb = i * AHEAD_STEP, (i + 1) * AHEAD_STEP
            s = cubic_root(ta, tb, G[i, j], G[i + 1, j], R[i, j], R[i + 1, j])
            v = float(np.interp(s, (ta, tb), (R[i, j], R[i + 1, j])))    # the closing speed there
            if best is None or s < best[0]:
                best = (s, v, int(j))
        s, v, j = best
        limit = self._handover_speed(j, x) if self._instant(j, x) else 0.0
        chi = self.contacts[j].restitution(x)
        # a cascade with at most HANDOVER_BOUNCES impacts left before the lock speed ends in the compliant model's
        # own sticking switch within an interval or two (chi <= ~0.1): cheaper than a handover, and no crawl
        if v >= limit or _bounces(v, chi, self.lock_speed) <= HANDOVER_BOUNCES:
            # a chatter cascade after it (impacts chi times slower each, the gap pressed in at most at d) closes
            # below the handover speed no sooner than T = 2 chi (v - limit) / (d (1 - chi)) after it; d: twice the
            # largest gap acceleration along the look-ahead. The call ends before that, at least an interval after
            # the impact, so that no call runs into the slow end of a cascade
            d = AHEAD_MARGIN * float(np.max(np.abs(np.diff(R[:, j])))) / AHEAD_STEP
            reach = 2 * chi * max(v - limit, 0.0) / (d * (1 - chi)) if d > 0 and 0 <= chi < 1 else 0.0
            lo = math.floor(s / o.dt_out) + 1       # output intervals: the call must take the impact in
            hi = max(lo, math.floor(min(o.chunk, s + (reach if math.isfinite(reach) else 0.0)) / o.dt_out))
            return None, _calls(lo, hi) * o.dt_out
        if s >= o.dt_out:
            return None, math.floor(s / o.dt_out) * o.dt_out
        c = self.contacts[j]
        return (j, f"a chatter cascade: the {c.name} stopper, {-gap[j]:.3g} rad open, will close at {v:.3g} rad/s "
                f"in {s:.3g} s, below its handover speed {limit:.3g} rad/s (min({BAND_SPEED:g}, "
                f"{HANDOVER_SHARPNESS:g} omega0 / r))"), o.dt_out

    def _instant(self, j: int, x: np.ndarray) -> bool:
        """Contact j's impacts are instants on the run's time scale (eq 18's duration below INSTANT of an output
        interval): only then is the rigid mode the compliant model's limit, and a cascade handed over before it
        fails (a soft contact's cascade is the compliant model's own)."""
        duration = self.contacts[j].duration(x)
        return bool(math.isfinite(duration) and duration < INSTANT * self.options.dt_out)

    def _handover_speed(self, j: int, x: np.ndarray) -> float:
        """Contact j's handover speed [rad/s]: min(BAND_SPEED, HANDOVER_SHARPNESS omega0 / r), where the switch
        resolves an impact (r v / omega0 >= SHARP_WARN, NUMERICS trap 3)."""
        c = self.contacts[j]
        speed = HANDOVER_SHARPNESS * c.omega0(x) / c.r if c.r > 0 else np.inf
        return float(min(BAND_SPEED, speed)) if np.isfinite(speed) else BAND_SPEED

    def _cascading(self, x: np.ndarray) -> int | None:
        """The contact slow at its stopper (a chatter cascade), or None."""
        gap, rate = self.mech.at(x)[:2]
        near = np.nonzero((np.abs(gap) < CASCADE_GAP) & (np.abs(rate) < CASCADE_SPEED))[0]
        return int(near[np.argmin(np.abs(gap[near]))]) if len(near) else None

    def _cascade(self, rec: Recorder, t_end: float, reason: str, j: int | None = None) -> None:
        """Hand a chatter cascade (of contact j, else the one ``_cascading`` names) to the rigid mode until the
        contacts it locks are released, or, having locked none, every contact is CASCADE_GAP clear of its
        stopper."""
        t, x = rec.t, rec.x
        j = self._cascading(x) if j is None else j
        gap, rate = self.mech.at(x)[:2]
        e0 = self.mech.energy(x)
        start = self._finish_contacts(x, gap, rate)
        try:
            sub = self.rigid.run(start, t_end, t0=t, until_separation=True, clear=CASCADE_GAP)
        except SettingError as exc:     # a start the rigid mode refuses: the cascade cannot be handed over
            rec.fail(t, x, t_end, f"the chatter cascade from t = {t:.9g} s could not be handed to the rigid mode: "
                     f"{exc}")
        except IntegrationError as exc:
            why = exc.failure.reason
            rec.fail(t, x, t_end, why if why.startswith("interrupted") else
                     f"the rigid mode, finishing a chatter cascade from t = {t:.9g} s, failed at "
                     f"t = {exc.failure.t:.9g} s: {why}")
        tr = sub.trajectory
        rec.phases.append(Phase("compliant", rec.phase_t0, t, rec.phase_e0, e0))
        rec.take_samples(tr.t[1:], tr.x[1:], {k: tr.stats.get(k, 0) for k in STAT_KEYS})
        rec.stats["handovers"] = rec.stats.get("handovers", 0) + 1
        rec.impacts += sub.impacts
        rec.phases += [Phase(f"rigid-{p.mode}", p.t0, p.t1, p.energy0, p.energy1, p.locked) for p in sub.phases]
        rec.switches.append(ModeSwitch("handover", t, speed=rate[j], penetration=max(gap[j], 0.0),
                                       energy_lost=e0 - self.mech.energy(start), t_end=float(tr.t[-1]),
                                       impacts=len(sub.impacts), reason=reason, contact=self.contacts[j].name))
        rec.mode, rec.phase_t0, rec.phase_e0 = "compliant", rec.t, self.mech.energy(rec.x)
        rec.locked = ()

    def _finish_contacts(self, x: np.ndarray, gap: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """The contacts in progress finished as rigid impacts at zero penetration: the closing ones with their
        restitution, the opening ones locked at zero rate."""
        y, inside = x, []
        for j in np.argsort([c.joint for c in self.contacts], kind="stable"):
            # proximal first, each gap read after the projections before it: projecting a joint moves the distal
            # links, and with them the next joint's gap (a neighbour pushed inside is projected too)
            if self.contacts[j].gap(y)[0] > 0:
                y = self.contacts[j].project(y)
                inside.append(int(j))
        opening = [j for j in inside if rate[j] <= 0]
        if opening:
            y = self.mech.lock(y, opening)
        if any(rate[j] > 0 for j in inside):
            y, _ = self.mech.impact(y, inside, self.rigid.chi)    # the locked ones held, not turned round
        return y

    def _enter_stick(self, rec: Recorder, S: tuple[int, ...]) -> None:
        """Lock the contacts S: a plastic impulse on their remaining relative speeds, their penetrations set to
        zero; one 'stick' switch per contact, the energy removed shared by each one's kinetic and elastic part."""
        x = rec.x
        gap, rate = self.mech.at(x)[:2]
        locked = self.mech.lock(x, S)
        for j in sorted(S, key=lambda i: self.contacts[i].joint):
            locked = self.contacts[j].project(locked)
        lost = self.mech.energy(x) - self.mech.energy(locked)
        idx = list(S)
        P = self.mech.lock_impulses(x, idx)
        parts = [P[n] * rate[j] / 2 + self.contacts[j].elastic_energy(x) for n, j in enumerate(idx)]
        total = sum(parts)
        for n, j in enumerate(idx):
            rec.switches.append(ModeSwitch("stick", rec.t, speed=rate[j], penetration=gap[j],
                                           energy_lost=lost if len(idx) == 1 else
                                           (lost * parts[n] / total if total else 0.0),
                                           contact=self.contacts[j].name))
        rec.switch_mode("stick", locked, locked=tuple(self.contacts[j].name for j in S))
        rec.stats["stick_phases"] += 1


#: call lengths [output intervals] the planned calls prefer: about 19 % apart, so few distinct integrators are
#: built (one per length, ~0.7 ms each)
LENGTHS = tuple(sorted({round(2 ** (k / 4)) for k in range(48)}))


def _bounces(v: float, chi: float, lock_speed: float) -> float:
    """Impacts of a cascade from closing speed v [rad/s], chi times slower each, until one leaves slower than the
    lock speed: log(v / lock_speed) / log(1 / chi) (0 when plastic; inf when it never ends or chi is unknown)."""
    if not math.isfinite(chi) or chi >= 1:
        return math.inf
    if chi <= 0 or v <= lock_speed:
        return 0.0
    return math.log(v / lock_speed) / math.log(1.0 / chi)


def _calls(lo: int, hi: int) -> int:
    """The longest preferred call length in [lo, hi] output intervals, else lo."""
    fits = [n for n in LENGTHS if lo <= n <= hi]
    return fits[-1] if fits else lo
