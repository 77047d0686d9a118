"""An event-driven rigid-impact reference for a planar chain with joint-limit stoppers, in plain numpy/scipy.

It shares no code with the engine (``runtime/``) or the derivation (``derive/``): it reads the scene's TOML file
itself (``tomllib``), writes the chain's mechanics from the kinematics of the centres of mass, and integrates
with scipy's DOP853 between events. It exists to check the engine's rigid mode against.

Conventions (those of the scene format: docs/chains.rst, derive/geometry.py, derive/contact.py)
-------------------------------------------------------------------------------------------------
- State x = (theta_1 .. theta_N [rad], omega_1 .. omega_N [rad/s]), links proximal to distal, the first
  hanging from a fixed hip at the origin. theta_i is absolute, from the downward vertical, positive forward:
  link i runs from its proximal joint along u(theta_i) = (sin theta_i, -cos theta_i), x right, y up.
- A link is given by mass [kg], length [m], com [m] (distance of its centre of mass from its proximal
  joint, default length / 2) and inertia [kg m^2] **about its centre of mass** (default m l^2 / 12), or by
  ``parts`` (rod, cylinder, point) combined by the parallel-axis theorem.
- A joint is named by the link at its distal side; its angle is phi = theta_link - theta_parent (the hip's:
  theta_1). A stopper's gap delta [rad], > 0 inside (penetration): phi - angle on the ``upper`` side,
  angle - phi on the ``lower`` side. Its direction e = d(delta)/dq has entries +-1 (constant).
- The two-link format (``[geometry] upper / lower``, ``[contact]``) is the chain of two links with one
  stopper ``knee`` on the second link's joint, side upper, at ``stopper_angle``.

Model
-----
COM_k = sum_i c_ki u(theta_i), c_ki = l_i (i < k), d_k (i = k), 0 (i > k). With J_k = d COM_k / dq (2 x N),
M(q) = sum_k m_k J_k^T J_k + diag(I_k) [kg m^2]. Free flight is M a = f(q, v) with, by virtual work,
f = sum_k m_k J_k^T (g_vec - Jdot_k v), g_vec = (0, -g) (gravity and the velocity-product terms; no input
torques, no contact forces). Energy T + V = v^T M v / 2 + g sum_k m_k y_k [J], the datum at the hip.

Event-driven scheme
-------------------
- Phases are integrated by ``solve_ivp(method="DOP853")`` with terminal events: a free contact's gap crossing
  0 upward, a locked contact's multiplier crossing 0 downward.
- Impact: the contacts touching (|delta| <= ``TOUCH``) and the locked ones form the active set A. With
  v- = E_A^T qdot-, W = E_A^T M^-1 E_A, the impulses P >= 0 [N m s] solve the LCP w = W P + q >= 0,
  P^T w = 0, q_i = -v-_i - chi_i max(v-_i, 0) (Newton's law per contact: the post-impact opening rate
  -v+_i = w_i + chi_i max(v-_i, 0) >= chi_i v-_i, with equality where P_i > 0); qdot+ = qdot- - M^-1 E_A P.
- Sticking: contacts of A left with |v+| < ``resting_speed`` and pressed (the acceleration LCP
  w = W lambda - E^T a_free, lambda >= 0, gives lambda_i > 0) are made plastic (the impact re-solved with
  chi_i = 0 for them, then an equality impulse removes what rate is left on them) and locked: M a = f - E_S
  lambda with E_S^T a = 0. A locked contact is released when its lambda falls through zero; the locked set
  is then the acceleration LCP's over the others.
- Every LCP is solved by enumerating the 2^n index sets (``solve_lcp``).

Limits
------
- Resolution of the last bounces of a cascade: a bounce at rate v rises v^2 / (2 a) out of its stopper, which
  falls to the gap's integration error (~1e-12 rad at rtol 1e-12 on angles ~1 rad) at v ~ 1e-4 rad/s. Those
  bounces, and so which one ends the cascade below ``resting_speed``, are not resolved: the time a cascade
  locks is uncertain by ~1e-7 s (the time left to the accumulation point), the motion after it is not.
- Newton's law as an LCP over every touching contact can *gain* energy when a touching contact that is
  separating (v-_i < 0) takes an impulse: the energy change is -sum_i P_i (v-_i - chi_i max(v-_i, 0)) / 2,
  positive terms from such contacts (leg3 with the hip closing at 3.7 rad/s while the knee, touching, opens at
  8 rad/s: +49 % at chi = 1). The project's ``runtime/mechanics.py`` has the same law; it needs two stoppers
  touching at once, one of them just left.

Units SI throughout: s, rad, rad/s, kg, m, kg m^2, J, N m (lambda), N m s (impulses).
"""

