"""A scene's contacts at fixed parameters, evaluated through the generated functions only.

The generator emits, per contact, its gap and gap rate, the contact law and its rate, the switched
torque, the stored elastic energy and the impact direction e = d(gap)/dq (module constant ``CONTACTS``).
The engine calls those and re-derives nothing: a new contact law or a second stopper is a change in
``derive/``. Shapes: a state x is (4,), samples xs are (n, 4); results are numpy arrays.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


class Contact:
    """One contact of a loaded ``Model`` for one parameter vector ``p``."""

    def __init__(self, model, spec: dict, p: list[float]):
        self.name: str = spec["name"]
        self.law: str = spec.get("law", "")
        #: which building blocks the contact carries (switch, damping, adhesion_cut, stopper)
        self.blocks: dict[str, bool] = dict(spec.get("blocks", {}))
        names = spec["functions"]
        self._p = ca.DM(list(p))
        self._f = {role: model.function(names[role]) for role in
                   ("gap", "force", "torque", "elastic_energy", "direction")}
        self._maps: dict[tuple[str, int], ca.Function] = {}
        x, xdot = ca.SX.sym("x", 4), ca.SX.sym("xdot", 4)
        g = self._f["gap"](x, self._p)
        # the gap's second derivative along xdot, by differentiating the emitted gap rate (no law re-derived)
        self._f["gap_rates"] = ca.Function("gap_rates", [x, xdot],
                                           [ca.vertcat(g[0], g[1], ca.jacobian(g[1], x) @ xdot)])
        # the gap and the contact law at x alone (the law k delta + c delta' needs no xdot): a cheap scan
        law = self._f["force"](x, ca.DM.zeros(4), self._p)[0]
        self._f["probe"] = ca.Function("probe", [x], [ca.vertcat(g[0], law)])
        e = np.array(self._f["direction"](ca.DM.zeros(4), self._p)).ravel()
        #: the coordinate moved to put a state back on the contact surface: the distal one (the last with a
        #: non-zero entry in e), so the proximal link is left where it is
        self.distal = int(np.nonzero(e)[0][-1])

    # -- symbolic, for building integrands and rigid-mode functions --------------------------------------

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
        """e = d(gap)/dq (2,) as an expression of x."""
        return self._f["direction"](x, self._p)

    # -- numeric -----------------------------------------------------------------------------------------

    def _mapped(self, role: str, *args: np.ndarray) -> np.ndarray:
        return padded_map(self._maps, role, self._f[role], args, (self._p,))

    def gap(self, x: np.ndarray) -> tuple[float, float]:
        """(gap [rad], gap rate [rad/s]) at one state; gap > 0: compressed."""
        g = np.array(self._f["gap"](x, self._p)).ravel()
        return float(g[0]), float(g[1])

    def gaps(self, xs: np.ndarray) -> np.ndarray:
        """(n, 2): gap and gap rate at each sample."""
        return self._mapped("gap", np.atleast_2d(xs))

    def gap_rates(self, xs: np.ndarray, xdots: np.ndarray) -> np.ndarray:
        """(n, 3): gap [rad], its rate [rad/s] and its second derivative [rad/s^2] along xdot."""
        return padded_map(self._maps, "gap_rates", self._f["gap_rates"], (np.atleast_2d(xs), np.atleast_2d(xdots)))

    def probe(self, xs: np.ndarray) -> np.ndarray:
        """(n, 2): the gap [rad] and the contact law T (unswitched) [N m] at each sample (no xdot needed)."""
        return padded_map(self._maps, "probe", self._f["probe"], (np.atleast_2d(xs),))

    def forces(self, xs: np.ndarray, xdots: np.ndarray) -> np.ndarray:
        """(n, 2): the contact law T (unswitched) [N m] and its rate dT/dt [N m/s] along xdot."""
        return self._mapped("force", np.atleast_2d(xs), np.atleast_2d(xdots))

    def torque(self, x: np.ndarray) -> float:
        """The switched torque [N m] at one state."""
        return float(self._f["torque"](x, self._p))

    def elastic_energy(self, x: np.ndarray) -> float:
        """The elastic energy stored in the contact [J] at one state."""
        return float(self._f["elastic_energy"](x, self._p))

    def direction(self, x: np.ndarray) -> np.ndarray:
        """e = d(gap)/dq (2,) at one state."""
        return np.array(self._f["direction"](x, self._p)).ravel()

    def project(self, x: np.ndarray) -> np.ndarray:
        """The state with the gap set to zero by moving the distal coordinate (one Newton step, exact for a
        gap linear in q)."""
        y = np.array(x, dtype=float)
        gap, _ = self.gap(y)
        y[self.distal] -= gap / self.direction(y)[self.distal]
        return y


#: entries a per-object cache of built CasADi Functions keeps (the oldest goes first): simulate reuses its
#: simulators, so their caches live as long as the Model, and a sweep asks for ever new chunk lengths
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
    """``f`` evaluated on each row of the (n, k) arrays ``rows`` (``fixed`` passed to every call) -> (n, m).

    Mapped over the next power of two up to 1024, then the next multiple of 1024 (the last row repeated):
    a run asks for many different n, and building a mapped Function costs ~0.5 ms, more than evaluating
    it for a few rows; this keeps a handful of them."""
    n = rows[0].shape[0]
    if n == 0:
        return np.zeros((0, f.size1_out(0)))
    size = 1 << max(0, (n - 1).bit_length()) if n <= 1024 else -(-n // 1024) * 1024
    mapped = cached(cache, (name, size), lambda: f.map(size))
    args = [np.vstack([r, np.repeat(r[-1:], size - n, axis=0)]) if size > n else r for r in rows]
    return np.array(mapped(*[a.T for a in args], *fixed)).T[:n]
