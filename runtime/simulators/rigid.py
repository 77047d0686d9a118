"""The event-driven rigid mode: the k -> infinity reference for the compliant model, for any set of stoppers.

Between events the chain moves with a set S of its contacts locked (``runtime.mechanics``: S empty is free
flight, M a = f), integrated by CVODES or IDAS (the caller's solver). The events, located to 1e-14 by Newton steps
on re-integrations (``runtime.events``), are

- a free contact's gap rising through zero (closing): an impact. The touching contacts (gap within
  ``TOUCH`` of zero, the locked ones among them) take impulses from Newton's law per contact, simultaneous
  impacts as an LCP in stages (``Mechanics.impact``); the impulses are internal, so the angular momentum about
  the hip is unchanged;
- a locked contact's torque lambda falling through zero: a release (the set left locked is the acceleration
  LCP's answer over the others).

Sticking: when an impact leaves touching contacts with less than ``resting_speed`` of opening speed while the free
motion presses them in (the acceleration LCP), those are made plastic (the impact re-solved with chi = 0 there)
and locked. That ends the accumulation of ever smaller impacts a chatter would be.
"""

from __future__ import annotations

import math

import numpy as np

from .. import events
from ..contact import START_PENETRATION, cached
from ..errors import SettingError
from ..integrate import Integrator, SolverFailure, SolverOptions, next_chunk, uniform
from ..mechanics import LockedSet
from ..plant import Plant
from ..result import Impact, Recorder, SimResult
from .base import register

#: rad/s: an impact leaving less opening speed than this, with the contact pressed in, is made plastic and locked
RESTING_SPEED = 1e-5
#: rad: a contact whose gap is within this of zero at an impact is touching and takes part in it
TOUCH = 1e-12
MAX_EVENTS = 1_000_000
#: output intervals: the shortest integrator call after an event (below it the calls' overhead dominates)
MIN_CHUNK = 8
#: the call after an event spans at least this many times the time since the previous event
CHUNK_FACTOR = 2.0


