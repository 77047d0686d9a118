"""The engine's one result type, shared by the compliant, sticking and rigid simulators.

Every simulator's ``run(x0, t_end, t0=0.0, progress=None)`` returns a ``SimResult`` (samples, impacts,
phases, mode switches, status) or raises ``IntegrationError``, which carries the ``SimResult`` computed up
to the failure. A ``Recorder`` collects a run as it goes, so that no helper threads accumulator lists.

Units: time s, angles rad, rates rad/s, energy J, torque N m, impulse N m s. State order everywhere:
x = (theta1 .. thetaN, omega1 .. omegaN), the chain's links proximal to distal (two links: theta1, theta2,
omega1, omega2).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from . import interrupt

#: solver statistics summed over a run (CasADi's names for the SUNDIALS counters)
STAT_KEYS = ("nsteps", "nfevals", "netfails", "nncfails", "nniters", "nlinsetups")


@dataclass(frozen=True)
class Impact:
    """One contact phase (an impact), measured from the force-free side (``runtime.impacts``).

    Attributes
    ----------
    t : float
        Contact start [s]: the contact's gap (the paper's knee: delta = theta2 - theta1 - phi_s) reaches 0,
        closing.
    duration : float
        From the start to zero contact force [s] (eq 18); 0 for a rigid impact.
    angles : tuple of float
        The link angles theta1 .. thetaN at the start [rad].
    v_before : float
        Gap rate at the start [rad/s] (> 0: closing).
    v_after : float
        Gap rate at the end [rad/s] (< 0: opening).
    chi : float
        Effective restitution -v_after / v_before [1].
    energy_lost : float
        E(start) - E(end) [J]. The elastic energy still in the spring when the adhesion cut U(T_ct) opens
        the contact (the force falls to zero while delta > 0) is dropped with it and counts as lost.
    impulse : float
        Contact impulse int T dt over the contact [N m s].
    max_penetration : float
        Peak gap delta during the contact [rad].
    momentum_change : float
        H(end) - H(start) [kg m^2/s], angular momentum about the hip; ~0, the impulse is internal.
    sustained : bool
        The contact lasted more than ``impacts.SUSTAINED`` nominal durations (links pressed, sticking).
    contact : str
        Which contact of the scene (``knee``).
    inertia : float
        The contact's effective inertia 1/(e^T M^-1 e) at the start [kg m^2] (eq 20 at the impact's
        configuration; nan where not measured).
    """

    t: float
    duration: float
    angles: tuple[float, ...]
    v_before: float
    v_after: float
    chi: float
    energy_lost: float
    impulse: float
    max_penetration: float
    momentum_change: float = float("nan")
    sustained: bool = False
    contact: str = "knee"
    inertia: float = float("nan")

    @property
    def theta1(self) -> float:
        """The first link's angle at the start [rad]."""
        return self.angles[0]

    @property
    def theta2(self) -> float:
        """The second link's angle at the start [rad]."""
        return self.angles[1]

    def as_dict(self) -> dict:
        """The fields by name (the sidecar's ``impacts`` entries; ``angles`` a list)."""
        out = asdict(self)
        out["angles"] = [float(a) for a in self.angles]
        return out


@dataclass(frozen=True)
class Phase:
    """A stretch of one mode.

    Attributes
    ----------
    mode : str
        ``compliant``; ``free`` or ``stick`` (rigid mode, and the sticking mode of a compliant run);
        ``rigid-free`` / ``rigid-stick`` (a chatter cascade finished rigidly inside a compliant run).
    t0, t1 : float
        Start and end [s].
    energy0, energy1 : float
        Energy at the start and the end [J].
    locked : tuple of str
        The contacts locked through the phase (``stick``; empty otherwise).
    """

    mode: str
    t0: float
    t1: float
    energy0: float
    energy1: float
    locked: tuple[str, ...] = ()


