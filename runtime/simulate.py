"""One call from a scene name and settings to a measured run: ``simulate(...) -> Run``.

Modes: ``compliant`` (the scene's smooth contact, CVODES or IDAS, with the sticking mode by default) and
``rigid`` (event-driven Newton impacts with sticking, the k -> infinity reference). Every simulator
returns one ``SimResult`` (samples, impacts, phases, mode switches, status); ``Run`` adds the scene, the
settings and the requested outputs on the samples. Cycles and fits are the analysis stage's
(``selfimpact.analysis.summarise_run``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from importlib import metadata
from pathlib import Path

import casadi as ca
import numpy as np

from selfimpact.choices import MODES
from selfimpact.numeric import is_real

from . import checks, interrupt, simulators
from .contact import START_PENETRATION, padded_map
from .cstep import check_engine
from .impacts import ImpactFinder
from .integrate import SolverOptions
from .model import Model, Parameters, SettingError
from .plant import Plant
from .result import Failure, Impact, IntegrationError, ModeSwitch, Phase, SimResult, Trajectory

SERIES = ("energy", "angular_momentum", "contact_torque", "knee_angle", "penetration", "joint_angles")


@dataclass
class Run:
    """Everything a run produced (``simulate``'s result). Arrays are on the samples ``t`` (``trajectory.t``); the
    states are ``x``, each series also an attribute (``run.energy``).

    Attributes
    ----------
    scene : str
        The scene's name.
    mode : {"compliant", "rigid"}
        The scene's smooth contact, or event-driven Newton impacts.
    params : Parameters
        The parameters used: ``params.given`` as set, ``params.values`` every parameter in SI units (c in
        N m s/rad, k in N m/rad, with the resolved chi).
    options : SolverOptions
        The integrator settings.
    x0 : numpy.ndarray
        Initial state (NX,): theta1 .. thetaN [rad], omega1 .. omegaN [rad/s] (two links: theta1, theta2,
        omega1, omega2).
    t_end : float
        Requested end time [s] (``trajectory.t[-1]`` is where the run got to).
    trajectory : Trajectory
        The samples, solver statistics, wall time and failure.
    impacts : list of Impact
        Every measured impact, in time order (contacts below the gap's resolution removed, see
        ``below_resolution``).
    phases : list of Phase
        Stretches of one mode.
    switches : list of ModeSwitch
        Entries into the sticking mode and handovers to the rigid mode.
    series : dict
        The scene's outputs on the samples, each (n,), or (n, m) for one column per stopper or joint where the
        scene has several: ``energy`` [J] (kinetic + potential + the stoppers' elastic energy; the mechanical
        energy in the rigid mode), ``angular_momentum`` H about the hip [kg m^2/s], ``contact_torque`` [N m],
        ``knee_angle`` theta2 - theta1 [rad] (two-link format), ``joint_angles`` [rad], ``gap`` the signed
        gaps delta [rad] (> 0 inside the stopper) and ``penetration`` max(delta, 0) [rad]; ``impulse`` the
        contact impulses int T dt [N m s] (compliant mode).
    nominal_duration : float or None
        Impact duration of the reduced oscillator at these parameters [s] (eq 18); None without a contact, or
        where it depends on the configuration (a chain's stoppers: each impact's own follows from its
        ``inertia``).
    unresolved : list of tuple
        Contact windows that could not be measured: (t0 [s], t1 [s], reason).
    below_resolution : list of Impact
        Contacts closing slower than the gap's resolution, not counted as impacts.
    verdict : runtime.checks.Verdict
        The run's own checks.
    links : tuple of str
        The scene's links, proximal to distal (the state is their angles, then their rates).
    contact_specs : tuple of dict
        The scene's stoppers as emitted: name, joint (link index) and joint_name, side, damping, the names of
        their parameters (``parameters``: angle, k, c or xi, r) and functions.
    two_link : bool
        The scene is in the two-link format (the paper's knee with bare parameter names; ``Model.two_link``).
    simulator : dict
        What ran: ``simulator`` (compliant, sticking, rigid or cstep), ``solver``, ``contacts``.
    dt_measure : float
        The sample interval the run was simulated and measured on [s]: ``options.dt_out``, or a whole part of it
        of at most 1e-3 s (the trajectory is then taken from it at dt_out; impacts never depend on the output
        grid).
    start_projected : dict
        The gaps [rad] by stopper that a start at most 1e-12 rad inside its stoppers had, removed by moving it
        onto them (``x0`` is the moved start); empty when the start was clear.
    """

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
    unresolved: list = field(default_factory=list)
    below_resolution: list[Impact] = field(default_factory=list)
    verdict: checks.Verdict = field(default_factory=lambda: checks.Verdict(()))
    links: tuple[str, ...] = ("upper", "lower")
    contact_specs: tuple[dict, ...] = ()
    #: the scene is in the two-link format (the paper's; ``Model.two_link``)
    two_link: bool = True
    #: what ran (``Simulator.describe``): the method, the solver, the number of contacts
    simulator: dict = field(default_factory=dict)
    start_projected: dict = field(default_factory=dict)
    dt_measure: float = math.nan

    def __getattr__(self, name: str):
        """A series by name, as an attribute (``run.energy`` is ``run.series["energy"]``)."""
        series = self.__dict__.get("series") or {}
        if name in series:
            return series[name]
        raise AttributeError(f"{type(self).__name__!r} has no attribute {name!r} (series: {', '.join(series)})")

    @property
    def t(self) -> np.ndarray:
        """Sample times [s] (``trajectory.t``)."""
        return self.trajectory.t

    @property
    def x(self) -> np.ndarray:
        """States (n, NX) (``trajectory.x``)."""
        return self.trajectory.x

    @property
    def ok(self) -> bool:
        """Whether the integration reached t_end."""
        return self.trajectory.ok

    @property
    def status(self) -> str:
        """'ok', 'failed' (the integration stopped early) or 'interrupted' (by a signal)."""
        if self.ok:
            return "ok"
        return "interrupted" if self.trajectory.failure.reason.startswith("interrupted") else "failed"

    @property
    def stick_switches(self) -> list[ModeSwitch]:
        """The entries of a compliant run into the sticking mode."""
        return [s for s in self.switches if s.kind == "stick"]

    @property
    def handovers(self) -> list[ModeSwitch]:
        """The chatter cascades of a compliant run finished by the rigid mode."""
        return [s for s in self.switches if s.kind == "handover"]

    def metadata(self) -> dict:
        """JSON-ready description of the run (no arrays): the sidecar's fields (documented field by field in
        the docs' "Sidecar" page), less those ``runtime.results.save`` and the CLI add."""
        tr = self.trajectory
        return {
            "scene": self.scene, "mode": self.mode, "status": self.status, "simulator": dict(self.simulator),
            "parameters": {"given": self.params.given, "values": self.params.values},
            "solver": {k: (v if not isinstance(v, float) or np.isfinite(v) else str(v))
                       for k, v in self.options.__dict__.items()},
            "x0": [float(v) for v in self.x0], "t_end": self.t_end, "start_projected": dict(self.start_projected),
            "dt_measure_s": self.dt_measure,
            "links": list(self.links),
            "stoppers": [{k: spec[k] for k in ("name", "joint", "joint_name", "side", "damping") if k in spec}
                         for spec in self.contact_specs],
            "stats": tr.stats, "wall_time_s": tr.wall,
            "failure": None if tr.ok else {"t": tr.failure.t, "x": [float(v) for v in tr.failure.x],
                                           "t_next": tr.failure.t_next, "reason": tr.failure.reason},
            "t_reached": float(tr.t[-1]),
            "nominal_impact_duration_s": self.nominal_duration,
            "checks": self.verdict.as_dict(),
            "impacts": [im.as_dict() for im in self.impacts],
            "contacts_below_resolution": len(self.below_resolution),
            "unresolved_contact_windows": [{"t0": a, "t1": b, "reason": r} for a, b, r in self.unresolved],
            "phases": [p.__dict__ for p in self.phases],
            "stick_switches": [_fields(s, ("contact", "t", "speed", "penetration", "energy_lost"))
                               for s in self.stick_switches],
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
    """A run that stopped early (a ``RuntimeError``), raised by ``simulate``.

    Parameters
    ----------
    message : str
        Where and why (the ``Failure``'s text).
    run : Run
        Everything computed and measured up to the stop; ``run.status`` is ``failed`` or ``interrupted``.

    Attributes
    ----------
    run : Run
    """

    def __init__(self, message: str, run: Run):
        super().__init__(message)
        self.run = run


def simulate(scene: str | Model, settings: dict[str, float] | None = None, *, t_end: float | None = None,
             x0=None, options: SolverOptions | None = None, mode: str = "compliant",
             impacts: bool = True, sticking: bool | None = None, start_inside: bool = False,
             progress=None) -> Run:
    """Run a generated scene: integrate, measure every impact, and judge the run.

    Joint torques are held at zero (every run is passive).

    Parameters
    ----------
    scene : str, Path or Model
        A scene name (``"paper"``), a generated folder, or a loaded ``Model``.
    settings : dict, optional
        Free parameters by name (``Model.settable``: chi or c, k, r, geometry where free), e.g.
        ``{"chi": 0.8}``; the scene's nominal values for the rest.
    t_end : float, optional
        End time [s]; default the scene's.
    x0 : array_like, optional
        Initial state (theta1 .. thetaN [rad], omega1 .. omegaN [rad/s]); default the scene's.
    options : SolverOptions, optional
        Integrator settings; default ``SolverOptions()``.
    mode : {"compliant", "rigid"}
        The scene's smooth contacts, or event-driven Newton impacts with locked stoppers (the k -> infinity
        reference): by CVODES or IDAS, or with ``options.solver = "cstep"`` by the generated C step.
    impacts : bool
        Measure each compliant impact (from the samples either side of it, ``runtime.bracket``; re-integrating
        the contact windows where that is not clean).
    sticking : bool or None
        Let a compliant run switch to the rigid sticking mode when the links press together slowly (and
        hand unaffordable chatter cascades to the rigid mode); False for the plain formulation. None (the
        default): on for a scene with a stopper.
    start_inside : bool
        Let a compliant run start with a stopper compressed (a gap above 1e-12 rad, its spring loaded with
        k delta^2 / 2); False (the default) refuses such a start, as the scene reader does, naming the stopper.
        The rigid mode always refuses it.
    progress : callable, optional
        Called with the current time [s] as the run advances.

    Returns
    -------
    Run

    Raises
    ------
    SettingError
        A bad setting, option, state or horizon (nothing is run).
    SimulationError
        The integration failed or was interrupted; ``.run`` is the partial run, measured and judged.

    Examples
    --------
    >>> from selfimpact.runtime import simulate
    >>> run = simulate("paper", {"chi": 0.8}, t_end=1.0)
    >>> len(run.impacts), round(run.impacts[0].chi, 4), run.verdict.status
    (6, 0.8, 'pass')
    """
    if progress is not None and not callable(progress):
        raise SettingError(f"progress = {progress!r}: allowed None or a callable taking the time [s]")
    return _execute(_request(scene, settings, t_end, x0, options, mode, impacts, sticking, start_inside), progress)


@dataclass(frozen=True)
class _Request:
    """One run, its inputs checked and resolved: the plant (the model at its parameters), the method the registry
    runs it with, the solver options, the start and the horizon."""

    plant: Plant
    mode: str
    method: str
    options: SolverOptions
    x0: np.ndarray
    t_end: float
    impacts: bool
    projected: dict


def _request(scene, settings, t_end, x0, options, mode, impacts, sticking, start_inside) -> _Request:
    """``simulate``'s arguments checked (SettingError naming the argument, the value and what is allowed) and
    resolved once: nothing below goes back to the Model with a dict."""
    if not isinstance(scene, (str, Path, Model)):
        raise SettingError(f"scene = {scene!r}: allowed a scene name, a generated folder (str or Path) or a Model")
    model = scene if isinstance(scene, Model) else Model.load(scene)
    if not isinstance(mode, str) or mode not in MODES:
        raise SettingError(f"mode = {mode!r}: allowed {' | '.join(MODES)}")
    for name, flag in (("impacts", impacts), ("sticking", True if sticking is None else sticking),
                       ("start_inside", start_inside)):
        if not isinstance(flag, (bool, np.bool_)):
            raise SettingError(f"{name} = {flag!r}: allowed True or False" + (" or None" if name == "sticking" else ""))
    sticking = bool(model.stopper) if sticking is None else bool(sticking)
    if settings is not None and not isinstance(settings, dict):
        raise SettingError(f"settings = {settings!r}: allowed a dict of name -> number, e.g. {{'chi': 0.8}}")
    params = model.parameters(settings)
    if options is not None and not isinstance(options, SolverOptions):
        raise SettingError(f"options = {options!r}: allowed a SolverOptions (for a dict d: SolverOptions(**d))")
    options = (options or SolverOptions()).check()
    x0 = model.initial_state.copy() if x0 is None else _state(x0, model)
    if not (start_inside and mode == "compliant"):
        check_start(model, params, x0, hint=mode == "compliant")
    t_end = model.t_end if t_end is None else _number("t_end", t_end)
    check_horizon(t_end, options.dt_out)
    check_engine(model, mode, options)
    method = "rigid" if mode == "rigid" else "sticking" if sticking and model.stopper else "compliant"
    plant = model.remember(("plant", tuple(params.vector)), lambda: Plant(model, params))
    x0, projected = (x0, {}) if start_inside and mode == "compliant" else _onto_stoppers(plant, x0)
    return _Request(plant, mode, method, options, x0, t_end, bool(impacts), projected)


def _onto_stoppers(plant: Plant, x0: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
    """A start at most START_PENETRATION inside a stopper moved onto it (``Mechanics.project``), and the gaps
    removed by stopper [rad]; a start clear of every stopper unchanged."""
    gaps = {c.name: float(c.gap(x0)[0]) for c in plant.contacts}
    inside = {name: g for name, g in gaps.items() if g > 0}
    if not inside or not (plant.model.has("mass_matrix") and plant.model.has("forcing")):
        return x0, {}
    return plant.mechanics.project(x0), inside


def _execute(req: _Request, progress) -> Run:
    """Run the request's simulator on the measuring grid, measure the compliant impacts, judge the run on the
    output grid."""
    model, params = req.plant.model, req.plant.params
    inner = _measuring(req.options, req.t_end)
    # one simulator per model, parameters and options, reused by later runs: building one (its CasADi
    # Functions, integrators and maps) was ~5 ms of a 38 ms 2 s run. Simulators keep no state between runs.
    make = simulators.select(req.method, inner.solver)
    sim = model.remember(("simulator", req.method, tuple(params.vector), inner), lambda: make(req.plant, inner))
    error = None
    try:
        res: SimResult = sim.run(req.x0, req.t_end, progress=progress)
    except IntegrationError as exc:
        res, error = exc.result, exc
    error = error or _short(res, req.t_end)
    found, unresolved, error = _measure(getattr(sim, "measurer", None) if req.impacts else None, res, error)
    traj = _output_samples(res.trajectory, req.options.dt_out, inner.dt_out)
    duration = (model.impact_duration(params.values) if model.stopper and model.two_link and model.has("contact_end")
                else None)
    run = Run(model.scene, req.mode, params, req.options, req.x0.copy(), req.t_end, traj, found, res.phases,
              res.switches, _series(model, params, traj, req.mode, res.phases), duration, unresolved,
              links=model.links, contact_specs=model.contact_specs, two_link=model.two_link,
              simulator=sim.describe(), start_projected=dict(req.projected), dt_measure=inner.dt_out)
    run.impacts, run.below_resolution = checks.screen_impacts(model, run)
    run.verdict = checks.judge(model, run, run.below_resolution)
    if error is not None:
        raise SimulationError(str(error), run)
    return run


def _short(res: SimResult, t_end: float) -> IntegrationError | None:
    """A run that ended before t_end without saying why is a failure, never 'ok' (one that reached no time was)."""
    tr = res.trajectory
    if tr.failure is None and tr.t[-1] < t_end - 1e-9 * max(1.0, t_end):
        tr.failure = Failure(float(tr.t[-1]), tr.x[-1].copy(), t_end, f"the simulator stopped at t = {tr.t[-1]:.9g} "
                             f"s, before t_end = {t_end:.9g} s, without a reason")
        return IntegrationError(tr.failure, res)
    return None


#: the coarsest sample interval the simulators run on [s]: their sticking switch looks at samples, their step
#: budget is per sample interval and the impact measurement brackets each contact between samples, so an output
#: grid of 0.25 s measured 16 of the 56 impacts of the paper's chi = 0.4 over 3 s. A coarser output grid is
#: taken from this one
MEASURE_DT = 1e-3
#: the most samples a run is measured on (past it the measuring grid is coarser than MEASURE_DT)
MEASURE_SAMPLES = 5_000_000


def _measuring(options: SolverOptions, t_end: float) -> SolverOptions:
    """The options the simulator runs with: the output interval divided into whole parts of at most MEASURE_DT
    (at most MEASURE_SAMPLES of them over the run); unchanged for the C step, which locates its events inside
    each fixed step."""
    parts = math.ceil(options.dt_out / MEASURE_DT - 1e-9)
    parts = min(parts, max(1, math.floor(MEASURE_SAMPLES * options.dt_out / t_end)))
    if parts <= 1 or options.solver == "cstep":
        return options
    return replace(options, dt_out=options.dt_out / parts)


def _output_samples(traj: Trajectory, dt_out: float, dt: float) -> Trajectory:
    """The samples on the output grid t0 + i dt_out (at exactly those times), with every sample off the measuring
    grid t0 + j dt (both sides of an event), both sides of a jump, and the last sample."""
    if dt == dt_out or len(traj.t) < 2:
        return traj
    t0 = traj.t[0]
    j = (traj.t - t0) / dt
    on_grid = np.abs(j - np.round(j)) <= 1e-9 * np.maximum(1.0, np.abs(j))
    ratio = round(dt_out / dt)
    output = on_grid & (np.round(j).astype(np.int64) % ratio == 0)
    jump = np.zeros(len(traj.t), dtype=bool)
    jump[1:] |= traj.t[1:] == traj.t[:-1]
    jump[:-1] |= traj.t[1:] == traj.t[:-1]
    keep = output | ~on_grid | jump
    keep[[0, -1]] = True
    t = np.where(output, t0 + np.round(j / ratio) * dt_out, traj.t)[keep]
    return Trajectory(t, traj.x[keep], None if traj.impulse is None else traj.impulse[keep], traj.stats, traj.wall,
                      traj.failure)


def _measure(integ, res: SimResult, error):
    """The run's impacts (the simulator's own, and the compliant ones measured on ``integ``, which re-integrates
    their windows; None: not measured), the windows left unmeasured, and the error to raise (an interrupt while
    measuring keeps the run, unmeasured, and says so)."""
    found, unresolved = list(res.impacts), list(res.unresolved)
    if integ is None or not integ.has_impulse:
        return found, unresolved, error
    finder = ImpactFinder(integ)
    try:
        found = sorted(found + finder.find(res.trajectory), key=lambda im: im.t)
    except interrupt.Interrupted as exc:
        tr = res.trajectory
        if tr.failure is None:
            tr.failure = Failure(float(tr.t[-1]), tr.x[-1].copy(), float(tr.t[-1]),
                                 f"interrupted by {exc.args[0]} while measuring impacts (the trajectory is "
                                 "complete; its compliant impacts were not measured)")
            error = IntegrationError(tr.failure, res)
    return found, unresolved + finder.unresolved, error


#: the shortest output interval [s] (and so the shortest run): the simulators take times within 1e-12 s x max(1,
#: t_end / 1 s) as one; past t_end = 1 s, MAX_SAMPLES keeps dt_out far above that
RESOLUTION = 1e-10
#: the most output samples a run may hold (each ~100 bytes with its outputs: ~5 GB)
MAX_SAMPLES = 50_000_000


def _number(name: str, value) -> float:
    if not is_real(value):
        raise SettingError(f"{name} = {value!r}: allowed a real number")
    try:
        return float(value)
    except OverflowError:
        raise SettingError(f"{name} = {repr(value)[:20]}... ({len(repr(value))} digits): allowed a real number "
                           "within the float range") from None


#: the largest start angle [rad]: its ulp (1.1e-13 rad) stays below the stoppers' start tolerance START_PENETRATION
MAX_ANGLE = 1e3


def _state(x0, model: Model) -> np.ndarray:
    n = model.nq
    names = ("theta1, theta2 [rad], omega1, omega2 [rad/s]" if n == 2 else
             f"theta1 .. theta{n} [rad], omega1 .. omega{n} [rad/s]")
    allowed = f"allowed {model.nx} finite numbers ({names})"
    if isinstance(x0, (str, bytes, dict)):
        raise SettingError(f"initial state x0 = {x0!r}: {allowed}")
    try:
        x = np.asarray(x0)
    except (TypeError, ValueError):
        raise SettingError(f"initial state x0 = {x0!r}: {allowed}") from None
    if x.shape != (model.nx,) or x.dtype.kind not in "iuf" or not np.all(np.isfinite(x.astype(float))):
        raise SettingError(f"initial state x0 = {x0!r}: {allowed}")
    x = x.astype(float)
    if np.max(np.abs(x[:n])) > MAX_ANGLE:
        raise SettingError(f"initial state x0 = {x.tolist()!r}: allowed angles within +-{MAX_ANGLE:g} rad (a larger "
                           "angle's rounding exceeds the stoppers' 1e-12 rad tolerance; angles are not wrapped)")
    return x


def check_start(model: Model, params: Parameters, x0, *, hint: bool = False) -> None:
    """Refuse a start inside a stopper: a gap above START_PENETRATION (the scene reader's and the rigid mode's
    bound) names the stopper and its penetration. Compressed by 0.1 rad at k = 1e12 N m/rad a stopper would push
    with 1e11 N m and store 5e9 J: the run that follows (the hip spun through hundreds of turns) is the model's,
    but no leg's. ``hint``: name simulate's way round it."""
    for contact in model.contacts(params):
        gap = float(contact.gap(x0)[0])
        if gap > START_PENETRATION:
            raise SettingError(f"initial state x0 = {[float(v) for v in x0]}: {gap:.6g} rad penetration of the "
                               f"{contact.name} stopper (k delta^2 / 2 = {contact.k * gap * gap / 2:.3g} J stored); "
                               f"allowed a start with every stopper's gap <= {START_PENETRATION:g} rad" +
                               (" (a compliant run may start compressed with start_inside, --start-inside)"
                                if hint else ""))


def check_horizon(t_end: float, dt_out: float) -> None:
    """Refuse a horizon with no output interval, or one whose samples would not fit in memory."""
    if not (np.isfinite(t_end) and t_end > 0):
        raise SettingError(f"t_end = {t_end!r}: allowed t_end > 0 s")
    if dt_out < RESOLUTION:
        raise SettingError(f"dt_out = {dt_out:g} s: allowed dt_out >= {RESOLUTION:g} s (the simulators take times "
                           "within 1e-12 s of each other as one)")
    if t_end < dt_out:
        raise SettingError(f"t_end = {t_end:g} s is shorter than one output interval dt_out = {dt_out:g} s: "
                           f"allowed t_end >= dt_out (lower dt_out for a short run)")
    samples = t_end / dt_out
    if samples > MAX_SAMPLES:
        raise SettingError(f"t_end = {t_end:g} s at dt_out = {dt_out:g} s needs {samples:.3g} samples (about "
                           f"{samples * 100 / 1e9:.3g} GB): allowed at most {MAX_SAMPLES:.0e} samples; raise dt_out "
                           "or shorten t_end")


def _series(model: Model, params: Parameters, traj: Trajectory, mode: str,
            phases: list[Phase]) -> dict[str, np.ndarray]:
    """The scene's outputs on the samples, evaluated by one mapped Function. Wherever the rigid model ran (the
    rigid mode, or a chatter cascade handed to it) the energy is the rigid model's T + V: the contacts'
    elastic terms belong to the compliant model."""
    out = {}
    n = len(traj.t)
    names = [name for name in SERIES if model.has(name)]
    rigid = np.zeros(n, dtype=bool)
    if mode == "rigid":
        rigid[:] = True
    for p in phases:
        if p.mode.startswith("rigid-"):
            rigid |= (traj.t > p.t0) & (traj.t <= p.t1)
    swap = "energy" in names and model.has("mechanical_energy") and rigid.any()
    if swap:
        names.append("mechanical_energy")
    if names and n:
        def build():
            x = ca.SX.sym("x", traj.x.shape[1])
            p = ca.DM(list(params.vector))
            return ca.Function("series", [x], [ca.vertcat(*[model.function(k)(x, p) for k in names])]), {}

        every, maps = model.remember(("series", tuple(names), tuple(params.vector)), build)
        values = padded_map(maps, "series", every, (traj.x,)).T
        row = 0
        for k in names:   # one row per entry: a scene with several stoppers has a column per stopper
            size = model.function(k).size1_out(0)
            out[k] = values[row] if size == 1 else values[row:row + size].T
            row += size
    if swap:
        out["energy"] = np.where(rigid, out.pop("mechanical_energy"), out["energy"])
    if "penetration" in out:    # the emitted output is the signed gap: named so, and the penetration its part > 0
        named = {}
        for name, values in out.items():
            if name == "penetration":
                named["penetration"], named["gap"] = np.maximum(values, 0.0), values
            else:
                named[name] = values
        out = named
    if traj.impulse is not None:
        out["impulse"] = traj.impulse[:, 0] if traj.impulse.shape[1] == 1 else traj.impulse
    return out
