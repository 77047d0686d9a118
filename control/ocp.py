"""Optimal control and identification on a generated scene with CasADi (exact derivatives throughout).

- ``swing``: direct multiple shooting with ``casadi.Opti`` and IPOPT. The dynamics are the scene's
  generated ``ode`` integrated by fixed-step RK4 inside each control interval, so every derivative IPOPT
  sees comes from CasADi's AD of the generated SX (no finite differences). The contact must be smooth on
  the NLP's step: k = 10 N m/rad gives omega0 = sqrt(k / I) = 370 rad/s (an impact of ~8 ms, resolved by
  2.5 ms RK4 substeps, omega0 h = 0.93 < 2.8, RK4's stability limit) and r = 1e3 keeps r v / omega0 >> 1
  for impacts faster than ~0.4 rad/s. Measured: with 1 s and a linear initial guess IPOPT did not
  converge in 1000 iterations (NaN in the RK4 rollouts of wild iterates); with T = 0.5 s (one forward
  half-swing) and the passive swing as the initial guess it converges.
  Those values (T = 0.5 s, u_max = 0.5 N m, k = 10 N m/rad, r = 1e3) were tuned on the ``swing`` scene (0.1 kg,
  0.1 m links); on any other leg the defaults are scaled from them (``defaults``: T with sqrt(l / g), u_max
  with the leg's gravity torque, k keeping omega0 T), and bounds, target and end condition are arguments. A
  failed solve names the constraint that makes the problem infeasible (``SwingResult.binding``), found by
  solving again without each bound in turn (within widening trust regions: ``_Problem.diagnose``). Nothing
  is printed unless ``print_level`` > 0 (``quiet``). The "NaN/Inf detected for output g"
  warnings CasADi gave are IPOPT's second-order corrections: from the passive swing the first full Newton
  step is rejected (``swing``, N = 25: the knee 0.47 rad into its stopper at a node, rollouts reaching 100
  rad/s, the constraint violation 576 against 13), and the correction computed from that residual lands
  further out, where the omega^2 terms overflow over an interval's 16 RK4 stages; IPOPT rejects the
  correction ("SOC step rejected due to evaluation error") and backtracks. Every expression of the generated
  ode is finite for finite arguments (tanh, sin, cos, a mass-matrix determinant bounded away from 0), so
  there is no domain to guard; with ``max_soc = 0`` the count is 0 (measured on ``swing`` at N = 20 .. 30
  and 50, and on the tutorial's leg) but IPOPT takes 193 iterations instead of 76 on the default swing, so
  the corrections stay and their failures are counted (``SwingResult.nonfinite_evaluations``).
- ``plot``: the figure of a solution (``control.plot``).
- ``resimulate``: the optimal piecewise-constant torque applied open loop to the scene's own model (its k and
  r unless given; compliant CVODES with the sticking mode), to say how far the result lands from the target.
- ``identify`` (``control.identify``): least squares through CVODES (forward sensitivities from CasADi) on
  sampled angles, for the damping ratio xi (hence chi) and log10 k, by Levenberg-Marquardt.

Every argument is checked before anything is built (``arguments``): a bad one raises the engine's
``SettingError`` naming it, its value and the allowed range.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from selfimpact.numeric import first_moment
from selfimpact.runtime import SettingError
from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.plant import Plant
from selfimpact.runtime.simulate import check_start
from selfimpact.runtime.simulators.sticking import StickingSimulator

from . import arguments, quiet
from .identify import MAX_SAMPLES, Identification, identify  # noqa: F401 (the control API's identification)


@dataclass(frozen=True)
class Scales:
    """The size of a leg, from which the swing problem's defaults are scaled.

    Attributes
    ----------
    torque : float
        g sum_k m_k (l_1 + ... + l_(k-1) + d_k) [N m]: the hip torque that holds the straight leg horizontal
        (two links: g (m1 d1 + m2 (l1 + d2))).
    time : float
        sqrt((l_1 + ... + l_N) / g) [s]: the time scale of a swing.
    inertia : float
        The smallest effective inertia I = 1 / (e^T M^-1 e) of the scene's stoppers at its start [kg m^2] (eq 20;
        the paper's knee: constant on the stopper).
    """

    torque: float
    time: float
    inertia: float


#: the ``swing`` scene's scales (uniform rods of 0.1 kg and 0.1 m, g = 9.81 m/s^2), on which the defaults
#: T = 0.5 s, u_max = 0.5 N m and k = 10 N m/rad were tuned (see the module docstring)
# (written as ``scales`` computes them, so that the ratios are exactly 1 on that scene: the NLP is sensitive
# to the last bit of u_max there -- measured: 0.5 N m converges in 71 iterations, 0.5 + 1 ulp does not in 1000)
REFERENCE = Scales(torque=9.81 * (0.1 * 0.05 + 0.1 * (0.1 + 0.05)), time=math.sqrt((0.1 + 0.1) / 9.81),
                   inertia=7.291666666666669e-05)
REFERENCE_T, REFERENCE_U_MAX, REFERENCE_K, DEFAULT_R = 0.5, 0.5, 10.0, 1e3

#: end conditions of the swing problem at t = T, by name
ENDS = {
    "stopper": "theta1 = target, the knee against its stopper, at rest",
    "rest": "theta1 = target, at rest (the knee anywhere)",
    "angle": "theta1 = target (rates free)",
}


def scales(model: Model, settings: dict[str, float] | None = None) -> Scales:
    """The torque, time and inertia scales of ``model`` at ``settings``.

    Parameters
    ----------
    model : selfimpact.runtime.Model
        A generated scene with a contact.
    settings : dict, optional
        Free parameters by name (e.g. ``{"m1": 7.0}`` on a scene with free geometry); the scene's nominal
        values otherwise.

    Returns
    -------
    Scales
    """
    params = arguments.model(model).parameters(settings)
    v = params.values
    n = model.nq
    moment = first_moment(*([v[f"{stem}{i}"] for i in range(1, n + 1)] for stem in "mld"), 0)
    arm = sum(v[f"l{i}"] for i in range(1, n + 1))
    # the smallest effective inertia at the start: the NLP's one k then keeps every stopper's omega0 within the
    # reference's omega0 T (a chain's ankle, with a third of the knee's inertia, would otherwise be too fast for
    # its RK4)
    inertia = min(c.inertia(model.initial_state) for c in _contacts(model, params))
    return Scales(torque=v["g"] * moment, time=math.sqrt(arm / v["g"]), inertia=inertia)


def _contacts(model: Model, params) -> list:
    """The scene's contacts; a scene without a stopper refused (the swing problem is a swing through an impact)."""
    contacts = model.contacts(params)
    if not contacts:
        raise SettingError(f"scene {model.scene!r} has no stopper: the swing problem is a swing through an impact")
    return contacts


