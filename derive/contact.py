"""Spring-damper stopper at the knee, switched by smooth Heavisides (eqs 7-16).

With the penetration delta = theta2 - theta1 - phi_s (the paper: phi_s = 0, contact when
theta2 > theta1) the contact torque on the upper link is (eq 12)

    T_ct = k delta + c d(delta)/dt,

the torque on the lower link is -T_ct (eq 13), and the generalised contact force is

    Q_ct = -U(delta) U(T_ct) T_ct e = U(delta) U(T_ct) T_ct (1, -1)^T      (eqs 15-16)

with e = d(delta)/dq = (-1, 1) the contact's direction (``direction``; the one place it is written).

where U(delta) switches the stopper on (eq 9) and U(T_ct) forbids adhesion (eq 14). Each factor is an
optional building block so that a scene carries only what it needs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from . import symbols as s


def smooth_heaviside(x: sp.Expr, steepness: sp.Expr = s.r) -> sp.Expr:
    """U(x) ~ (1 + tanh(r x)) / 2 (eq 9, left form). Bounded for every x: no overflow."""
    return (1 + sp.tanh(steepness * x)) / 2


def logistic(x: sp.Expr, steepness: sp.Expr = s.r) -> sp.Expr:
    """The paper's logistic 1 / (1 + exp(-2 r x)) (eq 9, right form). Equal to ``smooth_heaviside``
    but exp overflows for r x << 0 and its derivative becomes inf/inf; never emitted."""
    return 1 / (1 + sp.exp(-2 * steepness * x))


@dataclass(frozen=True)
class ContactBlocks:
    """Which pieces of the contact model a scene carries.

    stopper: any contact at all (False: the free double pendulum).
    switch: multiply by U(delta) (False: a permanently engaged spring, as in the appendix).
    damping: the c d(delta)/dt term (False: elastic, c = 0).
    adhesion_cut: multiply by U(T_ct) (eq 14). Needed even without damping: the switch's tail leaks
        U(delta) k delta < 0 across an open gap, an adhesive spring that the cut removes.
    """

    stopper: bool = True
    switch: bool = True
    damping: bool = True
    adhesion_cut: bool = True

    def __post_init__(self) -> None:
        if not self.stopper and (self.switch or self.damping or self.adhesion_cut):
            object.__setattr__(self, "switch", False)
            object.__setattr__(self, "damping", False)
            object.__setattr__(self, "adhesion_cut", False)

    @classmethod
    def none(cls) -> ContactBlocks:
        return cls(stopper=False, switch=False, damping=False, adhesion_cut=False)


Step = Callable[[sp.Expr], sp.Expr]


def penetration(q: tuple = s.Q) -> sp.Expr:
    """delta = theta2 - theta1 - phi_s [rad]; > 0 means the stopper is compressed."""
    return joint_gap(q, 1, "upper", s.phi_s)


def penetration_rate(v: tuple = s.V) -> sp.Expr:
    """d(delta)/dt = omega2 - omega1 [rad/s]."""
    return v[1] - v[0]


def direction(q: tuple = s.Q) -> sp.Matrix:
    """e = d(delta)/dq, the contact's direction in joint space (n_q x 1; (-1, 1) for the knee).

    The impact acts along e: the generalised contact force is -T e (eqs 15-16) and the effective
    inertia is 1 / (e^T M^-1 e) (eq 20). Derived from ``penetration``, never written by hand."""
    return sp.Matrix([penetration(q)]).jacobian(sp.Matrix(q)).T


#: the gap as atoms: code generation keeps delta and d(delta)/dt as computed quantities so that a
#: baked coefficient is never distributed over theta2 - theta1 (k theta2 - k theta1 loses the gap)
DELTA = sp.Symbol("delta", real=True)
DELTA_RATE = sp.Symbol("delta_rate", real=True)


def _gap(q: tuple, v: tuple, atoms: bool) -> tuple[sp.Expr, sp.Expr]:
    return (DELTA, DELTA_RATE) if atoms else (penetration(q), penetration_rate(v))


def contact_torque(blocks: ContactBlocks, q: tuple = s.Q, v: tuple = s.V, atoms: bool = False) -> sp.Expr:
    """T_ct = k delta + c d(delta)/dt on the upper link (eq 12), without any switch [N m]."""
    if not blocks.stopper:
        return sp.Integer(0)
    delta, rate = _gap(q, v, atoms)
    return spring_damper(blocks, s.k, s.c, delta, rate)


def contact_switch(blocks: ContactBlocks, step: Step = smooth_heaviside, q: tuple = s.Q,
                   v: tuple = s.V, atoms: bool = False) -> sp.Expr:
    """The product of the switches the blocks ask for: U(delta) (eq 9) and U(T_ct) (eq 14)."""
    if not blocks.stopper:
        return sp.Integer(0)
    return switches(blocks, step, _gap(q, v, atoms)[0], contact_torque(blocks, q, v, atoms))


def contact_forces(blocks: ContactBlocks, step: Step = smooth_heaviside, q: tuple = s.Q,
                   v: tuple = s.V, atoms: bool = False) -> sp.Matrix:
    """Generalised contact force (T_ct^1, T_ct^2) times the switches, on (theta1, theta2) (eqs 12-16).
    With ``atoms`` the gap appears as the symbols DELTA, DELTA_RATE (see ``gap_definitions``)."""
    torque = contact_switch(blocks, step, q, v, atoms) * contact_torque(blocks, q, v, atoms)
    return -torque * direction(q)


def gap_definitions(q: tuple = s.Q, v: tuple = s.V) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """What DELTA and DELTA_RATE stand for, in evaluation order."""
    return ((DELTA, penetration(q)), (DELTA_RATE, penetration_rate(v)))


#: the time derivatives of the gap atoms along a given xdot (for the rate of the contact force)
DELTA_DOT = sp.Symbol("delta_dot", real=True)
DELTA_RATE_DOT = sp.Symbol("delta_rate_dot", real=True)


def spring_damper(blocks: ContactBlocks, k: sp.Expr, c: sp.Expr, delta: sp.Expr, rate: sp.Expr) -> sp.Expr:
    """T = k delta + c d(delta)/dt (eq 12), the damping term only with ``blocks.damping`` [N m]: the one
    place the law is written, for the paper's knee (``contact_torque``) and for every ``Contact``."""
    torque = k * delta
    if blocks.damping:
        torque += c * rate
    return torque