@register("rigid", ("cvodes", "idas"))
class RigidSimulator:
    """Integrates the rigid mode between events; see the module docstring.

    ``chi``: one restitution for every stopper, or one per stopper (default each stopper's nominal one);
    ``adaptive_chunk``: shorten the integrator calls after events (False: every call spans ``options.chunk``)."""

    mode = "rigid"

    def __init__(self, plant: Plant, options: SolverOptions | None = None, chi=None,
                 resting_speed: float = RESTING_SPEED, max_events: int = MAX_EVENTS, adaptive_chunk: bool = True):
        if not plant.contacts:
            raise SettingError(f"scene {plant.model.scene!r} has no stopper: the rigid-impact mode needs one")
        self.plant, self.mech = plant, plant.mechanics
        self.chi = plant.restitutions(chi)
        self.options = (options or SolverOptions()).check()
        self.resting_speed, self.max_events, self.adaptive_chunk = resting_speed, max_events, adaptive_chunk
        self._integrators: dict = {}

    def describe(self) -> dict:
        """What runs: the method and the solver the phases are integrated with."""
        return {"simulator": "rigid", "solver": self.options.solver, "contacts": len(self.mech.contacts)}

    def integrator(self, S: tuple[int, ...]) -> Integrator:
        """The integrator of the locked set S (free flight for S = ())."""
        return cached(self._integrators, S, lambda: Integrator(self.plant.model, self.plant.params, self.options,
                                                               rhs=self.mech.locked(S).rhs))

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None, until_separation: bool = False,
            clear: float | None = None) -> SimResult:
        """Integrate to t_end (or, with ``until_separation``, until every contact locked is released; with
        ``clear`` too, in free flight, until the first sample where every gap is below -clear [rad]). Phases are
        'free' and 'stick' (``Phase.locked`` names the locked contacts); raises IntegrationError carrying the
        partial result."""
        x, S = self._start(np.asarray(x0, dtype=float))
        rec = Recorder(t0, x, 0, False, _mode(S), self.mech.energy, locked=self._names(S))
        y = self.mech.lock(x, S)
        if not np.array_equal(y, x):    # resting on its stoppers: a rate below resting_speed removed, as at an event
            rec.set_state(y)
        rec.stats["events"] = 0
        o = self.options
        # seconds per integrator call: o.chunk, shortened after a bounce to about twice the time since the previous
        # event and doubled after each call without an event. The part of a call past an event is thrown away, and
        # with events every ~0.15 s a full 0.5 s chunk wasted most of the work (chi = 0.8, 20 s: 95.7k CVODES steps
        # with fixed 0.5 s chunks)
        chunk, last_event = o.chunk, t0
        while rec.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            t, x = rec.t, rec.x
            grid = next_chunk(t, t0, t_end, o.dt_out, chunk)
            span, n = uniform(t, grid)
            integ, locked = self.integrator(S), self.mech.locked(S)
            try:
                xf, _, st = integ.sample(x, span, n)
            except SolverFailure as exc:
                rec.fail(t, x, t + span, exc.at(t))
            hit = events.first_event(locked, x, xf, span / n)
            if until_separation and clear is not None and not S:
                away = self._clear(xf[:hit[0]] if hit is not None else xf, clear)
                if away is not None:
                    rec.take_samples(grid[:away + 1], xf[:away + 1], st)
                    break
            if hit is None:
                rec.take_samples(grid, xf, st)
                rec.tick(progress)
                if n > 1 and self.adaptive_chunk:
                    chunk = min(o.chunk, 2 * chunk)
                continue
            k, which = hit
            rec.take_samples(grid[:k], xf[:k], st)   # samples before the event; it lies in (rec.t, grid[k]]
            te, xe, kind = self._locate(locked, integ, rec, grid[k], which)
            rec.extend([te], [xe])
            rec.stats["events"] += 1
            if rec.stats["events"] > self.max_events:
                rec.fail(te, xe, te, f"more than {self.max_events} events (an accumulation the sticking switch did "
                         "not catch)")
            # after a bounce the next call spans a power of two times MIN_CHUNK output intervals, about CHUNK_FACTOR
            # times the time since the previous event: few distinct call lengths, so the cached integrators are
            # reused (building one costs ~3 ms)
            n_want = max(MIN_CHUNK, CHUNK_FACTOR * (te - last_event) / o.dt_out)
            short = min(o.chunk, MIN_CHUNK * 2 ** math.ceil(math.log2(n_want / MIN_CHUNK)) * o.dt_out)
            last_event = te
            new_S, x_plus = self._event(kind, S, te, xe, rec)
            if new_S is None:      # a graze: no impact, free flight goes on from the located state
                rec.tick(progress)
                continue
            rec.switch_mode(_mode(new_S), x_plus, locked=self._names(new_S))
            # sticking, and the swing after a separation, last: short calls there cost restarts (chi = 0.001)
            bounce = kind[0] == "impact" and not new_S and not S
            chunk = short if bounce and self.adaptive_chunk else o.chunk
            left_locked, S = bool(S) and not new_S, new_S
            if until_separation and left_locked:
                break
            rec.tick(progress)
        return rec.result()

    def _clear(self, xs: np.ndarray, clear: float) -> int | None:
        """The first of the samples xs where every gap is below -clear, or None."""
        if not len(xs):
            return None
        gaps = np.column_stack([c.gaps(xs)[:, 0] for c in self.plant.contacts])
        away = np.nonzero(np.all(gaps < -clear, axis=1))[0]
        return int(away[0]) if len(away) else None

    # -- events ------------------------------------------------------------------------------------------

    def _locate(self, locked: LockedSet, integ, rec: Recorder, tb: float, which: list[tuple[int, tuple | None]]):
        """The earliest of the events ``which`` in (rec.t, tb]: time, state and (kind, index) with kind 'impact' (a
        gap closing) or 'release' (a locked torque falling through zero)."""
        te, xe, k = events.earliest(locked, integ, rec.t, rec.x, tb, which)
        return te, xe, ("impact" if locked.rising[k] else "release", k)

    def _event(self, kind, S: tuple[int, ...], te: float, xe: np.ndarray, rec: Recorder):
        """The new locked set and the state after the event (None, None: a graze, nothing happens)."""
        what, k = kind
        mech = self.mech
        if what == "release":
            rest = tuple(i for i in S if i != k)
            return self._lockable(xe, rest), xe
        rate = mech.at(xe)[1]
        if rate[k] <= 0:
            # not closing: a graze (the gap's cubic peaked at ~0 between samples) or a state resting on the stopper
            # read a few ulps inside by rounding. Resting and pressed, the contact locks (a relative speed below
            # resting_speed removed); else free flight goes on
            new_S = self._lockable(xe, S + (k,))
            if k not in new_S:
                return None, None
            return new_S, mech.lock(xe, new_S)
        return self._impact(te, xe, S, k, rec)

    def _lockable(self, x: np.ndarray, candidates) -> tuple[int, ...]:
        """Of the candidates, those at rest on their stoppers (slower than ``resting_speed``) that the free motion
        presses in (sorted)."""
        gap, rate = self.mech.at(x)[:2]
        resting = [i for i in candidates if gap[i] > -TOUCH and abs(rate[i]) < self.resting_speed]
        return tuple(sorted(self.mech.pressed(x, resting)))

    def _impact(self, te: float, xe: np.ndarray, S: tuple[int, ...], k: int, rec: Recorder):
        """Newton's law over the touching contacts (the closing one k among them); those left at rest and pressed
        in are made plastic and lock."""
        mech = self.mech
        gap = mech.at(xe)[0]
        active = sorted(set(np.nonzero(gap > -TOUCH)[0].tolist()) | set(S) | {k})
        try:
            jump = mech.impact(xe, active, self.chi)
            new_S = self._lockable(jump.x, active)
            if new_S:
                chi = self.chi.copy()
                chi[list(new_S)] = 0.0
                jump = mech.impact(xe, active, chi)
        except ValueError as exc:
            rec.fail(te, xe, te, f"the impact of the {', '.join(mech.names[i] for i in active)} stoppers has no "
                     f"solution: {exc}")
        self._record(te, xe, jump, active, rec)
        # a locked contact keeps no rate: one the others' impulses opened slowly (it took none, so the plastic
        # re-solve left its rate) would drift off its stopper while carrying lambda
        return new_S, mech.lock(jump.x, new_S) if new_S else jump.x

    def _record(self, te, xe, jump, active, rec: Recorder) -> None:
        """One Impact per contact that closed and took an impulse (a touching contact the others' impulses open
        takes none and has no impact); the energy lost is shared by the contacts' parts of the kinetic energy
        their impulses removed (``Jump.lost``), which sum to the whole."""
        mech = self.mech
        v_after = mech.at(jump.x)[1]
        hit = [i for i in active if jump.impulse[i] > 0 and jump.closing[i] > 0]
        lost = mech.energy(xe) - mech.energy(jump.x)
        dH = mech.momentum(jump.x) - mech.momentum(xe)
        total = float(np.sum(jump.lost))
        for i in hit:
            rec.impacts.append(Impact(
                t=float(te), duration=0.0, angles=tuple(float(a) for a in xe[:mech.nq]), inertia=mech.inertia(xe, i),
                v_before=float(jump.closing[i]), v_after=float(v_after[i]),
                chi=-float(v_after[i]) / float(jump.closing[i]) + 0.0,   # + 0.0: a plastic impact reads 0, not -0
                energy_lost=lost if len(hit) == 1 else (lost * float(jump.lost[i]) / total if total else 0.0),
                impulse=float(jump.impulse[i]), max_penetration=0.0, momentum_change=dH, contact=mech.names[i]))

    def _start(self, x: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        """The start moved onto the stoppers it is a rounding's width inside, and the contacts locked there."""
        for c, g in zip(self.mech.contacts, self.mech.at(x)[0]):
            if g > START_PENETRATION:
                raise SettingError(f"initial state {tuple(float(v) for v in x)}: penetration of the {c.name} "
                                   f"stopper {g:.3g} rad; the rigid mode needs every gap <= {START_PENETRATION:g}")
        x = self.mech.project(x)
        return x, self._lockable(x, range(self.mech.at(x)[0].size))

    def _names(self, S: tuple[int, ...]) -> tuple[str, ...]:
        return tuple(self.mech.names[i] for i in S)


def _mode(S: tuple[int, ...]) -> str:
    return "stick" if S else "free"
