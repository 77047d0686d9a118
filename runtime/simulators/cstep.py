"""The rigid mode run by the scene's generated C step (``runtime.cstep``): one C call for the whole horizon."""

from __future__ import annotations

import time

import numpy as np

from ..contact import START_PENETRATION
from ..cstep import IMPACT, IMPACT_STICK, STICK, CStep, check_engine
from ..errors import SettingError
from ..integrate import SolverOptions
from ..plant import Plant
from ..result import Failure, Impact, IntegrationError, Phase, SimResult, Trajectory
from .base import register
from .rigid import RESTING_SPEED


@register("rigid", ("cstep",))
class CStepSimulator:
    """The rigid mode run by the generated C step (``SolverOptions(solver="cstep", step=h)``): fixed RK4 steps
    of h with every stopper's gap crossing located on each step's cubic Hermite, Newton's impact law per stopper
    (simultaneous impacts as one LCP), locked sets and their release, as ``simulators.rigid.RigidSimulator`` does
    with CVODES (the same active-set model, the same laws; the C step's header says how it locates events), for
    any number of stoppers. The whole horizon runs in C (``CStep.trace``); this class turns the samples and the
    event log into the engine's ``SimResult``: samples every dt_out plus both sides of each event, one ``Impact``
    per stopper that took an impulse (duration 0, its stopper's name and impulse P_i from the LCP), and the phases
    ``free`` and ``stick``. Its error falls as h^4 (measured in ``bench/RIGID_RESULTS.md``)."""

    mode = "rigid"

    def __init__(self, plant: Plant, options: SolverOptions, chi: float | None = None, verify: bool = True):
        """``options``: solver ``cstep``, checked here against the scene (``check_engine``). ``verify``: run the
        horizon again at 2h (or h/2) and record the samples' error estimated from the two
        (``stats["halving_error"]``, judged by the check ``step_halving``): a fixed step has no error control
        of its own."""
        model, params = plant.model, plant.params
        options = options.check()
        check_engine(model, "rigid", options)
        self.model, self.params, self.options = model, params, options
        self.contacts = list(plant.contacts)
        chis = [float(v) for v in plant.restitutions(chi)]
        self.every = int(round(options.dt_out / options.step))    # whole (SolverOptions.check)
        self.start_penetration = START_PENETRATION
        # a CStep of its own, its parameters set once: runs of one simulator (simulate reuses it) never write them
        self.cs = CStep(model.where.parent, trace=True)
        fields = [f for f, _ in self.cs.Params._fields_]
        # the struct opens with one restitution per stopper (``chi``, or ``<stopper>_chi`` for several)
        chi_fields = fields[:self.cs.nc]
        values = dict(zip(chi_fields, chis, strict=True))
        values["resting_speed"] = RESTING_SPEED
        # the step's other fields are the free parameters by name, a stopper's ``knee.k`` as ``knee_k``
        values.update({k.replace(".", "_"): v for k, v in params.values.items()
                       if k.replace(".", "_") in fields and k.replace(".", "_") not in chi_fields and k != "chi"})
        self.cs.set(**values)
        self.verify = verify

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None) -> SimResult:
        """Integrate from t0 to t_end, as ``RigidSimulator.run``; raises IntegrationError carrying the partial
        result when a step meets or makes a non-finite state or a signal interrupts the run."""
        x0 = np.asarray(x0, dtype=float)
        for contact in self.contacts:
            delta = contact.gap(x0)[0]
            if delta > self.start_penetration:
                state = ", ".join(f"{v:.10g}" for v in x0)
                raise SettingError(f"initial state ({state}): penetration of the {contact.name} stopper "
                                   f"{delta:.3g} rad; the rigid mode needs a gap <= 0")
        cs = self.cs
        start = time.perf_counter()
        h = self.options.step
        tr = cs.trace(x0, t_end - t0, h, self.every, t0=t0, progress=progress)
        t, x, ev = tr.t, tr.x, tr.events
        failure = None
        if tr.failed:
            t_next = min(float(t[-1]) + h, float(t_end))
            failure = Failure(float(t[-1]), x[-1].copy(), t_next,
                              f"the C step failed in the step from t = {t[-1]:.9g} s to {t_next:.9g} s: "
                              f"{cs.strerror(tr.status)} (return code {tr.status}; a state too fast for the "
                              f"step h = {h:g} s?)")
        elif tr.interrupted is not None:
            failure = Failure(float(t[-1]), x[-1].copy(), float(t[-1]), f"interrupted by {tr.interrupted}")
        # samples every dt_out plus both sides of each event, in time order
        at = np.searchsorted(t, ev["t"], side="right")
        both_t = np.repeat(ev["t"], 2)
        both_x = np.empty((2 * len(ev), x.shape[1]))
        both_x[0::2], both_x[1::2] = ev["x_before"], ev["x_after"]
        times = np.insert(t, np.repeat(at, 2), both_t)
        states = np.insert(x, np.repeat(at, 2), both_x, axis=0)
        stats = {"nsteps": int(tr.steps), "events": int(len(ev)), "capped": tr.capped, "projected": tr.projected,
                 "event_cap": cs.max_events}
        if self.verify and failure is None:
            stats["halving_error"] = self._halving_error(x0, t0, t_end, x)
        traj = Trajectory(times, states, None, stats, time.perf_counter() - start, failure)
        res = SimResult(traj, self._impacts(ev, cs), self._phases(t, x, ev, cs))
        if failure is not None:
            raise IntegrationError(failure, res)
        return res

    def _halving_error(self, x0: np.ndarray, t0: float, t_end: float, x: np.ndarray) -> float:
        """The error of the samples x estimated by Richardson's rule for RK4 (error ~ h^4), relative to each state
        entry's scale over the run (its largest |value|, at least 1 rad or rad/s): the horizon run again at 2h
        (half the cost of the run itself), error(h) ~ |x_h - x_2h| / 15; at h/2 where dt_out holds an odd number
        of steps, error(h) ~ 16 |x_h - x_h/2| / 15. Measured: 1.9e-7 at most on the paper's scene at h = 1e-4 s
        over 20 s (chi 0.3 .. 0.95); 0.028 on links of 0.1 mm at h = 5e-4 s over 1 s, whose end rates were
        66 rad/s off."""
        double = self.every % 2 == 0
        h, every = (2 * self.options.step, self.every // 2) if double else (self.options.step / 2, 2 * self.every)
        other = self.cs.trace(x0, t_end - t0, h, every, t0=t0).x
        if other.shape != x.shape or not np.all(np.isfinite(other)):
            return float("inf")
        scale = np.maximum(1.0, np.max(np.abs(x), axis=0))
        change = float(np.max(np.abs(x - other) / scale))
        return change / 15 if double else change * 16 / 15

    def _impacts(self, ev: np.ndarray, cs: CStep) -> list[Impact]:
        hit = ev[(ev["kind"] == IMPACT) | (ev["kind"] == IMPACT_STICK)]
        if not len(hit):
            return []
        model = self.model
        if model.has("angular_momentum"):
            both = np.vstack([hit["x_before"], hit["x_after"]])
            H = np.array(model.function("angular_momentum").map(len(both))(both.T, list(self.params.vector))).ravel()
            dH = H[len(hit):] - H[:len(hit)]
        else:
            dH = np.full(len(hit), np.nan)
        nq = model.nq
        out = []
        for e, d in zip(hit, dH):
            who = int(e["stopper"])
            name = self.contacts[who].name
            inertia = cs.effective_inertia(e["x_before"], who)
            out.append(Impact(t=float(e["t"]), duration=0.0, angles=tuple(float(a) for a in e["x_before"][:nq]),
                              v_before=float(e["v_before"]), v_after=float(e["v_after"]),
                              chi=-float(e["v_after"]) / float(e["v_before"]) if e["v_before"] else float("nan"),
                              energy_lost=float(e["energy_before"] - e["energy_after"]),
                              impulse=float(e["impulse"]), max_penetration=0.0,
                              momentum_change=float(d), contact=name, inertia=inertia))
        return out

    @staticmethod
    def _phases(t: np.ndarray, x: np.ndarray, ev: np.ndarray, cs: CStep) -> list[Phase]:
        """free / stick stretches from the event log, one per stretch between events as in ``RigidSimulator``
        (a lock at the very start opens the run in stick)."""
        mode, t_open, e_open = "free", float(t[0]), cs.energy(x[0])
        phases = []
        for e in ev:
            new = "stick" if int(e["kind"]) in (IMPACT_STICK, STICK) else "free"
            te = float(e["t"])
            if te > t_open or phases:
                phases.append(Phase(mode, t_open, te, e_open, float(e["energy_before"])))
            mode, t_open, e_open = new, te, float(e["energy_after"])
        phases.append(Phase(mode, t_open, float(t[-1]), e_open, cs.energy(x[-1])))
        return phases

    def describe(self) -> dict:
        return {"simulator": "cstep", "solver": "cstep", "step": self.options.step, "contacts": len(self.contacts)}
