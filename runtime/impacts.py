"""Find and measure the impacts of a compliant run without a nanosecond output grid.

An impact lasts ~1e-8 s, the run is sampled every ~1e-3 s. The contact impulse P(t) = int T dt, integrated with
the state, grows only in contact: an output interval where P grows by more than ``threshold`` holds contact. Such
a window is measured from the run's samples either side of it (``runtime.bracket``); a window that is not a clean
sequence of impacts there is re-integrated from its first sample (same solver and tolerances) on a finer grid,
recursively, down to leaves of at most ``LEAF`` impact durations sampled with ``DENSE`` points per duration. The
start (the gap crossing 0 upwards) and the state there come from the force-free sample before it by Taylor
expansion; the end (the contact law k delta + c delta' back to zero, eq 18) by cubic Hermite interpolation of the
law, the state from the force-free sample after it. chi_eff = -delta'(end) / delta'(start). A contact open at a
leaf's end is followed into the next ``EXTEND`` leaves; one longer than three sub-intervals (links pressed
together) is refined at its ends only and reported as ``sustained``. Each contact is measured on its own impulse.
"""

from __future__ import annotations

import math

import numpy as np

from . import interrupt
from .bracket import Bracket, cubic_root
from .contact import START_PENETRATION, Contact
from .integrate import Integrator, SolverFailure
from .result import Impact, Trajectory

LEAF = 40          # a window shorter than LEAF nominal durations is sampled densely
DENSE = 50         # samples per nominal impact duration in a leaf window
EXTEND = 8         # leaves followed past the end of a leaf in which a contact is still open
SPLIT = 64         # sub-intervals when a window is refined
SUSTAINED = 10     # a contact longer than this many nominal durations is not a single impact
THRESHOLD = 1e-12  # N m s; an impact at relative speed v carries ~(1 + chi) I v ~ 1e-4 v N m s here