from __future__ import annotations

import itertools
import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

#: rad/s: an impact leaving a contact less opening rate than this, with the contact pressed, locks it
RESTING_SPEED = 1e-5
#: rad: a contact whose |gap| is at most this at an event takes part in the impact
TOUCH = 1e-10
RTOL = 1e-12
ATOL = 1e-12
#: events (impacts and releases) after which a run is stopped as a runaway accumulation
MAX_EVENTS = 100_000
#: where a scene given by bare name is read from
SCENES = Path(__file__).resolve().parents[2] / "scenes"


# --- the scene -------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Link:
    """A rigid link: mass [kg], length [m] (joint to joint), com [m] from its proximal joint, inertia [kg m^2]
    about its centre of mass."""

    name: str
    mass: float
    length: float
    com: float
    inertia: float


@dataclass(frozen=True)
class Stopper:
    """A joint-limit stopper on the joint at the proximal end of link ``joint`` (0-based; 0 is the hip):
    side ``upper`` (delta = phi - angle) or ``lower`` (delta = angle - phi), angle [rad], restitution chi
    (None when the scene gives a damping ``c`` instead; then a run must set it)."""

    name: str
    joint: int
    side: str
    angle: float
    chi: float | None


@dataclass(frozen=True)
class Scene:
    """What the reference reads of a scene file: links proximal to distal, gravity [m/s^2], stoppers, the
    initial state x0 (theta_1 .. theta_N, omega_1 .. omega_N) and horizon t_end [s]."""

    name: str
    links: tuple[Link, ...]
    gravity: float
    stoppers: tuple[Stopper, ...]
    x0: tuple[float, ...]
    t_end: float
    path: Path


def _part_properties(part: dict, length: float) -> tuple[float, float, float]:
    """(mass [kg], centre [m] from the proximal joint, own inertia about that centre [kg m^2]) of a part:
    a rod m L^2 / 12, a solid cylinder m (3 R^2 + L^2) / 12 (rotation in the chain's plane, about an axis
    across the cylinder's), a point 0."""
    kind, mass = part["kind"], float(part["mass"])
    if kind == "point":
        return mass, float(part["at"]), 0.0
    start, end = float(part.get("start", 0.0)), float(part.get("end", length))
    span = end - start
    if kind == "rod":
        own = mass * span**2 / 12
    elif kind == "cylinder":
        own = mass * (3 * float(part.get("radius", 0.0)) ** 2 + span**2) / 12
    else:
        raise ValueError(f"part kind {kind!r}: allowed rod, cylinder, point")
    return mass, (start + end) / 2, own


def _link(table: dict, name: str) -> Link:
    """A link from its table: mass/com/inertia (defaults length / 2 and the uniform rod's m l^2 / 12), or
    parts, combined by the parallel-axis theorem: m = sum m_j, com = sum m_j c_j / m,
    inertia = sum (I_j + m_j (c_j - com)^2)."""
    length = float(table["length"])
    if "parts" in table:
        props = [_part_properties(p, length) for p in table["parts"]]
        mass = math.fsum(m for m, _, _ in props)
        com = math.fsum(m * c for m, c, _ in props) / mass
        inertia = math.fsum(own + m * (c - com) ** 2 for m, c, own in props)
        return Link(name, mass, length, com, inertia)
    mass = float(table["mass"])
    return Link(name, mass, length, float(table.get("com", length / 2)),
                float(table.get("inertia", mass * length**2 / 12)))


