"""Event-driven rigid-impact mode: the k -> infinity reference for the compliant model.

Built only from the scene's generated Functions (no SymPy): the mass matrix M(q), the forcing f (every
generalised force but the contacts, so that free flight is M a = f) and the contact's gap delta and
impact direction e = d(delta)/dq (for the knee delta = theta2 - theta1 - phi_s, e = (-1, 1)). One
contact is supported in this mode. Three pieces:

- free flight: M a = f, until delta crosses 0 closing (event located to
  |delta| < 1e-14 rad by Newton steps on re-integrations);
- impact (Newton's law): v+ = v- - (1 + chi) I (e^T v-) M^-1 e, I = 1/(e^T M^-1 e), so
  e^T v+ = -chi e^T v-; the impulse is internal, so the angular momentum about the hip is unchanged,
  and the energy lost is I (1 - chi^2) (e^T v-)^2 / 2 >= 0;
- sticking: when an impact leaves less than ``resting_speed`` of opening speed while the free motion
  presses the knee into the stopper, the last impact is made plastic and the links move as one body:
  a = a_free + M^-1 e lambda with lambda chosen so that e^T a = 0; the stopper then carries the torque
  T_s = I e^T a_free >= 0. The links separate when T_s falls through zero (never adhesive).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from . import events
from .contact import cached
from .integrate import Integrator, SolverFailure, SolverOptions, next_chunk, uniform
from .model import Model, Parameters, SettingError
from .result import Impact, Recorder, SimResult

#: rad/s: an impact leaving less opening speed than this, with the knee pressed in, is made plastic and the
#: links stick (ends an accumulation of ever smaller impacts)
RESTING_SPEED = 1e-5
#: rad: a start with more penetration than this is refused (the rigid mode lives at gap <= 0)
START_PENETRATION = 1e-12
MAX_EVENTS = 1_000_000
#: output intervals: the shortest integrator call after an event (below it the calls' overhead dominates)
MIN_CHUNK = 8
#: the call after an event spans at least this many times the time since the previous event
CHUNK_FACTOR = 2.0


class RigidModel:
    """Free flight, impact map and sticking of a scene with one contact, as CasADi Functions of x."""

    def __init__(self, model: Model, params: Parameters, chi: float | None = None, u=None):
        if not model.stopper:
            raise SettingError(f"scene {model.scene!r} has no stopper: the rigid-impact mode needs one")
        contacts = model.contacts(params)
        if len(contacts) != 1:
            raise SettingError(f"scene {model.scene!r} has {len(contacts)} contacts: the rigid and sticking "
                               "modes handle one")
        self.model, self.params = model, params
        self.contact = contacts[0]
        # the stopper's nominal restitution (eq 17; a chain's stopper with a constant c: at the scene's start)
        self.chi = float(self.contact.restitution(model.initial_state) if chi is None else chi)
        if not (0 <= self.chi <= 1):
            raise SettingError(f"chi = {self.chi!r}: allowed 0 <= chi <= 1")
        nq = model.nq
        x = ca.SX.sym("x", model.nx)
        p = ca.DM(list(params.vector))
        uargs = [ca.DM(list(np.zeros(len(model.inputs)) if u is None else u))] if model.inputs else []
        mass = ca.reshape(model.function("mass_matrix")(x, p), nq, nq).T    # emitted row-major
        forcing = model.function("forcing")(x, *uargs, p)
        e = self.contact.direction_sx(x)
        a_free = ca.solve(mass, forcing)
        minv_e = ca.solve(mass, e)
        inertia = 1.0 / ca.dot(e, minv_e)
        stick_torque = inertia * ca.dot(e, a_free)
        a_stick = a_free - minv_e * stick_torque
        gap = self.contact.gap_sx(x)
        f_stick = ca.vertcat(x[nq:], a_stick)
        self.nq = nq
        self.free_rhs = ca.Function("free", [x], [ca.vertcat(x[nq:], a_free)])
        self.stick_rhs = ca.Function("stick", [x], [f_stick])
        self.gap = ca.Function("gap", [x], [gap[0], gap[1]])
        self.torque = ca.Function("stick_torque", [x], [stick_torque, ca.jacobian(stick_torque, x) @ f_stick])
        self.inertia = ca.Function("inertia", [x], [inertia])
        self.minv_e = ca.Function("minv_e", [x], [minv_e])
        # the rigid model's energy is T + V: the compliant contact's elastic term does not belong to it
        self.energy = model.function("mechanical_energy") if model.has("mechanical_energy") else None
        self.momentum = model.function("angular_momentum") if model.has("angular_momentum") else None
        self._p = list(params.vector)

    def impact(self, x: np.ndarray, chi: float) -> tuple[np.ndarray, float]:
        """Post-impact state and impulse [N m s] for restitution chi (Newton's law along M^-1 e)."""
        v_rel = float(self.gap(x)[1])
        impulse = (1.0 + chi) * float(self.inertia(x)) * v_rel
        dv = -impulse * np.array(self.minv_e(x)).ravel()
        return np.concatenate([x[:self.nq], x[self.nq:] + dv]), impulse

    def pressing(self, x: np.ndarray) -> bool:
        """Whether the free motion presses the links into the stopper (sticking torque > 0)."""
        return float(self.torque(x)[0]) > 0

    def momentum_of(self, x: np.ndarray) -> float:
        return float(self.momentum(x, self._p)) if self.momentum is not None else float("nan")

    def energy_of(self, x: np.ndarray) -> float:
        """The rigid model's energy T + V [J] (the emitted ``mechanical_energy``: without the contact's elastic
        term, which belongs to the compliant model and with a soft switch is not negligible at gap <= 0)."""
        return float(self.energy(x, self._p)) if self.energy is not None else float("nan")


class RigidSimulator:
    """Integrates the rigid mode with CVODES between events; see the module docstring."""

    def __init__(self, model: Model, params: Parameters, options: SolverOptions | None = None,
                 chi: float | None = None, resting_speed: float = RESTING_SPEED, max_events: int = MAX_EVENTS,
                 u=None, adaptive_chunk: bool = True):
        """``adaptive_chunk``: shorten the integrator calls after events (see ``run``); False: every call spans
        ``options.chunk`` (the schedule before issue 16, kept for comparison)."""
        self.rm = RigidModel(model, params, chi, u)
        self.adaptive_chunk = adaptive_chunk
        options = options or SolverOptions()
        if options.solver != "cvodes":
            options = SolverOptions(**{**options.__dict__, "solver": "cvodes"})
        self.options = options.check()
        self.free = Integrator(model, params, self.options, rhs=self.rm.free_rhs)
        self.stick = Integrator(model, params, self.options, rhs=self.rm.stick_rhs)
        self.resting_speed = resting_speed
        self.max_events = max_events
        self._maps: dict[tuple[str, int], ca.Function] = {}

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None, until_separation: bool = False) -> SimResult:
        """Integrate to t_end (or, with ``until_separation``, to the end of the first sticking phase).
        Phases are 'free' and 'stick'; raises IntegrationError carrying the partial result."""
        x = np.asarray(x0, dtype=float)
        rec = Recorder(t0, x, 0, False, self._initial_mode(x), self.rm.energy_of)
        rec.stats["events"] = 0
        o = self.options
        # seconds per integrator call: o.chunk, shortened after a bounce to about twice the time since the
        # previous event and doubled after each call without an event. The part of a call past an event is thrown away,
        # and with events every ~0.15 s a full 0.5 s chunk wasted most of the work (measured at chi = 0.8,
        # 20 s: 95.7k CVODES steps with fixed 0.5 s chunks)
        chunk, last_event = o.chunk, t0
        while rec.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            t, x, mode = rec.t, rec.x, rec.mode
            grid = next_chunk(t, t0, t_end, o.dt_out, chunk)
            span, n = uniform(t, grid)
            integ = self.free if mode == "free" else self.stick
            try:
                xf, _, st = integ.sample(x, span, n)
            except SolverFailure as exc:
                rec.fail(t, x, t + span, exc.at(t))
            hit, ends = self._first_event(mode, x, xf, span / n)
            if hit is None:
                rec.take_samples(grid, xf, st)
                rec.tick(progress)
                if n > 1 and self.adaptive_chunk:
                    chunk = min(o.chunk, 2 * chunk)
                continue
            k = hit
            # samples before the event are kept; the event lies in (ta, grid[k]]
            rec.take_samples(grid[:k], xf[:k], st)
            te, xe = events.locate(self.rm.gap if mode == "free" else self.rm.torque, integ, rec.t, rec.x,
                                   grid[k], rising=mode == "free", end=ends)
            rec.extend([te], [xe])
            rec.stats["events"] += 1
            # after a bounce (an impact that leaves free flight) the next call spans a power of two times
            # MIN_CHUNK output intervals, about CHUNK_FACTOR times the time since the previous event: few distinct
            # call lengths, so that the cached integrators and maps are reused (building one costs ~3 ms)
            n_want = max(MIN_CHUNK, CHUNK_FACTOR * (te - last_event) / o.dt_out)
            short = min(o.chunk, MIN_CHUNK * 2 ** math.ceil(math.log2(n_want / MIN_CHUNK)) * o.dt_out)
            last_event = te
            if rec.stats["events"] > self.max_events:
                rec.fail(te, xe, te, f"more than {self.max_events} events (an accumulation the sticking "
                         "switch did not catch)")
            rate = float(self.rm.gap(xe)[1])
            if mode == "free" and rate <= 0:
                # not closing: a graze (the gap's cubic peaked at ~0 between samples) or a state resting on the
                # stopper read a few ulps inside by rounding. No impact: resting and pressed, the links stick
                # (removing a relative speed below resting_speed); else free flight goes on from the located state
                if abs(rate) < self.resting_speed and self.rm.pressing(xe):
                    rec.switch_mode("stick", self.rm.impact(xe, 0.0)[0])
                rec.tick(progress)
                continue
            if mode == "free":
                x_plus, new_mode = self._impact(te, xe, rec)
            else:
                x_plus, new_mode = xe, "free"
            rec.switch_mode(new_mode, x_plus)
            # sticking, and the swing after a separation, last: short calls there cost restarts (measured at
            # chi = 0.001)
            bounce = mode == "free" and new_mode == "free"
            chunk = short if bounce and self.adaptive_chunk else o.chunk
            if until_separation and rec.phases[-1].mode == "stick":
                break
            rec.tick(progress)
        return rec.result()

    def _initial_mode(self, x: np.ndarray) -> str:
        delta, v_rel = (float(v) for v in self.rm.gap(x))
        if delta > START_PENETRATION:
            raise SettingError(f"initial state {tuple(float(v) for v in x)}: penetration of the "
                               f"{self.rm.contact.name} stopper {delta:.3g} rad; the rigid mode needs a gap <= 0")
        on_stopper = delta > -START_PENETRATION and abs(v_rel) < self.resting_speed
        return "stick" if on_stopper and self.rm.pressing(x) else "free"

    def _first_event(self, mode: str, x: np.ndarray, xf: np.ndarray, h: float):
        """(k, ends): k the index of the first sample past an event (None: none), ends (g, dg/dt) there (None
        for a graze). The event: the gap turns positive (free flight) or the sticking torque negative. In free
        flight a gap that rises above zero and falls back between two samples is caught from the cubic through
        the samples' gaps and rates."""
        both = np.vstack([x, xf])
        g, d = (np.array(v).ravel() for v in self._mapped(mode, len(both))(both.T))

        def found(k):   # the index, and (g, dg/dt) at the sample past the event, for ``events.locate``
            return k, (float(g[k + 1]), float(d[k + 1]))

        if mode != "free":
            below = np.nonzero(g[1:] < 0)[0]
            return found(int(below[0])) if len(below) else (None, None)
        # the first sample with g > 0, or the first interval whose cubic peaks above 0 before it
        up = np.nonzero(g[1:] > 0)[0]
        last = int(up[0]) + 1 if len(up) else len(g)
        for k in np.nonzero((d[:last - 1] > 0) & (d[1:last] < 0))[0] + 1:
            if _cubic_max(g[k - 1], g[k], d[k - 1] * h, d[k] * h) > 0:
                return int(k) - 1, None     # a graze: the sample past it is not across the zero
        return found(last - 1) if len(up) else (None, None)

    def _mapped(self, mode: str, n: int) -> ca.Function:
        """The event function of ``mode`` mapped over n states (cached: building a map costs ~0.2 ms)."""
        return cached(self._maps, (mode, n), lambda: (self.rm.gap if mode == "free" else self.rm.torque).map(n))

    def _impact(self, te: float, xe: np.ndarray, rec: Recorder) -> tuple[np.ndarray, str]:
        rm = self.rm
        v_before = float(rm.gap(xe)[1])
        x_plus, impulse = rm.impact(xe, rm.chi)
        mode = "free"
        if abs(float(rm.gap(x_plus)[1])) < self.resting_speed and rm.pressing(x_plus):
            x_plus, impulse = rm.impact(xe, 0.0)     # end the accumulation: plastic, then stick
            mode = "stick"
        v_after = float(rm.gap(x_plus)[1])
        rec.impacts.append(Impact(
            t=float(te), duration=0.0, angles=tuple(float(a) for a in xe[:rm.nq]), inertia=float(rm.inertia(xe)),
            v_before=v_before, v_after=v_after, chi=-v_after / v_before if v_before else float("nan"),
            energy_lost=rm.energy_of(xe) - rm.energy_of(x_plus), impulse=float(impulse), max_penetration=0.0,
            momentum_change=rm.momentum_of(x_plus) - rm.momentum_of(xe), contact=rm.contact.name))
        return x_plus, mode


def _cubic_max(g0: float, g1: float, d0: float, d1: float, n: int = 64) -> float:
    """Largest value on [0, 1] of the cubic Hermite with end values g0, g1 and end slopes d0, d1
    (slopes per unit interval: rates times the interval length)."""
    s = np.linspace(0.0, 1.0, n)
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return float(np.max(h00 * g0 + h10 * d0 + h01 * g1 + h11 * d1))
