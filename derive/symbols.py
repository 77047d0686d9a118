"""The one place where the model's symbols are created, as ordered tuples.

Argument order everywhere (generated code, parameter vectors, tests) is the order of these tuples;
nothing relies on ``free_symbols`` or set order.

Paper notation -> ours:

=============================  ==========================  =====================================
paper                          here                        meaning
=============================  ==========================  =====================================
theta_1, theta_2               ``theta1``, ``theta2``      absolute link angles from the downward
                                                           vertical [rad]
d theta_i / dt                 ``omega1``, ``omega2``      link angular velocities [rad/s]
d^2 theta_i / dt^2             ``alpha1``, ``alpha2``      link angular accelerations [rad/s^2]
m_1, m_2                       ``m1``, ``m2``              link masses [kg]
l_1, l_2                       ``l1``, ``l2``              link lengths [m]
(l_i / 2, uniform rod)         ``d1``, ``d2``              centre of mass from proximal joint [m]
(m_i l_i^2 / 12, uniform rod)  ``J1``, ``J2``              inertia about the centre of mass
                                                           [kg m^2]
g                              ``g``                       gravity [m/s^2]
(0: contact when theta2>theta1) ``phi_s``                  stopper limit on the knee angle
                                                           theta2 - theta1 [rad]
k, c, r                        ``k``, ``c``, ``r``         stopper stiffness [N m/rad], damping
                                                           [N m s/rad], switch steepness [1/rad]
                                                           (the adhesion cut uses r [1/(N m)])
(none)                         ``u1``, ``u2``              hip torque on link 1 from the ground,
                                                           knee torque of link 1 on link 2 [N m]
phi = theta_1 - theta_2        ``phi``                     appendix relative angle [rad]
xi                             ``xi``                      damping ratio c / (2 sqrt(k I))
chi                            ``chi``                     coefficient of restitution
I                              ``I_eff``                   effective knee inertia [kg m^2]
=============================  ==========================  =====================================
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

t = sp.Symbol("t", real=True)

theta1, theta2 = sp.symbols("theta1 theta2", real=True)
omega1, omega2 = sp.symbols("omega1 omega2", real=True)
alpha1, alpha2 = sp.symbols("alpha1 alpha2", real=True)

#: generalised coordinates q, velocities v = dq/dt, accelerations a = dv/dt
Q = (theta1, theta2)
V = (omega1, omega2)
A = (alpha1, alpha2)
#: state order of every generated ODE: x = (theta1, theta2, omega1, omega2)
STATE = Q + V

m1, m2 = sp.symbols("m1 m2", positive=True)
l1, l2 = sp.symbols("l1 l2", positive=True)
d1, d2 = sp.symbols("d1 d2", positive=True)
J1, J2 = sp.symbols("J1 J2", nonnegative=True)
g = sp.Symbol("g", nonnegative=True)
phi_s = sp.Symbol("phi_s", real=True)

k = sp.Symbol("k", positive=True)
c = sp.Symbol("c", nonnegative=True)
r = sp.Symbol("r", positive=True)

u1, u2 = sp.symbols("u1 u2", real=True)

#: geometry parameters, in order
GEOMETRY = (m1, m2, l1, l2, d1, d2, J1, J2, g, phi_s)
#: contact parameters, in order
CONTACT = (k, c, r)
#: every model parameter, in order
PARAMETERS = GEOMETRY + CONTACT
#: joint input torques, in order
INPUTS = (u1, u2)

# appendix (restitution) symbols
phi = sp.Symbol("phi", real=True)
xi = sp.Symbol("xi", nonnegative=True)
chi = sp.Symbol("chi", nonnegative=True)
I_eff = sp.Symbol("I_eff", positive=True)
omega_in = sp.Symbol("omega", positive=True)  # approach speed -dphi/dt at contact start
tau = sp.Symbol("tau", nonnegative=True)  # dimensionless time omega0 * t

#: units of every argument entry, by symbol name (the tables above); "1" is dimensionless
UNITS: dict[str, str] = {
    "theta1": "rad", "theta2": "rad", "omega1": "rad/s", "omega2": "rad/s",
    "alpha1": "rad/s^2", "alpha2": "rad/s^2",
    "m1": "kg", "m2": "kg", "l1": "m", "l2": "m", "d1": "m", "d2": "m", "J1": "kg m^2", "J2": "kg m^2",
    "g": "m/s^2", "phi_s": "rad", "k": "N m/rad", "c": "N m s/rad", "r": "1/rad",
    "u1": "N m", "u2": "N m", "xi": "1",
}

BY_NAME: dict[str, sp.Symbol] = {s.name: s for s in PARAMETERS + INPUTS + STATE}


def time_functions() -> tuple[tuple[sp.Function, ...], dict]:
    """theta_i(t) for the Euler-Lagrange step, and the map back to the plain state symbols."""
    q_t = tuple(sp.Function(s.name, real=True)(t) for s in Q)
    back = {}
    for qt, vs, acc in zip(q_t, V, A):
        back[qt.diff(t, 2)] = acc
        back[qt.diff(t)] = vs
    for qt, qs in zip(q_t, Q):
        back[qt] = qs
    return q_t, back


# -- chains: N links, m stoppers ---------------------------------------------------------------------------
#
# A chain's symbols follow the two-link names: theta_i, omega_i, alpha_i, m_i, l_i, d_i, J_i (i = 1..N, links
# proximal to distal), g; joint torques u_i (the parent link, or the ground for i = 1, on link i). For N = 2
# they are the very symbols above (SymPy caches a Symbol by its name and assumptions). A stopper of a scene in
# the chain format has its own parameters, named ``<stopper>.<param>``: angle [rad], k [N m/rad], c [N m s/rad]
# or xi [1] (the damping ratio, with c = 2 xi sqrt(k I(q))), r [1/rad]; the two-link format's one stopper keeps
# the bare names phi_s, k, c, r.


def indexed(stem: str, n: int, **assumptions) -> tuple[sp.Symbol, ...]:
    """``stem1 .. stemN`` as an ordered tuple."""
    return tuple(sp.Symbol(f"{stem}{i}", **assumptions) for i in range(1, n + 1))


@dataclass(frozen=True)
class ChainSymbols:
    """The ordered symbols of an N-link chain: coordinates, rates, accelerations, link parameters, gravity
    and joint torques. ``geometry`` is (m_1..m_N, l_1..l_N, d_1..d_N, J_1..J_N, g)."""

    n: int
    q: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    a: tuple[sp.Symbol, ...]
    mass: tuple[sp.Symbol, ...]
    length: tuple[sp.Symbol, ...]
    com: tuple[sp.Symbol, ...]
    inertia: tuple[sp.Symbol, ...]
    g: sp.Symbol
    u: tuple[sp.Symbol, ...]

    @property
    def state(self) -> tuple[sp.Symbol, ...]:
        return self.q + self.v

    @property
    def geometry(self) -> tuple[sp.Symbol, ...]:
        return self.mass + self.length + self.com + self.inertia + (self.g,)


def chain_symbols(n: int) -> ChainSymbols:
    """The symbols of an n-link chain (for n = 2 the two-link symbols above, in the same objects)."""
    return ChainSymbols(
        n, indexed("theta", n, real=True), indexed("omega", n, real=True), indexed("alpha", n, real=True),
        indexed("m", n, positive=True), indexed("l", n, positive=True), indexed("d", n, positive=True),
        indexed("J", n, nonnegative=True), g, indexed("u", n, real=True))


#: a stopper's parameters, in argument order: (role, assumptions, unit)
STOPPER_PARAMETERS = (("angle", {"real": True}, "rad"), ("k", {"positive": True}, "N m/rad"),
                      ("c", {"nonnegative": True}, "N m s/rad"), ("xi", {"nonnegative": True}, "1"),
                      ("r", {"positive": True}, "1/rad"))


@dataclass(frozen=True)
class StopperSymbols:
    """One stopper's parameter symbols: its limit angle, stiffness, damping (c, or the damping ratio xi) and
    switch steepness."""

    angle: sp.Symbol
    k: sp.Symbol
    c: sp.Symbol
    xi: sp.Symbol
    r: sp.Symbol


def stopper_symbols(name: str | None) -> StopperSymbols:
    """``<name>.angle``, ``<name>.k``, ...; None: the two-link format's bare phi_s, k, c, r (and xi)."""
    if name is None:
        return StopperSymbols(phi_s, k, c, xi, r)
    return StopperSymbols(*(sp.Symbol(f"{name}.{role}", **assume) for role, assume, _ in STOPPER_PARAMETERS))


_UNIT_STEMS = {"theta": "rad", "omega": "rad/s", "alpha": "rad/s^2", "m": "kg", "l": "m", "d": "m",
               "J": "kg m^2", "u": "N m"}


def unit_of(name: str) -> str:
    """The unit of a symbol by its name: the two-link table, a chain's indexed names (theta3: rad, J4: kg m^2,
    ...) and a stopper's dotted ones (knee.k: N m/rad)."""
    if name in UNITS:
        return UNITS[name]
    stem = name.rstrip("0123456789")
    if stem != name and stem in _UNIT_STEMS:
        return _UNIT_STEMS[stem]
    role = name.rpartition(".")[2]
    for r_, _, unit in STOPPER_PARAMETERS:
        if role == r_:
            return unit
    if role == "chi":
        return "1"
    raise KeyError(name)