@dataclass(frozen=True)
class ModeSwitch:
    """A change of model inside a run, and what it removed.

    kind 'stick': a compliant run locks the links at the stopper (relative ``speed`` and ``penetration``
    set to zero, ``energy_lost`` by doing so); kind 'handover': a chatter cascade the compliant integrator
    could not afford is integrated rigidly from ``t`` to ``t_end`` (separation after sticking), with
    ``impacts`` rigid impacts and ``reason`` the solver's words.

    Attributes
    ----------
    kind : {"stick", "handover"}
        The switch.
    t : float
        When [s].
    speed : float
        Relative rate of the gap removed [rad/s] (stick).
    penetration : float
        Gap removed [rad].
    energy_lost : float
        Mechanical energy removed by the switch itself [J]: the relative motion locked (stick), or the
        contact in progress finished as a rigid impact at zero penetration (handover).
    t_end : float or None
        End of the rigid stretch [s] (handover).
    impacts : int
        Rigid impacts inside the handover.
    reason : str
        Why the compliant integrator handed over (the solver's words).
    contact : str
        Which contact.
    """

    kind: str
    t: float
    speed: float = 0.0
    penetration: float = 0.0
    energy_lost: float = 0.0
    t_end: float | None = None
    impacts: int = 0
    reason: str = ""
    contact: str = "knee"


@dataclass
class Failure:
    """Where and why an integration stopped.

    Attributes
    ----------
    t : float
        Last good time [s].
    x : numpy.ndarray
        Last good state (NX,): theta1 .. thetaN [rad], omega1 .. omegaN [rad/s].
    t_next : float
        The output time the solver failed to reach [s].
    reason : str
        The solver's flag and words (``CV_TOO_MUCH_WORK: ...``), or ``interrupted by SIGINT``.
    """

    t: float
    x: np.ndarray
    t_next: float
    reason: str

    def __str__(self) -> str:
        state = ", ".join(f"{v:.10g}" for v in self.x)
        return (f"integration failed between t = {self.t:.9g} s and {self.t_next:.9g} s, "
                f"last good state x = ({state}): {self.reason}")


@dataclass
class Trajectory:
    """The samples of a run.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], shape (n,): t0 + i dt_out, plus both sides of each rigid event.
    x : numpy.ndarray
        States, shape (n, NX): theta1 .. thetaN [rad], omega1 .. omegaN [rad/s].
    impulse : numpy.ndarray or None
        Contact impulses P_j(t) = int T_j dt [N m s], shape (n, contacts), of a compliant run; None otherwise.
    stats : dict
        Solver statistics summed over the run (``nsteps``, ``nfevals``, ``netfails``, ``nncfails``,
        ``nniters``, ``nlinsetups``).
    wall : float
        Wall time [s].
    failure : Failure or None
        Where and why the integration stopped early; None when it reached t_end.
    """

    t: np.ndarray
    x: np.ndarray
    impulse: np.ndarray | None
    stats: dict[str, int] = field(default_factory=dict)
    wall: float = 0.0
    failure: Failure | None = None

    @property
    def ok(self) -> bool:
        """Whether the integration reached t_end."""
        return self.failure is None


@dataclass
class SimResult:
    """What a simulator (compliant, sticking or rigid) produced.

    Attributes
    ----------
    trajectory : Trajectory
        The samples.
    impacts : list of Impact
        The impacts the simulator itself measured (rigid events; the compliant ones are found afterwards
        by ``simulate``).
    phases : list of Phase
        Stretches of one mode.
    switches : list of ModeSwitch
        Changes of model inside the run.
    unresolved : list of tuple
        Contact windows that could not be measured: (t0 [s], t1 [s], reason).
    """

    trajectory: Trajectory
    impacts: list[Impact] = field(default_factory=list)
    phases: list[Phase] = field(default_factory=list)
    switches: list[ModeSwitch] = field(default_factory=list)
    unresolved: list[tuple[float, float, str]] = field(default_factory=list)

    @property
    def status(self) -> str:
        """``ok`` or ``failed``."""
        return "ok" if self.trajectory.ok else "failed"


class IntegrationError(RuntimeError):
    """A failed integration (a ``RuntimeError``), raised by the simulators.

    ``simulate`` turns it into a ``SimulationError`` carrying the measured partial ``Run``.

    Parameters
    ----------
    failure : Failure
        Where and why.
    result : SimResult
        Everything computed before the failure.

    Attributes
    ----------
    failure : Failure
    result : SimResult
    """

    def __init__(self, failure: Failure, result: SimResult):
        super().__init__(str(failure))
        self.failure = failure
        self.result = result

    @property
    def partial(self) -> Trajectory:
        """The samples up to the failure."""
        return self.result.trajectory


@dataclass
class Stretch:
    """Consecutive samples of one integrator call: times (n,), states (n, nx), impulses (n, contacts) relative
    to the stretch's start or None, and the solver statistics."""

    t: np.ndarray
    x: np.ndarray
    impulse: np.ndarray | None
    stats: dict[str, int]


