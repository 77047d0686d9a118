"""One call from a scene name and settings to a measured run: ``simulate(...) -> Run``.

Modes: ``compliant`` (the scene's smooth contact, CVODES or IDAS, with the sticking mode by default) and
``rigid`` (event-driven Newton impacts with sticking, the k -> infinity reference). Every simulator
returns one ``SimResult`` (samples, impacts, phases, mode switches, status); ``Run`` adds the scene, the
settings and the requested outputs on the samples. Cycles and fits are the analysis stage's
(``selfimpact.analysis.summarise_run``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import metadata

import numpy as np

from .impacts import ImpactFinder
from .integrate import Integrator, SolverOptions
from .model import Model, Parameters, SettingError
from .result import Impact, IntegrationError, ModeSwitch, Phase, SimResult, Trajectory
from .rigid import RigidSimulator
from .sticking import StickingSimulator

MODES = ("compliant", "rigid")
SERIES = ("energy", "angular_momentum", "contact_torque", "knee_angle", "penetration")


@dataclass
class Run:
    """Everything a run produced. Arrays are on the samples ``trajectory.t``."""

    scene: str
    mode: str
    params: Parameters
    options: SolverOptions
    x0: np.ndarray
    t_end: float
    trajectory: Trajectory
    impacts: list[Impact]
    phases: list[Phase] = field(default_factory=list)
    switches: list[ModeSwitch] = field(default_factory=list)
    series: dict[str, np.ndarray] = field(default_factory=dict)
    nominal_duration: float | None = None
    unresolved: list = field(default_factory=list)   # (t0, t1, reason) of contact windows not measured

    @property
    def ok(self) -> bool:
        return self.trajectory.ok

    @property
    def status(self) -> str:
        return "ok" if self.ok else "failed"

    @property
    def stick_switches(self) -> list[ModeSwitch]:
        """The entries of a compliant run into the sticking mode."""
        return [s for s in self.switches if s.kind == "stick"]

    @property
    def handovers(self) -> list[ModeSwitch]:
        """The chatter cascades of a compliant run finished by the rigid mode."""
        return [s for s in self.switches if s.kind == "handover"]

    def metadata(self) -> dict:
        """JSON-ready description of the run (no arrays)."""
        tr = self.trajectory
        return {
            "scene": self.scene, "mode": self.mode, "status": self.status,
            "parameters": {"given": self.params.given, "values": self.params.values},
            "solver": {k: (v if not isinstance(v, float) or np.isfinite(v) else str(v))
                       for k, v in self.options.__dict__.items()},
            "x0": [float(v) for v in self.x0], "t_end": self.t_end,
            "stats": tr.stats, "wall_time_s": tr.wall,
            "failure": None if tr.ok else {"t": tr.failure.t, "x": [float(v) for v in tr.failure.x],
                                           "t_next": tr.failure.t_next, "reason": tr.failure.reason},
            "t_reached": float(tr.t[-1]),
            "nominal_impact_duration_s": self.nominal_duration,
            "impacts": [im.as_dict() for im in self.impacts],
            "unresolved_contact_windows": [{"t0": a, "t1": b, "reason": r} for a, b, r in self.unresolved],
            "phases": [p.__dict__ for p in self.phases],
            "stick_switches": [_fields(s, ("t", "speed", "penetration", "energy_lost")) for s in self.stick_switches],
            "rigid_handovers": [{"t0": s.t, "t1": s.t_end, "reason": s.reason, "impacts": s.impacts,
                                 "penetration": s.penetration, "energy_lost": s.energy_lost} for s in self.handovers],
            "versions": {name: _version(name) for name in ("selfimpact", "casadi", "numpy")},
        }


def _fields(obj, names: tuple[str, ...]) -> dict:
    return {n: getattr(obj, n) for n in names}


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


class SimulationError(RuntimeError):
    """A run that stopped early; ``run`` holds everything computed (and measured) up to the stop."""

    def __init__(self, message: str, run: Run):
        super().__init__(message)
        self.run = run


def simulate(scene: str | Model, settings: dict[str, float] | None = None, *, t_end: float | None = None,
             x0=None, options: SolverOptions | None = None, mode: str = "compliant",
             impacts: bool = True, sticking: bool = True, progress=None) -> Run:
    """Run a generated scene. ``settings``: free parameters by name (chi or c, k, r, ...).

    Raises SimulationError (carrying the partial, measured Run) when the integration fails.
    """
    model = scene if isinstance(scene, Model) else Model.load(scene)
    if mode not in MODES:
        raise SettingError(f"mode {mode!r}: allowed {' | '.join(MODES)}")
    params = model.parameters(settings)
    options = (options or SolverOptions()).check()
    x0 = model.initial_state if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != (4,) or not np.all(np.isfinite(x0)):
        raise SettingError(f"initial state x0 = {x0.tolist()!r}: allowed 4 finite numbers "
                           "(theta1, theta2 [rad], omega1, omega2 [rad/s])")
    t_end = model.t_end if t_end is None else float(t_end)
    if not (np.isfinite(t_end) and t_end > 0):
        raise SettingError(f"t_end = {t_end!r}: allowed t_end > 0 s")
    integ = None
    if mode == "rigid":
        sim = RigidSimulator(model, params, options)
    elif sticking and model.stopper:
        sim = StickingSimulator(model, params, options)
        integ = sim.full or sim.compliant   # impact windows re-integrated with the caller's step budget
    else:
        sim = integ = Integrator(model, params, options)
    error = None
    try:
        res: SimResult = sim.run(x0, t_end, progress=progress)
    except IntegrationError as exc:
        res, error = exc.result, exc
    found, unresolved = list(res.impacts), list(res.unresolved)
    if integ is not None and impacts and integ.has_impulse:
        finder = ImpactFinder(integ)
        found = sorted(found + finder.find(res.trajectory), key=lambda im: im.t)
        unresolved += finder.unresolved
    duration = model.impact_duration(params.values) if model.stopper and model.has("contact_end") else None
    run = Run(model.scene, mode, params, options, x0, t_end, res.trajectory, found, res.phases, res.switches,
              _series(model, params, res.trajectory), duration, unresolved)
    if error is not None:
        raise SimulationError(str(error), run)
    return run


def _series(model: Model, params: Parameters, traj: Trajectory) -> dict[str, np.ndarray]:
    out = {}
    n = len(traj.t)
    for name in SERIES:
        if model.has(name) and n:
            out[name] = np.array(model.function(name).map(n)(traj.x.T, list(params.vector))).ravel()
    if traj.impulse is not None:
        out["impulse"] = traj.impulse[:, 0] if traj.impulse.shape[1] == 1 else traj.impulse
    return out