class ImpactFinder:
    """Measures each impact of a run made by ``integrator`` (``find``)."""

    def __init__(self, integrator: Integrator, threshold: float = THRESHOLD):
        self.integ = integrator
        m = integrator.model
        #: the nominal impact duration of the contact being measured [s] (eq 18): a chain's, the shortest at the
        #: starts of its flagged windows
        self.duration = math.nan
        self.threshold = threshold
        self.unresolved: list[tuple[float, float, str]] = []   # windows whose re-integration failed
        self._energy = m.function("energy") if m.has("energy") else None
        self._momentum = m.function("angular_momentum") if m.has("angular_momentum") else None
        self._p = list(integrator.params.vector)
        #: per contact its ``Bracket``; None where the scene lacks the mass matrix or ``refine_all`` refines all
        self._brackets: dict[int, Bracket | None] = {}
        self.refine_all = False
        #: impacts measured from the samples ('bracketed') and by refinement ('refined')
        self.counts = {"bracketed": 0, "refined": 0}
        self._run_start = math.nan

    def _bracket(self, j: int, contact: Contact) -> Bracket | None:
        m = self.integ.model
        if not math.isfinite(self.duration):   # called before ``_find`` (tests): the duration at the start
            self.duration = contact.duration(m.initial_state)
        if self.refine_all or not (m.has("mass_matrix") and m.has("forcing")) or not math.isfinite(self.duration):
            return None
        if j not in self._brackets:
            self._brackets[j] = Bracket(self.integ, contact, self.duration, self._energy, self._momentum)
        self._brackets[j].duration = self.duration
        return self._brackets[j]

    def find(self, traj: Trajectory) -> list[Impact]:
        """Every impact of every contact, by start time."""
        if traj.impulse is None:
            return []
        found = []
        for j, contact in enumerate(self.integ.contacts):
            found += self._find(traj, j, contact)
        return sorted(found, key=lambda im: im.t)

    def _find(self, traj: Trajectory, j: int, contact: Contact) -> list[Impact]:
        impulse = traj.impulse[:, j]
        self._run_start = float(traj.t[0])
        leaves: list[tuple] = []
        runs = _runs(np.diff(impulse) > self.threshold)
        self.duration = min(contact.duration(x) for x in [traj.x[i0] for i0, _ in runs] or [traj.x[0]])
        bracket = self._bracket(j, contact)
        others = np.delete(traj.impulse, j, axis=1)
        fast = (bracket.measure_all(traj.t, traj.x, impulse, runs, others) if bracket is not None
                else [None] * len(runs))
        measured = [im for ims in fast if ims is not None for im in ims]
        for (i0, i1), ims in zip(runs, fast):
            interrupt.check()
            if ims is not None:
                continue
            try:
                self._split(j, traj.t[i0], traj.x[i0], traj.t[i1] - traj.t[i0], impulse[i0], leaves)
            except SolverFailure as exc:
                self.unresolved.append((float(traj.t[i0]), float(traj.t[i1]), exc.at(traj.t[i0])))
        events = []
        for idx, leaf in enumerate(leaves):
            interrupt.check()
            nxt = leaves[idx + 1][0] if idx + 1 < len(leaves) else None
            try:
                events += self._leaf_events(j, contact, leaf, nxt)
            except SolverFailure as exc:
                self.unresolved.append((float(leaf[0]), float(leaf[0] + leaf[2]), exc.at(leaf[0])))
        refined = self._pair(contact, events)
        self.counts["bracketed"] += len(measured)
        self.counts["refined"] += len(refined)
        return measured + refined

    def _leaf_events(self, j: int, contact: Contact, leaf: tuple, next_start: float | None) -> list[tuple]:
        """Events of a leaf; a contact still open at its end is followed into up to EXTEND further leaves
        (its last part can carry less impulse than ``threshold`` and so not be flagged by itself)."""
        out, x_end, p_end = self._events(j, contact, *leaf)
        for _ in range(EXTEND):
            t_end = leaf[0] + leaf[2]
            if not (out and out[-1][0] == "peak") or (next_start is not None and abs(next_start - t_end) < 1e-15):
                break
            leaf = (t_end, x_end, leaf[2], p_end)
            more, x_end, p_end = self._events(j, contact, *leaf)
            out += more
        return out

    def _sample(self, j: int, t0: float, x0: np.ndarray, span: float, p0: float, n: int) -> tuple:
        """The run's integrator from (t0, x0) over span at n outputs: times, states and impulse P of contact j,
        each with the start first."""
        xs, ps, _ = self.integ.sample(x0, span, n)
        return t0 + span * np.arange(n + 1) / n, np.vstack([x0, xs]), p0 + np.concatenate([[0.0], ps[:, j]])

    def _split(self, j: int, t0: float, x0: np.ndarray, span: float, p0: float, leaves: list) -> None:
        """Collect leaf windows (t0, x0, span, P0) covering every contact start and end in the window. Of a run
        of more than three contact sub-intervals (sustained contact) only the first and last are refined: a 0.2 s
        sticking phase costs a few leaves, not 1e5 (chatter under load inside it is not resolved)."""
        if span <= LEAF * self.duration:
            leaves.append((t0, x0, span, p0))
            return
        ts, xs, ps = self._sample(j, t0, x0, span, p0, SPLIT)
        for i0, i1 in _runs(np.diff(ps) > self.threshold):
            for a, b in ([(i0, i1)] if i1 - i0 <= 3 else [(i0, i0 + 1), (i1 - 1, i1)]):
                self._split(j, ts[a], xs[a], ts[b] - ts[a], ps[a], leaves)

    def _events(self, j: int, contact: Contact, t0: float, x0: np.ndarray, span: float,
                p0: float) -> tuple[list[tuple], np.ndarray, float]:
        """Contact starts ('start', t, x, P, gap_max) and ends ('end', t, x, P, gap_max) in a leaf,
        with the state and impulse at its end."""
        n = max(8, int(np.ceil(span / self.duration * DENSE)))
        ts, xs, ps = self._sample(j, t0, x0, span, p0, n)
        # scan the gap and the law on every sample; rates and xdot only where a start or an end lies
        delta, force = contact.probe(xs).T
        if t0 == self._run_start and 0 < delta[0] <= START_PENETRATION:
            delta[0] = 0.0      # a start on the stopper (within the start's tolerance): its contact starts at t0
        starts = (delta[:-1] <= 0) & (delta[1:] > 0)
        ends = ~starts & (delta[:-1] > 0) & (force[:-1] > 0) & (force[1:] <= 0)
        rows = np.unique(np.concatenate([np.nonzero(starts)[0], np.nonzero(ends)[0], np.nonzero(ends)[0] + 1]))
        fs = np.zeros_like(xs)
        rate, accel, dforce = (np.zeros(n + 1) for _ in range(3))
        if len(rows):
            fs[rows] = self.integ.xdot(xs[rows])
            _, rate[rows], accel[rows] = contact.gap_rates(xs[rows], fs[rows]).T
            dforce[rows] = contact.forces(xs[rows], fs[rows])[:, 1]
        events = []
        last = 0
        for i in np.nonzero(starts | ends)[0]:
            if starts[i]:
                # the force switches on at gap = 0 within ~1/r rad, far inside one sample step: the start and
                # the state there from the force-free side (sample i)
                ta = ts[i] + _first_root(delta[i], rate[i], accel[i], ts[i + 1] - ts[i])
                events.append(("start", ta, _taylor(xs[i], fs[i], ta - ts[i]), ps[i], 0.0))
                last = i
            else:
                # the force is C1 at its zero (Hermite, O(h^4)); the state there from the free side
                tb = cubic_root(ts[i], ts[i + 1], force[i], force[i + 1], dforce[i], dforce[i + 1])
                events.append(("end", tb, _taylor(xs[i + 1], fs[i + 1], tb - ts[i + 1]), ps[i + 1],
                               float(delta[last:i + 2].max())))
                last = i + 1
        if events and events[-1][0] in ("start", "peak"):
            events.append(("peak", ts[-1], None, None, float(delta[last:].max())))
        elif not events and delta[0] > 0 and delta[-1] > 0:
            events.append(("peak", ts[-1], None, None, float(delta.max())))   # inside a continuing contact
        return events, xs[-1], float(ps[-1])

    def _pair(self, contact: Contact, events: list[tuple]) -> list[Impact]:
        """The impacts from a contact's events. Energy lost counts the elastic energy left at the end as lost (the
        adhesion cut switches the force off at that penetration and never returns it)."""
        impacts = []
        start, peak = None, 0.0
        nan = float("nan")
        E, H, p = self._energy, self._momentum, self._p
        for kind, t, x, pe, dmax in events:
            if kind == "start":
                start, peak = (t, x, pe), 0.0
            elif kind == "peak":
                peak = max(peak, dmax)
            elif start is not None:
                ta, xa, pa = start
                va, vb = contact.gap(xa)[1], contact.gap(x)[1]
                lost = float(E(xa, p)) - (float(E(x, p)) - contact.elastic_energy(x)) if E is not None else nan
                impacts.append(Impact(
                    t=float(ta), duration=float(t - ta), angles=tuple(float(a) for a in xa[:len(xa) // 2]),
                    inertia=contact.inertia(xa), v_before=float(va), v_after=float(vb),
                    chi=float(-vb / va) if va else nan, impulse=float(pe - pa), max_penetration=max(peak, dmax),
                    energy_lost=lost, momentum_change=float(H(x, p)) - float(H(xa, p)) if H is not None else nan,
                    sustained=bool(t - ta > SUSTAINED * self.duration), contact=contact.name))
                start = None
        return impacts


def _taylor(x: np.ndarray, f: np.ndarray, s: float) -> np.ndarray:
    """State s seconds from a force-free sample: positions to second order, rates to first."""
    n = len(x) // 2
    q, v, a = x[:n], x[n:], f[n:]
    return np.concatenate([q + v * s + 0.5 * a * s * s, v + a * s])


def _first_root(d: float, v: float, a: float, h: float) -> float:
    """Smallest s in [0, h] with d + v s + a s^2 / 2 = 0 (d <= 0, closing); h if none."""
    if a == 0.0:
        return min(h, -d / v) if v > 0 else h
    disc = v * v - 2.0 * a * d
    if disc < 0:
        return h
    roots = sorted(r for r in ((-v + np.sqrt(disc)) / a, (-v - np.sqrt(disc)) / a) if r >= 0)
    return float(min(roots[0], h)) if roots else h


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Sample windows (k0, k1 + 1) covering each run k0..k1 of True intervals (interval k: samples k to k + 1)."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask, dtype=int), [0]]))
    return list(zip(np.nonzero(edges == 1)[0].tolist(), np.nonzero(edges == -1)[0].tolist()))