def add_stats(total: dict[str, int], part: dict[str, int]) -> None:
    for k, v in part.items():
        total[k] = total.get(k, 0) + v


class Recorder:
    """Collects one run: samples with their cumulative impulses, statistics, impacts, phases, switches."""

    def __init__(self, t0: float, x0: np.ndarray, contacts: int, impulse: bool, mode: str, energy,
                 locked: tuple[str, ...] = ()):
        """``energy(x) -> float`` gives the phases' energies; ``impulse``: keep an impulse column per contact;
        ``locked``: the contacts locked in the first phase."""
        self.ts: list[float] = [t0]
        self.xs: list[np.ndarray] = [np.array(x0, dtype=float)]
        self.ps: list[np.ndarray] | None = [np.zeros(contacts)] if impulse else None
        self.stats: dict[str, int] = dict.fromkeys(STAT_KEYS, 0)
        self.impacts: list[Impact] = []
        self.phases: list[Phase] = []
        self.switches: list[ModeSwitch] = []
        self.unresolved: list[tuple[float, float, str]] = []
        self.energy = energy
        self.start = time.perf_counter()
        self.mode, self.phase_t0, self.phase_e0 = mode, t0, energy(self.xs[0])
        self.locked = tuple(locked)

    @property
    def t(self) -> float:
        return self.ts[-1]

    @property
    def x(self) -> np.ndarray:
        return self.xs[-1]

    @property
    def impulse(self) -> np.ndarray:
        return self.ps[-1] if self.ps is not None else np.zeros(0)

    def extend(self, t, x, impulse=None) -> None:
        """Append samples; ``impulse`` (n, contacts) is relative to the last recorded sample (None: unchanged)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not len(t):
            return
        x = np.asarray(x, dtype=float).reshape(len(t), -1)
        if self.ps is not None:
            base = self.ps[-1]
            rel = np.zeros((len(t), len(base))) if impulse is None else np.asarray(impulse).reshape(len(t), -1)
            self.ps += list(base + rel)
        self.ts += list(t)
        self.xs += list(x)

    def take(self, stretch: Stretch) -> None:
        """Append a stretch and its statistics."""
        self.take_samples(stretch.t, stretch.x, stretch.stats, stretch.impulse)

    def take_samples(self, t, x, stats: dict[str, int], impulse=None) -> None:
        """Append samples (impulses relative to the last sample, None: unchanged) and add ``stats``."""
        add_stats(self.stats, stats)
        self.extend(t, x, impulse)

    def set_state(self, x: np.ndarray) -> None:
        """Record a jump of the state at the current time (an impact or a projection onto the stopper)."""
        self.extend([self.t], [x])

    def switch_mode(self, mode: str, x: np.ndarray | None = None, locked: tuple[str, ...] = ()) -> None:
        """Close the current phase at the current sample (before any jump) and open ``mode`` (with the contacts
        ``locked``)."""
        self.phases.append(self._phase())
        if x is not None:
            self.set_state(x)
        self.mode, self.phase_t0, self.phase_e0 = mode, self.t, self.energy(self.x)
        self.locked = tuple(locked)

    def _phase(self) -> Phase:
        return Phase(self.mode, float(self.phase_t0), float(self.t), float(self.phase_e0), float(self.energy(self.x)),
                     self.locked)

    def tick(self, progress) -> None:
        """Report progress and stop cleanly (IntegrationError, reason 'interrupted by SIG...') when a signal
        asked for it (``runtime.interrupt``)."""
        if progress is not None:
            progress(self.t)
        try:
            interrupt.check()
        except interrupt.Interrupted as exc:
            self.fail(self.t, self.x, self.t, f"interrupted by {exc.args[0]}")

    def result(self, failure: Failure | None = None) -> SimResult:
        phases = self.phases + [self._phase()]
        traj = Trajectory(np.array(self.ts), np.array(self.xs).reshape(len(self.ts), -1),
                          None if self.ps is None else np.array(self.ps), dict(self.stats),
                          time.perf_counter() - self.start, failure)
        return SimResult(traj, list(self.impacts), phases, list(self.switches), list(self.unresolved))

    def fail(self, t: float, x: np.ndarray, t_next: float, reason: str):
        """Raise IntegrationError with everything recorded so far."""
        failure = Failure(float(t), np.asarray(x, dtype=float).copy(), float(t_next), reason)
        raise IntegrationError(failure, self.result(failure)) from None