def switches(blocks: ContactBlocks, step: Step, delta: sp.Expr, torque: sp.Expr) -> sp.Expr:
    """U(delta) (eq 9) times U(T) (eq 14), each where the blocks ask for it (``step``: U with its steepness)."""
    factor = sp.Integer(1)
    if blocks.switch:
        factor *= step(delta)
    if blocks.adhesion_cut:
        factor *= step(torque)
    return factor


def joint_gap(q: tuple, joint: int, side: str, angle: sp.Expr) -> sp.Expr:
    """The gap of a joint-limit stopper [rad], > 0 when compressed: with the joint's angle
    phi = theta_joint - theta_parent (theta_1 for the hip, joint 0), phi - angle for a stopper on the
    ``upper`` side (touched when phi exceeds its angle), angle - phi on the ``lower`` side. The paper's knee:
    joint 1, upper, angle phi_s: theta2 - theta1 - phi_s."""
    phi = q[joint] - q[joint - 1] if joint > 0 else q[0]
    if side == "upper":
        return phi - angle
    if side == "lower":
        return angle - phi
    raise ValueError(f"side = {side!r}: allowed upper, lower")


@dataclass(frozen=True)
class Contact:
    """One contact of a scene: its name, law and blocks, its gap delta(q) and its parameters.

    Everything the runtime needs about a contact is derived from ``gap`` here and emitted: the
    direction e = d(delta)/dq, the gap rate e . v, the law T(delta, d(delta)/dt) and its rate, the
    switched torque and the stored energy. The gap and its rate appear as the atoms ``atoms`` (printed
    as computed quantities, so that a baked coefficient is never distributed over theta2 - theta1).

    ``damping``: ``"c"``, a constant damping c (the parameter ``params.c``); ``"xi"``, the damping ratio
    ``params.xi`` with c = 2 xi sqrt(k I(q)) (eq 19 per impact), I(q) = 1 / (e^T M(q)^-1 e) the contact's
    effective inertia at the current configuration, written as the atom ``inertia`` (its definition, from
    the factor of M, and that of its rate ``inertia_rate`` are the caller's: ``derive.model``), so that every
    impact has restitution chi(xi) wherever the chain is (for N >= 3, or a hip stopper, I depends on q).
    """

    name: str
    blocks: ContactBlocks
    gap: sp.Expr
    q: tuple[sp.Symbol, ...] = s.Q
    v: tuple[sp.Symbol, ...] = s.V
    params: s.StopperSymbols = s.stopper_symbols(None)
    damping: str = "c"
    law: str = "spring-damper"
    atoms: tuple[sp.Symbol, sp.Symbol] = (DELTA, DELTA_RATE)
    rate_atoms: tuple[sp.Symbol, sp.Symbol] = (DELTA_DOT, DELTA_RATE_DOT)
    inertia: sp.Symbol | None = None
    inertia_rate: sp.Symbol | None = None

    def direction(self) -> sp.Matrix:
        """e = d(delta)/dq (n_q x 1)."""
        return sp.Matrix([self.gap]).jacobian(sp.Matrix(self.q)).T

    def rate(self) -> sp.Expr:
        """d(delta)/dt = d(delta)/dq . v [rad/s]."""
        return sp.expand((self.direction().T * sp.Matrix(self.v))[0, 0])

    def definitions(self) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        """What the atoms delta, d(delta)/dt stand for, in evaluation order."""
        return tuple(zip(self.atoms, (self.gap, self.rate()), strict=True))

    def rate_definitions(self, xdot: tuple[sp.Symbol, ...]) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        """The atoms' derivatives along xdot: d(atom)/dx . xdot."""
        x, xd = sp.Matrix(self.q + self.v), sp.Matrix(xdot)
        return tuple((sym, sp.expand((sp.Matrix([expr]).jacobian(x) * xd)[0, 0]))
                     for sym, expr in zip(self.rate_atoms, (self.gap, self.rate()), strict=True))

    def damping_coefficient(self) -> sp.Expr:
        """c [N m s/rad]: the constant, or 2 xi sqrt(k I) on the inertia atom (eq 19)."""
        p = self.params
        if self.damping == "xi":
            return 2 * p.xi * sp.sqrt(p.k * self.inertia)
        return p.c

    def law_torque(self) -> sp.Expr:
        """T = k delta + c d(delta)/dt without any switch (eq 12) [N m], on the atoms."""
        delta, rate = self.atoms
        return spring_damper(self.blocks, self.params.k, self.damping_coefficient(), delta, rate)

    def law_torque_rate(self) -> sp.Expr:
        """dT/dt = dT/dx . xdot through the atoms (the rate atoms stand for d(atom)/dx . xdot; with the
        damping ratio, the inertia's rate atom for dI/dt)."""
        T = self.law_torque()
        out = sum((T.diff(a) * ra for a, ra in zip(self.atoms, self.rate_atoms, strict=True)), sp.Integer(0))
        if self.damping == "xi" and self.blocks.damping:
            out += T.diff(self.inertia) * self.inertia_rate
        return out

    def torque(self) -> sp.Expr:
        """U(delta) U(T) T, the torque that enters the dynamics (eqs 9, 12, 14) [N m]."""
        T = self.law_torque()
        return switches(self.blocks, self._step, self.atoms[0], T) * T

    def _step(self, x: sp.Expr) -> sp.Expr:
        return smooth_heaviside(x, self.params.r)

    def force(self) -> sp.Matrix:
        """Generalised contact force Q_c = -torque * e (eqs 15-16) [N m]."""
        return -self.torque() * self.direction()

    def elastic_energy(self) -> sp.Expr:
        """U(delta) k delta^2 / 2 [J] (the switch without the adhesion cut: the stored spring energy)."""
        only_switch = ContactBlocks(stopper=True, switch=self.blocks.switch, damping=False, adhesion_cut=False)
        delta = self.atoms[0]
        return switches(only_switch, self._step, delta, delta) * self.params.k * delta**2 / 2