def _stopper(model: Model, params, name: str | None):
    """The swing's stopper: ``name``, else the knee where the scene has one, else its first."""
    contacts = _contacts(model, params)
    by_name = {c.name: c for c in contacts}
    if name is not None:
        if not isinstance(name, str) or name not in by_name:
            raise SettingError(f"stopper = {arguments.shown(name)}: allowed one of the stoppers of scene "
                               f"{model.scene!r}: {', '.join(by_name)}")
        return by_name[name]
    return by_name.get("knee", contacts[0])


def hip_input(model: Model) -> int:
    """The index of the hip torque among the scene's inputs (two-link format: ``hip``; a chain: its first link's
    name, the torque at its proximal joint); SettingError without one."""
    arguments.model(model)
    name = "hip" if model.two_link else model.links[0]
    if name not in model.inputs:
        raise SettingError(f"scene {model.scene!r} has inputs {model.inputs}: the swing problem needs the hip torque "
                         f"(input {name!r})")
    return model.inputs.index(name)


def contact_settings(model: Model, chi: float, k: float | None, r: float | None) -> dict[str, float]:
    """The NLP's contact as settings: chi, k and r for every stopper where they are free (the two-link format's
    bare names; a chain's ``<stopper>.chi`` etc.). A k or r given as None is left at the scene's value."""
    given = {role: value for role, value in (("chi", chi), ("k", k), ("r", r)) if value is not None}
    if model.two_link:
        return given
    out = {}
    settable = set(model.settable)
    for spec in model.contact_specs:
        for role, value in given.items():
            name = f"{spec['name']}.{role}"
            if name in settable:
                out[name] = value
    return out


def defaults(model: Model, settings: dict[str, float] | None = None) -> dict[str, float]:
    """The swing problem's defaults for this leg, scaled from those tuned on the ``swing`` scene.

    The horizon scales with the swing's time scale, the torque bound with the leg's gravity torque, and
    the NLP's stiffness keeps omega0 T = sqrt(k / I) T at the reference's 185 (so the impact spans as many
    RK4 substeps as on the reference); r stays 1e3, since r v / omega0 is then unchanged too.

    Parameters
    ----------
    model : selfimpact.runtime.Model
        A generated scene with a hip torque and a contact.
    settings : dict, optional
        Free parameters by name (geometry, on a scene where it is free).

    Returns
    -------
    dict
        ``T`` [s], ``u_max`` [N m], ``k`` [N m/rad], ``r`` [1]. On the ``swing`` scene: 0.5 s, 0.5 N m,
        10 N m/rad, 1e3; on a 7 kg / 0.43 m thigh with a 3.5 kg / 0.45 m shank: 1.05 s, 94.9 N m,
        2.2e3 N m/rad, 1e3.
    """
    s = scales(model, settings)
    T = REFERENCE_T * s.time / REFERENCE.time
    return {"T": T, "u_max": REFERENCE_U_MAX * s.torque / REFERENCE.torque,
            "k": REFERENCE_K * (s.inertia / REFERENCE.inertia) * (REFERENCE_T / T) ** 2, "r": DEFAULT_R}