def _resolve(scene: str | Path) -> Path:
    path = Path(scene)
    if path.suffix == ".toml":
        return path
    return SCENES / f"{scene}.toml"


def read_scene(scene: str | Path) -> Scene:
    """Read a scene file (a path to ``*.toml``, or a shipped scene's name: ``scenes/<name>.toml``), in either
    format. Only what the rigid reference needs is read; the file is assumed valid (the project's reader
    validates it)."""
    path = _resolve(scene)
    data = tomllib.loads(path.read_text())
    geometry = data.get("geometry", {})
    gravity = float(geometry.get("gravity", 9.81))
    if "links" in geometry or "stoppers" in data:          # the chain format
        links = tuple(_link(t, t.get("name", f"link{i + 1}")) for i, t in enumerate(geometry["links"]))
        names = [lk.name for lk in links]
        stoppers = tuple(
            Stopper(t["name"], names.index(t["joint"]), t["side"], float(t.get("angle", 0.0)),
                    float(t["chi"]) if "chi" in t else None)
            for t in data.get("stoppers", []))
    else:                                                  # the two-link format: one knee stopper
        links = (_link(geometry["upper"], "upper"), _link(geometry["lower"], "lower"))
        contact = data.get("contact", {})
        stoppers = ()
        if contact.get("stopper", True):
            stoppers = (Stopper("knee", 1, "upper", float(geometry.get("stopper_angle", 0.0)),
                                float(contact["chi"]) if "chi" in contact else None),)
    for sp in stoppers:
        if sp.side not in ("upper", "lower"):
            raise ValueError(f"stopper {sp.name}: side {sp.side!r}: allowed upper, lower")
    n = len(links)
    initial = data.get("initial", {})
    x0 = tuple(float(v) for v in initial.get("state", [-1.0] * n + [0.0] * n))
    return Scene(data["name"], links, gravity, stoppers, x0, float(initial.get("t_end", 20.0)), path)


# --- the mechanics ---------------------------------------------------------------------------------------------