def contact_atoms(name: str | None) -> tuple[tuple[sp.Symbol, sp.Symbol], tuple[sp.Symbol, sp.Symbol]]:
    """The gap atoms of a contact and their rate atoms: the paper's knee (None) keeps delta, delta_rate;
    a chain's stopper ``knee`` has knee_delta, knee_delta_rate, ... (C and Python identifiers). The stopper's
    name leads and the quantity ends the name, so no two stoppers' atoms can share a name (with the quantity
    first, delta_rate_knee would be the knee's rate and the gap of a stopper named rate_knee)."""
    if name is None:
        return (DELTA, DELTA_RATE), (DELTA_DOT, DELTA_RATE_DOT)
    return ((sp.Symbol(f"{name}_delta", real=True), sp.Symbol(f"{name}_delta_rate", real=True)),
            (sp.Symbol(f"{name}_delta_dot", real=True), sp.Symbol(f"{name}_delta_rate_dot", real=True)))


def joint_torques(q: tuple, joints: dict[int, sp.Symbol]) -> sp.Matrix:
    """Generalised force of joint torques {joint: u}: the parent link (the ground for joint 0) on link
    ``joint``, reacting on the parent: u (d phi / dq) with phi = theta_joint - theta_parent."""
    out = sp.zeros(len(q), 1)
    for j, u in joints.items():
        out[j] += u
        if j > 0:
            out[j - 1] -= u
    return out
