"""A scene's contacts at fixed parameters, through the generated functions only (module constant ``CONTACTS``:
gap and rate, contact law and rate, switched torque, elastic energy, direction e = d(gap)/dq); nothing is
re-derived here. A state x is (NX,), samples xs (n, NX), NX = 2 NQ; results are numpy arrays.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .errors import SettingError

#: rad: a start with a gap above this is inside its stopper (refused); one within it is on the stopper
START_PENETRATION = 1e-12


# The reduced oscillator I delta'' + c delta' + k delta = 0 of an impact (eqs 18-19, 28): the one place the engine
# writes its scales. Numbers or CasADi expressions (the optimal-control stage differentiates through them).
def _sqrt(v):
    return math.sqrt(v) if isinstance(v, (int, float)) else ca.sqrt(v)


def frequency(k, inertia):
    """omega0 = sqrt(k / I) [rad/s] (eq 28)."""
    return _sqrt(k / inertia)


def damping_ratio(c, k, inertia):
    """xi = c / (2 sqrt(k I)) [1] (eq 19)."""
    return c / (2.0 * _sqrt(k * inertia))


def damping(xi, k, inertia):
    """c = 2 xi sqrt(k I) [N m s/rad]: eq 19 solved for c."""
    return 2.0 * xi * _sqrt(k * inertia)


class Contact:
    """One contact of a loaded ``Model`` at one parameter set.

    Attributes
    ----------
    name, law : str
        The contact's name (e.g. ``knee``) and law.
    blocks : dict
        Which building blocks it carries (switch, damping, adhesion_cut, stopper).
    joint, side : int, str
        Where it sits: the index of the link at whose proximal joint it is (0: the hip), ``upper`` or ``lower``.
    k, r : float
        Its stiffness [N m/rad] and switch steepness [1/rad].
    chi : float or None
        Its nominal restitution (eq 17): from its damping ratio, or in the two-link format from c at the
        knee's effective inertia; None for a chain stopper with a constant c (its chi depends on where it hits).
    """

    def __init__(self, model, spec: dict, params):
        self.name: str = spec["name"]
        self.law: str = spec.get("law", "")
        self.blocks: dict[str, bool] = dict(spec.get("blocks", {}))
        self.joint: int = int(spec.get("joint", 1))
        self.side: str = spec.get("side", "upper")
        #: ``c``: a constant damping; ``xi``: a damping ratio, c = 2 xi sqrt(k I(q)) at the configuration
        self.damping: str = spec.get("damping", "c")
        names, values = spec["functions"], params.values
        roles = spec.get("parameters", {"angle": "phi_s", "k": "k", "c": "c", "r": "r"})
        self.parameter_names: dict[str, str] = dict(roles)
        self.k = float(values.get(roles["k"], math.nan))
        self.r = float(values.get(roles["r"], math.nan))
        self._p, self._nx = ca.DM(list(params.vector)), int(model.nx)
        self._f = {role: model.function(names[role]) for role in
                   ("gap", "force", "torque", "elastic_energy", "direction", "inertia", "load") if role in names}
        self._end = model.function("contact_end") if model.has("contact_end") else None
        self._chi = model.function("restitution") if model.has("restitution") else None
        # the two-link format's knee: its effective inertia is eq 20's constant on the stopper
        self._constant_inertia = model.inertia(values) if model.two_link and model.has("effective_inertia") else None
        if self.damping == "xi":
            self.xi_value = float(values[roles["xi"]])
            self.chi = float(values.get(f"{self.name}.chi", math.nan))
        else:
            self.c = float(values.get(roles["c"], math.nan))
            self.xi_value = None
            self.chi = float(values["chi"]) if self._constant_inertia is not None and "chi" in values else None
        self._maps: dict[tuple[str, int], ca.Function] = {}
        nx = self._nx
        x, xdot = ca.SX.sym("x", nx), ca.SX.sym("xdot", nx)
        g = self._f["gap"](x, self._p)
        # the gap's second derivative along xdot, by differentiating the emitted gap rate (no law re-derived)
        self._f["gap_rates"] = ca.Function("gap_rates", [x, xdot],
                                           [ca.vertcat(g[0], g[1], ca.jacobian(g[1], x) @ xdot)])
        # the gap and the law k delta + c delta' at x alone (no xdot): a cheap scan
        law = self._f["force"](x, ca.DM.zeros(nx), self._p)[0]
        self._f["probe"] = ca.Function("probe", [x], [ca.vertcat(g[0], law)])
        e = np.array(self._f["direction"](ca.DM.zeros(nx), self._p)).ravel()
        #: the coordinate ``project`` moves: the distal one (the last non-zero in e), the proximal link left alone
        self.distal = int(np.nonzero(e)[0][-1])

    def _state(self, x) -> np.ndarray:
        """x as a state of the scene (NX numbers); anything else refused by name (not a CasADi shape error)."""
        try:
            a = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != (self._nx,):
            what = f"x = {x!r}" if a is None or a.size > 8 * self._nx else f"x = {a.tolist()}"
            raise SettingError(f"stopper {self.name}: {what}: allowed a state of {self._nx} numbers (every "
                               "link's angle, then every link's rate)")
        return a

    def inertia(self, x) -> float:
        """Effective inertia I = 1/(e^T M^-1 e) [kg m^2] at the configuration of state x (eq 20 per impact; for
        the two-link knee eq 20's constant on the stopper)."""
        x = self._state(x)
        return self._constant_inertia if self._constant_inertia is not None else float(self._f["inertia"](x, self._p))

    def damping_ratio(self, x) -> float:
        """xi = c / (2 sqrt(k I)) at x (eq 19; the stopper's own for a damping-ratio stopper)."""
        if self.xi_value is not None:
            self._state(x)
            return self.xi_value
        return damping_ratio(self.c, self.k, self.inertia(x))

    def omega0(self, x) -> float:
        """Contact frequency sqrt(k / I) [rad/s] at x (eq 28)."""
        return frequency(self.k, self.inertia(x))

    def duration(self, x) -> float:
        """Impact duration of the reduced oscillator at x, from contact to zero force [s] (eq 18)."""
        return float(self._end(self.damping_ratio(x))) / self.omega0(x) if self._end is not None else math.nan

    def restitution(self, x) -> float:
        """The nominal restitution chi(xi) of an impact at x (eq 17): the stopper's chi, or for a constant c that
        of its damping ratio there."""
        if self.chi is not None and math.isfinite(self.chi):
            self._state(x)
            return self.chi
        return float(self._chi(self.damping_ratio(x))) if self._chi is not None else math.nan

    def load(self) -> float:
        """The largest gravity torque about its joint [N m] (emitted ``<name>_load``): the static load the
        contact carries at most, against which its traps are judged."""
        return float(self._f["load"](ca.DM.zeros(self._nx), self._p)) if "load" in self._f else math.nan

    def torque_sx(self, x: ca.SX) -> ca.SX:
        """The switched contact torque [N m] as an expression of the CasADi symbol x."""
        return self._f["torque"](x, self._p)

    def gap_sx(self, x: ca.SX) -> ca.SX:
        """(gap [rad], gap rate [rad/s]) as an expression of x."""
        return self._f["gap"](x, self._p)

    def force_sx(self, x: ca.SX, xdot: ca.SX) -> ca.SX:
        """(the contact law T (unswitched) [N m], its rate dT/dt [N m/s] along xdot) as an expression."""
        return self._f["force"](x, xdot, self._p)

    def elastic_energy_sx(self, x: ca.SX) -> ca.SX:
        """The elastic energy stored in the contact [J] as an expression of x."""
        return self._f["elastic_energy"](x, self._p)

    def direction_sx(self, x: ca.SX) -> ca.SX:
        """e = d(gap)/dq (NQ,) as an expression of x."""
        return self._f["direction"](x, self._p)

    def gap(self, x: np.ndarray) -> tuple[float, float]:
        """(gap [rad], gap rate [rad/s]) at one state; gap > 0: compressed."""
        g = np.array(self._f["gap"](self._state(x), self._p)).ravel()
        return float(g[0]), float(g[1])

    def gaps(self, xs: np.ndarray) -> np.ndarray:
        """(n, 2): gap and gap rate at each sample."""
        return padded_map(self._maps, "gap", self._f["gap"], (np.atleast_2d(xs),), (self._p,))

    def gap_rates(self, xs: np.ndarray, xdots: np.ndarray) -> np.ndarray:
        """(n, 3): gap [rad], its rate [rad/s] and its second derivative [rad/s^2] along xdot."""
        return padded_map(self._maps, "gap_rates", self._f["gap_rates"], (np.atleast_2d(xs), np.atleast_2d(xdots)))

    def probe(self, xs: np.ndarray) -> np.ndarray:
        """(n, 2): the gap [rad] and the contact law T (unswitched) [N m] at each sample (no xdot needed)."""
        return padded_map(self._maps, "probe", self._f["probe"], (np.atleast_2d(xs),))

    def forces(self, xs: np.ndarray, xdots: np.ndarray) -> np.ndarray:
        """(n, 2): the contact law T (unswitched) [N m] and its rate dT/dt [N m/s] along xdot."""
        return padded_map(self._maps, "force", self._f["force"], (np.atleast_2d(xs), np.atleast_2d(xdots)), (self._p,))

    def torque(self, x: np.ndarray) -> float:
        """The switched torque [N m] at one state."""
        return float(self._f["torque"](self._state(x), self._p))

    def elastic_energy(self, x: np.ndarray) -> float:
        """The elastic energy stored in the contact [J] at one state."""
        return float(self._f["elastic_energy"](self._state(x), self._p))

    def direction(self, x: np.ndarray) -> np.ndarray:
        """e = d(gap)/dq (NQ,) at one state."""
        return np.array(self._f["direction"](self._state(x), self._p)).ravel()

    def project(self, x: np.ndarray) -> np.ndarray:
        """The state with the gap set to zero by moving the distal coordinate (one Newton step, exact for a
        gap linear in q)."""
        y = np.array(x, dtype=float)
        gap, _ = self.gap(y)
        y[self.distal] -= gap / self.direction(y)[self.distal]
        return y


#: entries a per-object cache of built CasADi Functions keeps, the oldest dropped first (simulators live as long
#: as their Model, and a sweep asks for ever new chunk lengths)
CACHE_ENTRIES = 16


def cached(cache: dict, key, make):
    """``cache[key]``, made by ``make()`` the first time; past CACHE_ENTRIES keys the oldest is dropped."""
    value = cache.get(key)
    if value is None:
        value = make()
        while len(cache) >= CACHE_ENTRIES:
            cache.pop(next(iter(cache)), None)
        cache[key] = value
    return value


def padded_map(cache: dict, name: str, f: ca.Function, rows: tuple[np.ndarray, ...], fixed: tuple = ()) -> np.ndarray:
    """``f`` on each row of the (n, k) arrays ``rows`` (``fixed`` passed to every call) -> (n, m). Mapped over the
    next power of two up to 1024, then the next multiple of 1024 (the last row repeated): building a mapped
    Function costs ~0.5 ms, more than a few rows' evaluation, and a run asks for many n."""
    n = rows[0].shape[0]
    if n == 0:
        return np.zeros((0, f.size1_out(0)))
    size = 1 << max(0, (n - 1).bit_length()) if n <= 1024 else -(-n // 1024) * 1024
    mapped = cached(cache, (name, size), lambda: f.map(size))
    args = [np.vstack([r, np.repeat(r[-1:], size - n, axis=0)]) if size > n else r for r in rows]
    return np.array(mapped(*[a.T for a in args], *fixed)).T[:n]