@dataclass
class SwingResult:
    """The solution (or, when IPOPT failed, the last iterate) of a swing problem.

    Attributes
    ----------
    t : numpy.ndarray
        Node times [s], shape (N + 1,).
    x : numpy.ndarray
        States at the nodes, shape (N + 1, NX): theta1 .. thetaN [rad], omega1 .. omegaN [rad/s].
    u : numpy.ndarray
        Hip torque per control interval [N m], shape (N,).
    status : str
        IPOPT's return status (``Solve_Succeeded``, ``Infeasible_Problem_Detected``, ...).
    success : bool
        Whether IPOPT converged.
    iterations : int
        IPOPT iterations of the solve that gave the result.
    cost : float
        int u^2 dt [N^2 m^2 s].
    defect : float
        Largest multiple-shooting gap [rad or rad/s].
    solve_time : float
        Wall time of the solves [s] (the diagnosis' included).
    settings : dict
        The problem as solved: chi, k, r, u_max, omega_max, T, N, substeps, target, end, ``parameters`` (the
        other free parameters set), ``stopper`` and ``scene``.
    contact_nodes : int
        Nodes with the knee in contact (penetration > 0).
    max_penetration : float
        Largest penetration at the nodes [rad].
    violations : dict
        Each constraint group's largest violation at the returned point, in its own units (rad, rad/s,
        N m): ``dynamics``, ``initial state``, ``torque bound``, ``rate bound`` (with ``omega_max``),
        ``end angle``, ``end knee on stopper`` and ``end at rest`` (as ``end`` asks).
    worst : str
        The group with the largest violation relative to its scale (1 rad for angles, 1 / ``Scales.time``
        for rates, ``u_max`` for the torque bound).
    binding : str or None
        When the solve failed, the constraint that makes the problem infeasible, found by solving again without
        each bound in turn: the first bound (``torque bound``, then ``rate bound``) whose removal lets IPOPT
        converge to a point that breaks it (``message`` says the peak torque or rate of that solution);
        with no such bound, ``worst``. None on success, and when a relaxed solve converges inside the bound
        (the problem was feasible: the failure is IPOPT's, and ``message`` says so).
    message : str
        One line saying what happened, naming ``binding`` and what to try.
    nonfinite_evaluations : int
        Evaluations of the NLP's functions that gave NaN or Inf, over every solve made (the diagnosis' too):
        IPOPT's trial points (its second-order corrections) where an RK4 rollout overflowed, each rejected by
        IPOPT, which backtracks. CasADi's warning for each is shown only at ``print_level`` > 0.
    gap : numpy.ndarray or None
        The swing stopper's gap at the nodes [rad], shape (N + 1,): > 0 compressed (the paper's knee:
        theta2 - theta1 - phi_s).
    rollout : Rollout or None
        The NLP's own motion between the nodes, at its RK4 substeps (what ``plot`` draws).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    status: str
    success: bool
    iterations: int
    cost: float
    defect: float
    solve_time: float
    settings: dict
    contact_nodes: int
    max_penetration: float
    violations: dict = field(default_factory=dict)
    worst: str = ""
    binding: str | None = None
    message: str = ""
    nonfinite_evaluations: int = 0
    gap: np.ndarray | None = None
    rollout: Rollout | None = None

    def plot(self, path=None, **options):
        """``ocp.plot(self, path, **options)``: the figure of this solution (see ``plot``)."""
        return plot(self, path, **options)


#: a closing rate below this [rad/s] where the gap reaches 0 is a touch, not an impact (``end = "stopper"``
#: brings the knee onto its stopper at rest)
TOUCH_RATE = 1e-6


@dataclass
class Rollout:
    """The NLP's motion at its RK4 substeps: from each node, the interval's torque through ``substeps`` RK4
    steps (at a converged point each interval's end meets the next node within ``SwingResult.defect``; at a
    failed one the jumps are the dynamics' violation).

    Attributes
    ----------
    t : numpy.ndarray
        Times [s], shape (N substeps + 1,).
    x : numpy.ndarray
        States, shape (N substeps + 1, NX).
    gap : numpy.ndarray
        The swing stopper's gap [rad] (> 0 compressed), shape (N substeps + 1,).
    gap_rate : numpy.ndarray
        Its rate [rad/s] (> 0 closing), shape (N substeps + 1,).
    """

    t: np.ndarray
    x: np.ndarray
    gap: np.ndarray
    gap_rate: np.ndarray

    def impacts(self) -> np.ndarray:
        """Times [s] at which the gap closes from open (< 0) to >= 0 at a closing rate of at least
        ``TOUCH_RATE``, both linearly interpolated between substeps (a start resting on the stopper is no
        impact, nor an end arriving on it at rest)."""
        g, v = self.gap, self.gap_rate
        i = np.nonzero((g[:-1] < 0) & (g[1:] >= 0))[0]
        frac = -g[i] / (g[i + 1] - g[i])
        closing = v[i] + frac * (v[i + 1] - v[i]) >= TOUCH_RATE
        return (self.t[i] + (self.t[i + 1] - self.t[i]) * frac)[closing]


def plot(result: SwingResult, path=None, **options):
    """The figure of a swing solution: angles, rates, the stopper's gap and the torque against t, with the
    bounds, the stopper and the impacts marked and a caption stating the problem and the outcome; written as
    PNG, SVG and PDF when ``path`` is given. See ``selfimpact.control.plot.swing_figure`` for the options.

    Examples
    --------
    >>> from selfimpact.runtime import Model
    >>> from selfimpact.control import ocp
    >>> fig = ocp.plot(ocp.swing(Model.load("swing"), N=25))
    >>> [ax.get_ylabel() for ax in fig.axes]   # doctest: +NORMALIZE_WHITESPACE
    ['angle [rad]', 'rate [rad/s]', 'gap of knee [rad]', 'hip torque $u$ [N m]']
    """
    from .plot import swing_figure

    if not isinstance(result, SwingResult):
        raise SettingError(f"result = {arguments.shown(result)}: allowed a SwingResult (what ocp.swing returns)")
    for run in options.get("resimulations", ()):
        if not isinstance(run, Resimulation):
            raise SettingError(f"resimulations: {arguments.shown(run)}: allowed Resimulation objects "
                               "(what ocp.resimulate returns)")
    return swing_figure(result, path, **options)


def _fixed(f: ca.Function, p) -> ca.Function:
    """f(x, u, p) with its parameters p folded in as numbers: a function of (x, u, p) whose p is empty.

    The NLP's parameters are numbers, and a scene whose generated ode takes a restitution chi computes c from it
    by a Newton iteration of ~1500 operations at every evaluation (the tutorial's leg: 26 s of its 37 s solve
    went to Hessians of that); folded, SX evaluates those operations once, on the same doubles, and the ode
    keeps only what depends on the state and the torque (the same values bit for bit; measured on ``swing`` and
    on the leg: the same IPOPT iterations)."""
    x, u = ca.SX.sym("x", f.size1_in(0)), ca.SX.sym("u", f.size1_in(1))
    return ca.Function(f"{f.name()}_fixed", [x, u, ca.SX.sym("p", 0)], [f(x, u, p)])


def _with_hip(model: Model, hip: int) -> ca.Function:
    """The scene's ode as f(x, u_hip, p): every other input held at zero."""
    f = model.function("ode")
    nu = len(model.inputs)
    if nu == 1:
        return f
    x, u = ca.SX.sym("x", model.nx), ca.SX.sym("u")
    p = ca.SX.sym("p", f.size1_in(f.n_in() - 1))
    full = ca.vertcat(*[u if i == hip else ca.SX(0) for i in range(nu)])
    return ca.Function("ode_hip", [x, u, p], [f(x, full, p)])


#: the largest grid the swing problem takes: control intervals, RK4 steps per interval (the NLP's graph holds
#: N * substeps RK4 steps), and IPOPT iterations
MAX_N, MAX_SUBSTEPS, MAX_ITER = 10_000, 1_000, arguments.MAX_ITER

#: RK4's stability limit on the imaginary axis, omega h < 2.83: an NLP step coarser than that on a stopper's
#: contact frequency diverges
RK4_LIMIT = 2.8


def _check_rk4(model: Model, params, x0, h: float) -> None:
    """Refuse a stopper whose contact frequency the NLP's RK4 step cannot follow (a chain's baked stiff stopper)."""
    for c in model.contacts(params):
        w = c.omega0(x0)
        if w * h > RK4_LIMIT:
            way = ("pass a lower k (the NLP's one k for every free stopper)" if c.parameter_names["k"] in model.free
                   else "make its k free in the scene (the NLP sets it)")
            raise SettingError(f"stopper {c.name}: k = {c.k:g} N m/rad gives omega0 = {w:.4g} rad/s, and the NLP's RK4 "
                             f"step h = {h:.3g} s has omega0 h = {w * h:.3g} > {RK4_LIMIT} (RK4's stability limit): "
                             f"{way}, or raise substeps / N")


def _rk4(f, x, u, p, h):
    k1 = f(x, u, p)
    k2 = f(x + h / 2 * k1, u, p)
    k3 = f(x + h / 2 * k2, u, p)
    k4 = f(x + h * k3, u, p)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


#: an inequality's entry counts as at its limit within this fraction of the bound's width (at a converged
#: IPOPT point, tol 1e-10)
ACTIVE_TOL = 1e-6

#: a failed solve is diagnosed with each bound removed by steps of this factor (see ``_Problem.diagnose``)
RELAX = 10.0

#: what to try when a group binds
_ADVICE = {
    "torque bound": "raise u_max or lengthen T",
    "rate bound": "raise omega_max or lengthen T",
    "dynamics": "refine the grid (N, substeps) or soften the NLP's contact (lower k)",
    "initial state": "check x0",
    "end angle": "move the target within reach, raise u_max or lengthen T",
    "end knee on stopper": "choose end='rest' or 'angle', raise u_max or lengthen T",
    "end at rest": "choose end='angle', raise u_max or lengthen T",
}


def swing(model: Model, *, T: float | None = None, N: int = 50, substeps: int = 4, target: float = 0.8,
          end: str = "stopper", u_max: float | None = None, omega_max: float | None = None, chi: float = 0.8,
          k: float | None = None, r: float | None = None, settings: dict[str, float] | None = None, x0=None,
          max_iter: int = 1000, print_level: int = 0, stopper: str | None = None) -> SwingResult:
    """Minimum-effort hip torque for a swing through a knee impact (direct multiple shooting, IPOPT).

    Minimises int u^2 dt over piecewise-constant hip torques on N intervals, subject to the scene's
    ``ode`` (RK4 with ``substeps`` steps per interval), x(0) = x0, ``|u| <= u_max``, ``|omega_i| <= omega_max``
    at the nodes, and the end condition ``end`` at t = T.

    Parameters
    ----------
    model : selfimpact.runtime.Model
        A generated scene with the hip torque among its inputs (two-link format: ``hip``; a chain: its first
        link's name) and a stopper, with chi (or c), k and r free (a chain: those of its stoppers; a stopper
        with a baked k must be soft enough for the NLP's RK4, which is checked).
    T : float, optional
        Horizon [s]; default ``defaults(model)["T"]`` (0.5 s on the ``swing`` scene).
    N : int
        Control intervals.
    substeps : int
        RK4 steps per interval.
    target : float
        theta1(T) [rad].
    end : {"stopper", "rest", "angle"}
        End condition (``ENDS``): theta1 = target with the knee against its stopper and at rest; at rest;
        or theta1 only.
    u_max : float, optional
        Torque bound [N m]; default scaled with the leg's gravity torque (0.5 N m on ``swing``).
    omega_max : float, optional
        Bound on both angular rates at the nodes [rad/s]; default none.
    chi : float
        Restitution of the NLP's contact.
    k : float, optional
        Stiffness of the NLP's contact [N m/rad]; default scaled so that the impact spans as many RK4
        substeps as on the reference (10 N m/rad on ``swing``).
    r : float, optional
        Switch steepness of the NLP's contact; default 1e3.
    settings : dict, optional
        Other free parameters of the scene by name (e.g. geometry); the defaults are scaled at them.
    x0 : array_like, optional
        Initial state (theta1, theta2 [rad], omega1, omega2 [rad/s]); default the scene's.
    max_iter : int
        IPOPT iteration limit.
    print_level : int
        IPOPT's print level. At 0 (the default) nothing is printed: IPOPT's log and CasADi's warnings of NaN/Inf
        evaluations are held back (their count is ``nonfinite_evaluations``); above 0 both are shown, for every
        solve (the diagnosis' too).
    stopper : str, optional
        The stopper the swing strikes (``end = "stopper"`` ends against it); default the knee where the scene
        has one, else its first.

    Returns
    -------
    SwingResult
        On failure, the last iterate, with ``binding`` naming the constraint group that makes the
        problem infeasible.

    Raises
    ------
    selfimpact.runtime.SettingError
        The scene has no hip torque or no stopper, or an argument is out of range (a ``ValueError``; the
        message names the argument, its value and the allowed range), before anything is built.

    Examples
    --------
    >>> from selfimpact.runtime import Model
    >>> from selfimpact.control import ocp
    >>> res = ocp.swing(Model.load("swing"), N=25)
    >>> res.status, round(res.cost, 5)
    ('Solve_Succeeded', 0.00147)
    """
    hip = hip_input(model)
    if not isinstance(end, str) or end not in ENDS:
        raise SettingError(f"end = {arguments.shown(end)}: allowed "
                           + "; ".join(f"{n!r} ({d})" for n, d in ENDS.items()))
    settings = arguments.settings(settings)
    roles = {"chi", "c", "k", "r", "xi"}
    clash = sorted(str(n) for n in settings if n in roles or str(n).rpartition(".")[2] in roles)
    if clash:
        raise SettingError(f"settings {clash}: give chi, k and r as arguments of swing")
    N = arguments.count("N", N, 1, MAX_N)
    substeps = arguments.count("substeps", substeps, 1, MAX_SUBSTEPS)
    max_iter = arguments.count("max_iter", max_iter, 1, MAX_ITER)
    print_level = arguments.count("print_level", print_level, 0, 12)
    target = arguments.finite("target", target, "rad")
    chi = arguments.restitution("chi", chi)
    T = arguments.optional_positive("T", T, "s")
    u_max = arguments.optional_positive("u_max", u_max, "N m")
    omega_max = arguments.optional_positive("omega_max", omega_max, "rad/s")
    k = arguments.optional_positive("k", k, "N m/rad")
    r = arguments.optional_positive("r", r, "1")
    x0 = arguments.state("x0", model.initial_state if x0 is None else x0, model)
    scale = scales(model, settings)
    auto = defaults(model, settings)
    T = auto["T"] if T is None else T
    u_max = auto["u_max"] if u_max is None else u_max
    k = auto["k"] if k is None else k
    r = auto["r"] if r is None else r
    params = model.parameters({**settings, **contact_settings(model, chi, k, r)})
    f = _fixed(_with_hip(model, hip), ca.DM(list(params.vector)))
    p = ca.DM.zeros(0, 1)
    check_start(model, params, x0)
    knee = _stopper(model, params, stopper)
    h = T / N / substeps
    _check_rk4(model, params, x0, h)
    # initial guess: the passive swing (u = 0) through the same RK4, which already strikes the stopper
    guess = [x0]
    for _ in range(N):
        xi = ca.DM(guess[-1])
        for _ in range(substeps):
            xi = _rk4(f, xi, ca.DM.zeros(1), p, h)
        guess.append(np.array(xi).ravel())
    guess = np.array(guess)
    if not np.all(np.isfinite(guess)):
        guess = np.tile(x0, (N + 1, 1))
    start = time.perf_counter()
    tally = quiet.Tally()
    problem = _Problem(f, p, knee, x0, T, N, substeps, target, end, u_max, omega_max, 1.0 / scale.time)
    success, get, stats = problem.solve(guess, max_iter, print_level, soft=False, tally=tally)
    xs = np.array(get(problem.X)).T
    us = np.array(get(problem.U)).ravel()
    gap = max(float(np.max(np.abs(get(d)))) for d in problem.defects)
    delta = knee.gaps(xs)[:, 0]
    violations, scaled, _ = problem.violations(get)
    status = stats.get("return_status", "?")
    worst = max(scaled, key=scaled.get)
    binding = None
    if success:
        message = f"{status}: cost {float(np.sum(us**2) * T / N):.6g} N^2 m^2 s"
    else:
        binding, message = problem.diagnose(guess, max_iter, status, print_level, tally, auto["u_max"])
        bits = ", ".join(f"{n} {violations[n]:.3g}" for n in violations if scaled[n] > 1e-6)
        message += f"; violated at the returned point: {bits or 'none'} (u_max = {u_max:.4g} N m, T = {T:.4g} s)"
    elapsed = time.perf_counter() - start
    rollout = _rollout(f, p, knee, xs, us, T / N, substeps)
    return SwingResult(np.linspace(0, T, N + 1), xs, us, status, success,
                       int(stats.get("iter_count", -1)), float(np.sum(us**2) * T / N), gap,
                       elapsed,
                       {"chi": chi, "k": k, "r": r, "u_max": u_max, "omega_max": omega_max, "T": T, "N": N,
                        "substeps": substeps, "target": target, "end": end, "parameters": settings,
                        "stopper": knee.name, "scene": model.scene},
                       int(np.sum(delta > 0)), float(delta.max()), violations, worst, binding, message,
                       tally.nonfinite, delta, rollout)


def _rollout(f, p, knee, xs: np.ndarray, us: np.ndarray, dt: float, substeps: int) -> Rollout:
    """The NLP's RK4 from each node with its interval's torque, at every substep (``Rollout``)."""
    h = dt / substeps
    ts, states = [0.0], [xs[0]]
    for i, u in enumerate(us):
        xi = ca.DM(xs[i])
        for j in range(1, substeps + 1):
            xi = _rk4(f, xi, ca.DM(float(u)), p, h)
            ts.append(i * dt + j * h)
            states.append(np.array(xi).ravel())
    states = np.array(states)
    gaps = knee.gaps(states)
    return Rollout(np.array(ts), states, gaps[:, 0], gaps[:, 1])


class _Problem:
    """The swing NLP: the effort problem, or its feasibility version (``soft``: the end conditions become the
    least-squares objective, the dynamics, initial state and bounds stay constraints). A bound given as None
    is left out.

    ``trust``: a torque bound tighter than ``u_max`` (or given without one) that the NLP is solved within, as a
    trust region: where the solution stays inside it, it is the solution of the problem without it. It is not
    one of the problem's constraint groups (``violations`` reports ``u_max``)."""

    def __init__(self, f, p, knee, x0, T, N, substeps, target, end, u_max, omega_max, rate_scale,
                 trust: float | None = None):
        self.args = (f, p, knee, x0, T, N, substeps, target, end, u_max, omega_max, rate_scale)
        self.N, self.u_max, self.omega_max = N, u_max, omega_max
        self.trust = trust if trust is not None and (u_max is None or trust < u_max) else None

    def build(self, soft: bool):
        f, p, knee, x0, T, N, substeps, target, end, u_max, omega_max, rate_scale = self.args
        opti = ca.Opti()
        nx = int(x0.shape[0])
        nq = nx // 2
        X = opti.variable(nx, N + 1)
        U = opti.variable(1, N)
        h = T / N / substeps
        defects = []
        for i in range(N):
            xi = X[:, i]
            for _ in range(substeps):
                xi = _rk4(f, xi, U[:, i], p, h)
            defects.append(X[:, i + 1] - xi)
            opti.subject_to(X[:, i + 1] == xi)
        opti.subject_to(X[:, 0] == x0)
        if self.trust is not None:
            opti.subject_to(opti.bounded(-self.trust, U, self.trust))
        elif u_max is not None:
            opti.subject_to(opti.bounded(-u_max, U, u_max))
        if omega_max is not None:
            opti.subject_to(opti.bounded(-omega_max, X[nq:, :], omega_max))
        # each group: (expression, lower, upper, scale); violations are read back at the returned point
        self.groups = {"dynamics": (ca.vertcat(*defects), 0.0, 0.0, 1.0),
                       "initial state": (X[:, 0] - x0, 0.0, 0.0, 1.0)}
        if u_max is not None:
            self.groups["torque bound"] = (U, -u_max, u_max, u_max)
        if omega_max is not None:
            self.groups["rate bound"] = (ca.vec(X[nq:, :]), -omega_max, omega_max, rate_scale)
        ends = {"end angle": (X[0, N] - target, 1.0)}
        if end == "stopper":
            ends["end knee on stopper"] = (knee.gap_sx(X[:, N])[0], 1.0)
        if end in ("stopper", "rest"):
            ends["end at rest"] = (X[nq:, N], rate_scale)
        self.groups.update({n: (e, 0.0, 0.0, s) for n, (e, s) in ends.items()})
        if soft:
            opti.minimize(sum(ca.sumsqr(e / s) for e, s in ends.values()))
        else:
            for e, _ in ends.values():
                opti.subject_to(e == 0)
            opti.minimize(ca.sumsqr(U) * (T / N))
        self.opti, self.X, self.U, self.defects = opti, X, U, defects
        return opti

    def solve(self, guess, max_iter: int, print_level: int, soft: bool, tally: quiet.Tally | None = None,
              options: dict | None = None):
        """Solve from ``guess`` (states at the nodes; torques from zero). IPOPT's output and CasADi's warnings
        are shown only at ``print_level`` > 0; the NaN/Inf evaluations are counted into ``tally`` either way."""
        opti = self.build(soft)
        opti.set_initial(self.X, guess.T)
        opti.set_initial(self.U, 0.0)
        opti.solver("ipopt", {"print_time": False}, {"print_level": print_level, "max_iter": max_iter,
                                                      "tol": 1e-10, "sb": "yes", **(options or {})})
        with quiet.held(print_level > 0, tally):
            try:
                sol = opti.solve()
                self.last_get = sol.value
                return True, sol.value, sol.stats()
            except RuntimeError:
                self.last_get = opti.debug.value
                return False, opti.debug.value, opti.stats()

    def violations(self, get):
        """Each group's largest violation (own units), scaled, and how many entries of each bound are at it."""
        violations, scaled, active = {}, {}, {}
        for name, (expr, lo, hi, unit) in self.groups.items():
            value = np.atleast_1d(np.array(get(expr), dtype=float).ravel())
            excess = np.maximum(lo - value, value - hi)
            worst = max(float(np.max(excess)), 0.0) if np.all(np.isfinite(value)) else math.inf
            violations[name], scaled[name] = worst, worst / unit
            if lo < hi:
                active[name] = int(np.sum(excess >= -ACTIVE_TOL * (hi - lo)))
        return violations, scaled, active

    def diagnose(self, guess, max_iter: int, status: str, print_level: int = 0, tally: quiet.Tally | None = None,
                 tuned: float | None = None) -> tuple[str | None, str]:
        """Why the effort problem failed: solve it again without each bound in turn. The first bound whose
        removal lets IPOPT converge to a point that breaks it binds (and the message says how far that solution
        takes the torque or the rates); a converged point inside the bound means the problem was feasible and
        the failure IPOPT's (None); if no removal helps, the end conditions cannot be met within the dynamics
        (``worst`` at the returned point names the group).

        A bound is removed by steps, each solve within a wider one (the torque: the ``tuned`` bound or ``RELAX``
        times the given one, whichever is larger, then ``RELAX`` times that; the rates: ``RELAX`` and
        ``RELAX**2`` times the given bound), and the first solution that stays inside its wider bound is the
        solution without it; only when each presses against its bound is the bound dropped. IPOPT's trial
        points are then bounded too: without any torque bound the ``swing`` scene's relaxed problem took 690
        iterations (8 s) and overflowed its RK4 at six trial points, within the tuned 0.5 N m it is the tuned
        problem (74 iterations, 0.8 s)."""
        f, p, knee, x0, T, N, substeps, target, end, u_max, omega_max, rate_scale = self.args
        shape = (f, p, knee, x0, T, N, substeps, target, end)
        tried = []
        for name, bound in (("torque bound", u_max), ("rate bound", omega_max)):
            if bound is None:
                continue
            first = max(RELAX * bound, tuned or 0.0) if name == "torque bound" else RELAX * bound
            for wider in (first, RELAX * first, None):
                if name == "torque bound":
                    relaxed = _Problem(*shape, None, omega_max, rate_scale, trust=wider)
                else:
                    relaxed = _Problem(*shape, u_max, wider, rate_scale)
                ok, get, stats = relaxed.solve(guess, max_iter, print_level, soft=False, tally=tally)
                if not ok:
                    break
                if name == "torque bound":
                    need, unit, what = float(np.max(np.abs(np.array(get(relaxed.U))))), "N m", "torque"
                else:
                    rates = np.array(get(relaxed.X))[len(x0) // 2:]
                    need, unit, what = float(np.max(np.abs(rates))), "rad/s", "rates"
                if wider is None or need < wider * (1 - 2 * ACTIVE_TOL):
                    break
            if not ok:
                tried.append(f"{name} ({stats.get('return_status', '?')})")
                continue
            if need > bound * (1 + ACTIVE_TOL):
                return name, (f"{status}: infeasible; the binding constraint is the {name}: without it the problem "
                              f"solves, its {what} peaking at {need:.4g} {unit} against the bound {bound:.4g} "
                              f"{unit}: {_ADVICE[name]}")
            return None, (f"{status}, although the problem is feasible (without the {name} it solves within it, "
                          f"its {what} peaking at {need:.4g} {unit} <= {bound:.4g} {unit}): the failure is IPOPT's; "
                          "try a larger max_iter, a finer grid (N, substeps) or a softer NLP contact (lower k)")
        _, scaled, _ = self.violations(self.last_get)
        worst = max(scaled, key=scaled.get)
        without = f" even without the {' or the '.join(tried)}" if tried else ""
        # (a relaxed solve that stopped at max_iter has not shown it: the status in brackets says so)
        return worst, (f"{status}: the end conditions cannot be met{without}; the worst violated constraint is "
                       f"the {worst}: {_ADVICE[worst]}")


@dataclass
class Resimulation:
    """An optimal torque applied open loop to the (stiff) model.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times [s], shape (n,).
    x : numpy.ndarray
        States, shape (n, NX): theta1 .. thetaN [rad], omega1 .. omegaN [rad/s].
    impacts : int
        Contact windows (growths of the swing stopper's impulse) met.
    sticking_phases : int
        Phases in the sticking mode.
    miss_theta1 : float
        theta1(T) - target [rad].
    miss_knee : float
        The swing stopper's gap at T [rad] (the paper's knee: theta2(T) - theta1(T) - phi_s).
    miss_rates : float
        ``max |omega_i(T)|`` [rad/s].
    settings : dict
        chi, k [N m/rad] and r of the model simulated (those of the swing stopper, on a chain).
    """

    t: np.ndarray
    x: np.ndarray
    impacts: int
    sticking_phases: int
    miss_theta1: float
    miss_knee: float
    miss_rates: float
    settings: dict


def resimulate(model: Model, result: SwingResult, *, chi: float | None = None, k: float | None = None,
               r: float | None = None, dt_out: float = 1e-3) -> Resimulation:
    """Apply the optimal torques open loop to the scene's model (compliant, sticking mode on).

    Parameters
    ----------
    model : selfimpact.runtime.Model
        The scene ``result`` was solved on.
    result : SwingResult
        A solved swing problem; its other free parameters (``settings["parameters"]``) are kept.
    chi : float, optional
        Restitution; default the NLP's.
    k : float, optional
        Stiffness [N m/rad]; default the scene's own (the NLP's soft k is its own argument: pass
        ``k=result.settings["k"]`` to simulate the NLP's model).
    r : float, optional
        Switch steepness; default the scene's own.
    dt_out : float
        Output spacing [s], at most the horizon T.

    Returns
    -------
    Resimulation
        How far the open-loop motion lands from the target.

    Raises
    ------
    selfimpact.runtime.SettingError
        ``result`` is not a swing on this scene, or an argument is out of range (the message names it).
    """
    arguments.model(model)
    if not isinstance(result, SwingResult):
        raise SettingError(f"result = {arguments.shown(result)}: allowed a SwingResult (what ocp.swing returns)")
    if result.x.ndim != 2 or result.x.shape[1] != model.nx or len(result.u) != len(result.t) - 1:
        raise SettingError(f"result: states of shape {result.x.shape} and {len(result.u)} torques: allowed a swing "
                           f"solved on scene {model.scene!r} ({model.nx} states per node, one torque per interval)")
    chi = result.settings["chi"] if chi is None else arguments.restitution("chi", chi)
    k = arguments.optional_positive("k", k, "N m/rad")
    r = arguments.optional_positive("r", r, "1")
    horizon = float(result.t[-1])
    dt_out = arguments.positive("dt_out", dt_out, "s")
    if dt_out > horizon:
        raise SettingError(f"dt_out = {dt_out!r}: allowed 0 < dt_out <= the swing's horizon T = {horizon:g} s")
    params = model.parameters({**result.settings.get("parameters", {}), **contact_settings(model, chi, k, r)})
    options = SolverOptions(dt_out=dt_out, chunk=max(dt_out, float(result.t[1] - result.t[0])))
    hip = hip_input(model)
    knee = _stopper(model, params, result.settings.get("stopper"))
    j = [c.name for c in model.contacts(params)].index(knee.name)
    x = result.x[0].copy()
    ts, xs = [0.0], [x.copy()]
    impacts = sticks = 0
    for i, u in enumerate(result.u):
        t0, t1 = float(result.t[i]), float(result.t[i + 1])
        torques = [float(u) if n == hip else 0.0 for n in range(len(model.inputs))]
        sim = StickingSimulator(Plant(model, params, u=torques), options)
        res = sim.run(x, t1, t0=t0)
        traj, phases = res.trajectory, res.phases
        ts += list(traj.t[1:])
        xs += list(traj.x[1:])
        x = traj.x[-1].copy()
        grown = np.diff(traj.impulse[:, j]) > 1e-12
        impacts += int(np.sum(grown[1:] & ~grown[:-1]) + (1 if len(grown) and grown[0] else 0))
        sticks += sum(p.mode.endswith("stick") for p in phases)
    target = result.settings["target"]
    return Resimulation(np.array(ts), np.array(xs), impacts, sticks, float(x[0] - target), float(knee.gap(x)[0]),
                        float(np.max(np.abs(x[model.nq:]))), {"chi": chi, "k": knee.k, "r": knee.r})
