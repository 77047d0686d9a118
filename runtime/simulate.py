"""One call from a scene name and settings to an analysed run: ``simulate(...) -> Run``.

Modes: ``compliant`` (the scene's smooth contact, CVODES or IDAS) and ``rigid`` (event-driven
Newton impacts with sticking, the k -> infinity reference). Both give a Trajectory, a list of
impacts, the requested outputs on the samples, and a Summary (cycles, periods, fits, energy, H).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import metadata

import numpy as np

from . import analysis
from .impacts import Impact, ImpactFinder
from .integrate import IntegrationError, Integrator, SolverOptions, Trajectory
from .model import Model, Parameters, SettingError
from .rigid import Phase, RigidSimulator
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
    series: dict[str, np.ndarray] = field(default_factory=dict)
    summary: analysis.Summary | None = None
    nominal_duration: float | None = None
    unresolved: list = field(default_factory=list)   # (t0, t1, reason) of contact windows not measured
    stick_switches: list = field(default_factory=list)   # sticking.StickSwitch per entry into sticking
    handovers: list = field(default_factory=list)        # sticking.Handover per cascade done rigidly

    @property
    def ok(self) -> bool:
        return self.trajectory.ok

    def metadata(self) -> dict:
        """JSON-ready description of the run (no arrays)."""
        tr = self.trajectory
        return {
            "scene": self.scene, "mode": self.mode,
            "parameters": {"given": self.params.given, "values": self.params.values},
            "solver": {k: (v if not isinstance(v, float) or np.isfinite(v) else str(v))
                       for k, v in self.options.__dict__.items()},
            "x0": [float(v) for v in self.x0], "t_end": self.t_end,
            "stats": tr.stats, "wall_time_s": tr.wall,
            "failure": None if tr.ok else {"t": tr.failure.t, "x": [float(v) for v in tr.failure.x],
                                           "t_next": tr.failure.t_next, "reason": tr.failure.reason},
            "t_reached": float(tr.t[-1]),
            "nominal_impact_duration_s": self.nominal_duration,
            "summary": self.summary.as_dict() if self.summary else None,
            "impacts": [im.as_dict() for im in self.impacts],
            "unresolved_contact_windows": [{"t0": a, "t1": b, "reason": r} for a, b, r in self.unresolved],
            "phases": [p.__dict__ for p in self.phases],
            "stick_switches": [sw.__dict__ for sw in self.stick_switches],
            "rigid_handovers": [h.__dict__ for h in self.handovers],
            "versions": {name: _version(name) for name in ("selfimpact", "casadi", "numpy")},
        }


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


class SimulationError(RuntimeError):
    """A run that stopped early; ``run`` holds everything computed (and analysed) up to the stop."""

    def __init__(self, message: str, run: Run):
        super().__init__(message)
        self.run = run


def simulate(scene: str | Model, settings: dict[str, float] | None = None, *, t_end: float | None = None,
             x0=None, options: SolverOptions | None = None, mode: str = "compliant",
             impacts: bool = True, sticking: bool = True, progress=None) -> Run:
    """Run a generated scene. ``settings``: free parameters by name (chi or c, k, r, ...).

    Raises SimulationError (carrying the partial, analysed Run) when the integration fails.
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
    error = None
    phases: list[Phase] = []
    switches: list = []
    handovers: list = []
    rigid_impacts: list = []
    integ = None
    found: list[Impact] = []
    if mode == "rigid":
        sim = RigidSimulator(model, params, options)
        try:
            rr = sim.run(x0, t_end, progress=progress)
        except IntegrationError as exc:
            rr, error = exc.rigid, exc
        traj, found, phases = rr.trajectory, rr.impacts, rr.phases
    elif sticking and model.stopper and _can_stick(model):
        sim = StickingSimulator(model, params, options)
        integ = sim.full or sim.compliant   # impact windows re-integrated with the caller's step budget
        try:
            traj, phases = sim.run(x0, t_end, progress=progress)
        except IntegrationError as exc:
            traj, phases, error = exc.partial, exc.phases, exc
        switches = sim.switches
        handovers, rigid_impacts = sim.handovers, sim.rigid_impacts
    else:
        integ = Integrator(model, params, options)
        try:
            traj = integ.run(x0, t_end, progress=progress)
        except IntegrationError as exc:
            traj, error = exc.partial, exc
    unresolved = []
    if mode != "rigid":
        if impacts and model.stopper and integ.has_impulse:
            finder = ImpactFinder(integ)
            found = finder.find(traj)
            unresolved = finder.unresolved
        found = sorted(found + rigid_impacts, key=lambda im: im.t)
    duration = model.impact_duration(params.values) if model.stopper and model.has("contact_end") else None
    run = Run(model.scene, mode, params, options, x0, t_end, traj, found, phases,
              _series(model, params, traj), None, duration, unresolved if mode == "compliant" else [],
              switches, handovers)
    if "energy" in run.series and "angular_momentum" in run.series and len(traj.t) > 1:
        run.summary = analysis.summarise(traj.t, run.series["energy"], run.series["angular_momentum"], found)
    if error is not None:
        raise SimulationError(str(error), run)
    return run


def _can_stick(model: Model) -> bool:
    """The sticking mode needs the contact torque (to take it out) unless k and c are free."""
    return model.has("contact_torque") or ("k" in model.free and "c" in model.free)


def _series(model: Model, params: Parameters, traj: Trajectory) -> dict[str, np.ndarray]:
    out = {}
    n = len(traj.t)
    for name in SERIES:
        if model.has(name) and n:
            out[name] = np.array(model.function(name).map(n)(traj.x.T, list(params.vector))).ravel()
    if traj.impulse is not None:
        out["impulse"] = traj.impulse
    return out