class Chain:
    """The chain's mechanics and its stoppers' gaps, in numbers.

    ``chi`` overrides the stoppers' restitutions: a dict stopper name -> chi, or one number for every stopper.
    """

    def __init__(self, scene: Scene, chi: dict[str, float] | float | None = None):
        self.scene = scene
        links = scene.links
        n = self.n = len(links)
        self.names = tuple(sp.name for sp in scene.stoppers)
        self.mass = np.array([lk.mass for lk in links])
        self.inertia = np.array([lk.inertia for lk in links])
        self.g = scene.gravity
        # arms[k, i] = c_ki: COM_k = sum_i c_ki u(theta_i)
        self.arms = np.zeros((n, n))
        for k, lk in enumerate(links):
            self.arms[k, :k] = [links[i].length for i in range(k)]
            self.arms[k, k] = lk.com
        # the gaps: delta = E^T q - offset, E (N x m) constant
        m = len(scene.stoppers)
        self.E = np.zeros((n, m))
        self.offset = np.zeros(m)
        for s, sp in enumerate(scene.stoppers):
            sign = 1.0 if sp.side == "upper" else -1.0
            self.E[sp.joint, s] = sign
            if sp.joint > 0:
                self.E[sp.joint - 1, s] = -sign
            # upper: phi - angle; lower: angle - phi = (-phi) + angle
            self.offset[s] = sign * sp.angle
        chis = {sp.name: sp.chi for sp in scene.stoppers}
        if isinstance(chi, (int, float)):
            chis = dict.fromkeys(chis, float(chi))
        elif chi:
            unknown = sorted(set(chi) - set(chis))
            if unknown:
                raise ValueError(f"chi for {unknown}: scene {scene.name!r} has stoppers {list(chis)}")
            chis.update({k: float(v) for k, v in chi.items()})
        missing = [k for k, v in chis.items() if v is None]
        if missing:
            raise ValueError(f"stoppers {missing} of scene {scene.name!r} give c, not chi: set chi for them")
        self.chi = np.array([chis[k] for k in self.names])
        if np.any((self.chi < 0) | (self.chi > 1)):
            raise ValueError(f"chi = {self.chi}: allowed 0 <= chi <= 1")

    @property
    def m(self) -> int:
        """The number of stoppers."""
        return len(self.names)

    def split(self, x) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=float)
        return x[:self.n], x[self.n:]

    def com_positions(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(x_k, y_k) of the centres of mass [m], each (N,)."""
        return self.arms @ np.sin(q), -(self.arms @ np.cos(q))

    def com_jacobians(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(Jx, Jy), each (N links x N angles): Jx[k, i] = d x_k / d theta_i = c_ki cos theta_i, Jy[k, i] =
        d y_k / d theta_i = c_ki sin theta_i."""
        return self.arms * np.cos(q), self.arms * np.sin(q)

    def mass_matrix(self, q) -> np.ndarray:
        """M(q) = sum_k m_k J_k^T J_k + diag(I_k) [kg m^2], (N, N)."""
        jx, jy = self.com_jacobians(q)
        return jx.T @ (self.mass[:, None] * jx) + jy.T @ (self.mass[:, None] * jy) + np.diag(self.inertia)

    def forces(self, q, v) -> np.ndarray:
        """f(q, v) [N m] of free flight M a = f: sum_k m_k J_k^T (g_vec - Jdot_k v), from the COM accelerations
        J_k a + Jdot_k v with Jdot_k v = sum_i c_ki omega_i^2 (-sin theta_i, cos theta_i)."""
        s, c = np.sin(q), np.cos(q)
        w2 = v * v
        jx, jy = self.arms * c, self.arms * s
        ax = -(self.arms @ (w2 * s))            # Jdot_x v
        ay = self.arms @ (w2 * c)               # Jdot_y v
        return jx.T @ (self.mass * -ax) + jy.T @ (self.mass * (-self.g - ay))

    def free_acceleration(self, x) -> np.ndarray:
        """a = M^-1 f [rad/s^2] in free flight."""
        q, v = self.split(x)
        return np.linalg.solve(self.mass_matrix(q), self.forces(q, v))

    def locked_acceleration(self, x, locked) -> tuple[np.ndarray, np.ndarray]:
        """(a [rad/s^2], lambda [N m]) with the contacts ``locked`` held: M a = f - E_S lambda, E_S^T a = 0."""
        q, v = self.split(x)
        M = self.mass_matrix(q)
        if not len(locked):
            return np.linalg.solve(M, self.forces(q, v)), np.zeros(0)
        es = self.E[:, list(locked)]
        sol = np.linalg.solve(M, np.column_stack([self.forces(q, v), es]))
        a_free, minv_e = sol[:, 0], sol[:, 1:]
        lam = np.linalg.solve(es.T @ minv_e, es.T @ a_free)
        return a_free - minv_e @ lam, lam

    def kinetic(self, x) -> float:
        q, v = self.split(x)
        return 0.5 * float(v @ self.mass_matrix(q) @ v)

    def potential(self, x) -> float:
        q, _ = self.split(x)
        return self.g * float(self.mass @ self.com_positions(q)[1])

    def energy(self, x) -> float:
        """T + V [J], the datum at the hip."""
        return self.kinetic(x) + self.potential(x)

    def gaps(self, x) -> np.ndarray:
        """delta [rad] per stopper (> 0: penetration), (m,)."""
        q, _ = self.split(x)
        return self.E.T @ q - self.offset

    def gap_rates(self, x) -> np.ndarray:
        """d(delta)/dt [rad/s] per stopper (> 0: closing), (m,)."""
        _, v = self.split(x)
        return self.E.T @ v


# --- the LCP ---------------------------------------------------------------------------------------------------


def solve_lcp(W, q, tol: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """(z, w) with w = W z + q, z >= 0, w >= 0, z^T w = 0, by enumeration of the 2^n index sets alpha (z_alpha
    solving W_aa z_a = -q_a, the rest 0): the one that violates the sign conditions least, which must be within
    ``tol`` relative to max |q| (W a P-matrix, here symmetric positive definite: the solution is unique).
    The returned z is clipped to >= 0 and w recomputed from it."""
    W = np.atleast_2d(np.asarray(W, dtype=float))
    q = np.atleast_1d(np.asarray(q, dtype=float))
    n = len(q)
    zero = np.zeros(n)
    scale = float(np.max(np.abs(q))) if n else 0.0
    if n == 0 or scale == 0.0:
        return zero, q.copy()
    diag = np.diag(W)
    best, best_violation = None, math.inf
    for alpha in itertools.product((False, True), repeat=n):
        a = np.array(alpha)
        z = zero.copy()
        if a.any():
            try:
                z[a] = np.linalg.solve(W[np.ix_(a, a)], -q[a])
            except np.linalg.LinAlgError:
                continue
        w = W @ z + q
        # z in units of q / W: measured as W_ii z_i to compare with w
        violation = max(float(np.max(-z * diag, initial=0.0)), float(np.max(-w[~a], initial=0.0))) / scale
        if violation < best_violation:
            best, best_violation = z, violation
    if best is None or best_violation > tol:
        raise ArithmeticError(f"LCP: no index set within tolerance (best violation {best_violation:.3g}) for "
                              f"W = {W.tolist()}, q = {q.tolist()}")
    z = np.maximum(best, 0.0)
    return z, W @ z + q


# --- the event-driven simulation -------------------------------------------------------------------------------


class Impact(NamedTuple):
    """One contact's part in an impact: time [s], stopper name, gap rate before and after [rad/s] (> 0:
    closing), impulse [N m s]."""

    t: float
    contact: str
    v_before: float
    v_after: float
    impulse: float


class Phase(NamedTuple):
    """A stretch of one mode: ``free`` (no contact held) or ``locked`` (the stoppers ``locked`` held)."""

    mode: str
    locked: tuple[str, ...]
    t0: float
    t1: float


@dataclass
class Result:
    """A reference run.

    t (n,) [s]; x (n, 2N) the states there (at an event time: the state after it); energy (n,) T + V [J];
    impacts, phases; events: impacts and releases handled; nfev: right-hand side evaluations; wall [s].
    """

    t: np.ndarray
    x: np.ndarray
    energy: np.ndarray
    impacts: list[Impact]
    phases: list[Phase]
    chain: Chain = field(repr=False)
    events: int = 0
    nfev: int = 0
    wall: float = 0.0

    def switches(self, mode: str) -> list[float]:
        """The times [s] phases of ``mode`` begin."""
        return [ph.t0 for ph in self.phases if ph.mode == mode]


def _gap_event(chain: Chain, s: int, t0: float, x0: np.ndarray):
    """The terminal event of free contact s closing (gap crossing zero upward). A contact touching at the phase
    start (|delta| <= TOUCH: it has just bounced or been released) is watched through the divided difference
    (delta(t) - delta(t0)) / (t - t0), which is its gap rate at t0 and has the gap's sign changes after t0
    but not its zero at t0 itself (solve_ivp would find that one again at once)."""
    e, b = chain.E[:, s], chain.offset[s]
    n = chain.n
    delta0 = float(e @ x0[:n] - b)
    if abs(delta0) > TOUCH:
        def event(t, y):
            return e @ y[:n] - b
    else:
        def event(t, y):
            dt = t - t0
            return e @ y[n:] if dt <= 0 else (e @ y[:n] - b - delta0) / dt
    event.terminal, event.direction = True, 1.0
    return event


def _release_event(chain: Chain, locked: tuple[int, ...], j: int):
    """The terminal event of the j-th locked contact's multiplier falling through zero."""
    def event(t, y):
        return chain.locked_acceleration(y, locked)[1][j]
    event.terminal, event.direction = True, -1.0
    return event


class Simulator:
    """The event-driven rigid reference of one chain (see the module docstring)."""

    def __init__(self, chain: Chain, resting_speed: float = RESTING_SPEED, rtol: float = RTOL, atol: float = ATOL,
                 max_events: int = MAX_EVENTS):
        self.chain = chain
        self.resting_speed = resting_speed
        self.rtol, self.atol = rtol, atol
        self.max_events = max_events
        self.impacts: list[Impact] = []

    # the pieces

    def pressing(self, x, contacts) -> np.ndarray:
        """lambda [N m] of the acceleration LCP over ``contacts`` at x: w = W lambda - E^T a_free >= 0 (no
        gap accelerating inward once held), lambda >= 0, complementary; lambda_i > 0: contact i is pressed."""
        if not len(contacts):
            return np.zeros(0)
        c = self.chain
        q, v = c.split(x)
        M = c.mass_matrix(q)
        e = c.E[:, list(contacts)]
        sol = np.linalg.solve(M, np.column_stack([c.forces(q, v), e]))
        lam, _ = solve_lcp(e.T @ sol[:, 1:], -(e.T @ sol[:, 0]))
        return lam

    def impact(self, t: float, x: np.ndarray, locked: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
        """The impact at (t, x): the state after it and the contacts locked after it; records its impacts."""
        c = self.chain
        q, v = c.split(x)
        active = sorted(set(np.nonzero(np.abs(c.gaps(x)) <= TOUCH)[0].tolist()) | set(locked))
        e = c.E[:, active]
        minv_e = np.linalg.solve(c.mass_matrix(q), e)
        W = e.T @ minv_e
        v_minus = e.T @ v
        chi = c.chi[active].copy()

        def solve(chi):
            P, _ = solve_lcp(W, -v_minus - chi * np.maximum(v_minus, 0.0))
            return P, v - minv_e @ P

        P, v_plus = solve(chi)
        rates = e.T @ v_plus
        resting = [k for k in range(len(active)) if abs(rates[k]) < self.resting_speed]
        lam = self.pressing(np.concatenate([q, v_plus]), [active[k] for k in resting])
        stick = [k for k, lk in zip(resting, lam) if lk > 0]
        if stick:
            chi[stick] = 0.0                          # plastic for the contacts that stay
            P, v_plus = solve(chi)
            # what rate is left on them (a contact in A with P = 0, opening by less than resting_speed) is
            # removed by an equality impulse, so that E_S^T qdot = 0 holds exactly where the phase starts
            rest = e[:, stick].T @ v_plus
            dP = np.linalg.solve(W[np.ix_(stick, stick)], rest)
            v_plus = v_plus - minv_e[:, stick] @ dP
            P[stick] += dP
        rates = e.T @ v_plus
        for k, s in enumerate(active):
            if (v_minus[k] > 0 and s not in locked) or (s in locked and P[k] > 0):
                self.impacts.append(Impact(float(t), c.names[s], float(v_minus[k]), float(rates[k]), float(P[k])))
        return np.concatenate([q, v_plus]), tuple(active[k] for k in stick)

    def start(self, x: np.ndarray, t0: float) -> tuple[np.ndarray, tuple[int, ...]]:
        """The state and locked set a run starts with: a start inside a stopper is refused; a touching contact
        closing is an impact at t0; touching contacts at rest and pressed are locked (their rate zeroed)."""
        c = self.chain
        delta, rate = c.gaps(x), c.gap_rates(x)
        if np.any(delta > TOUCH):
            inside = [c.names[s] for s in np.nonzero(delta > TOUCH)[0]]
            raise ValueError(f"the start is inside stoppers {inside} (gaps {delta.tolist()} rad)")
        touching = np.abs(delta) <= TOUCH
        if np.any(touching & (rate >= self.resting_speed)):
            return self.impact(t0, x, ())
        resting = [int(s) for s in np.nonzero(touching & (np.abs(rate) < self.resting_speed))[0]]
        lam = self.pressing(x, resting)
        locked = tuple(s for s, lk in zip(resting, lam) if lk > 0)
        if locked:
            q, v = c.split(x)
            e = c.E[:, list(locked)]
            minv_e = np.linalg.solve(c.mass_matrix(q), e)
            v = v - minv_e @ np.linalg.solve(e.T @ minv_e, e.T @ v)
            x = np.concatenate([q, v])
        return x, locked

    def release(self, x: np.ndarray, locked: tuple[int, ...], j: int) -> tuple[int, ...]:
        """The locked set after the j-th locked contact's multiplier reached zero: the acceleration LCP's over
        the other locked contacts."""
        others = [s for i, s in enumerate(locked) if i != j]
        lam = self.pressing(x, others)
        return tuple(s for s, lk in zip(others, lam) if lk > 0)

    # the run

    def run(self, x0, t_end: float, t_eval=None, t0: float = 0.0) -> Result:
        """Integrate from (t0, x0) to t_end; samples at t_eval (default: every ms)."""
        wall = time.perf_counter()
        c = self.chain
        n = c.n
        t_eval = np.linspace(t0, t_end, int(round((t_end - t0) / 1e-3)) + 1) if t_eval is None \
            else np.asarray(t_eval, dtype=float)
        self.impacts = []
        t = float(t0)
        x, locked = self.start(np.asarray(x0, dtype=float).copy(), t)
        segments, phases = [], []
        events = nfev = 0
        while True:
            free = [s for s in range(c.m) if s not in locked]
            handlers = [_gap_event(c, s, t, x) for s in free]
            handlers += [_release_event(c, locked, j) for j in range(len(locked))]

            def rhs(_t, y, locked=locked):
                return np.concatenate([y[n:], c.locked_acceleration(y, locked)[0]])

            sol = solve_ivp(rhs, (t, t_end), x, method="DOP853", rtol=self.rtol, atol=self.atol,
                            events=handlers or None, dense_output=True)
            if sol.status < 0:
                raise RuntimeError(f"solve_ivp failed at t = {sol.t[-1]}: {sol.message}")
            nfev += sol.nfev
            t1, x1 = float(sol.t[-1]), sol.y[:, -1].copy()
            segments.append((t, t1, sol.sol))
            phases.append(Phase("locked" if locked else "free", tuple(c.names[s] for s in locked), t, t1))
            if sol.status == 0:
                break
            events += 1
            if events > self.max_events:
                raise RuntimeError(f"more than {self.max_events} events by t = {t1} s")
            hit = next(i for i, te in enumerate(sol.t_events) if len(te))
            t, x = t1, x1
            if hit < len(free):
                x, locked = self.impact(t, x, locked)
            else:
                locked = self.release(x, locked, hit - len(free))
        xs = np.full((len(t_eval), 2 * n), np.nan)      # samples outside [t0, t_end] stay nan
        for i, (ta, tb, dense) in enumerate(segments):
            last = i == len(segments) - 1
            mask = (t_eval >= ta) & ((t_eval <= tb) if last else (t_eval < tb))
            if mask.any():
                xs[mask] = np.atleast_2d(dense(t_eval[mask])).reshape(2 * n, -1).T
        energy = np.array([c.energy(xi) for xi in xs])
        return Result(t_eval, xs, energy, list(self.impacts), phases, c, events, nfev, time.perf_counter() - wall)


def simulate(scene_path: str | Path, t_end: float | None = None, x0=None, chi=None, t_eval=None,
             resting_speed: float = RESTING_SPEED, rtol: float = RTOL, atol: float = ATOL) -> Result:
    """Run the rigid reference on a scene file (or a shipped scene's name).

    t_end [s] (default the scene's), x0 the start (theta_1 .. theta_N [rad], omega_1 .. omega_N [rad/s];
    default the scene's), chi a dict stopper name -> restitution (or one number for all; default the
    scene's), t_eval the sample times [s] (default every ms from 0).
    """
    scene = read_scene(scene_path)
    chain = Chain(scene, chi)
    sim = Simulator(chain, resting_speed, rtol, atol)
    return sim.run(scene.x0 if x0 is None else x0, scene.t_end if t_end is None else t_end, t_eval)
