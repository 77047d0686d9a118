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
    return q[1] - q[0] - s.phi_s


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
    torque = s.k * delta
    if blocks.damping:
        torque += s.c * rate
    return torque


def contact_switch(blocks: ContactBlocks, step: Step = smooth_heaviside, q: tuple = s.Q,
                   v: tuple = s.V, atoms: bool = False) -> sp.Expr:
    """The product of the switches the blocks ask for: U(delta) (eq 9) and U(T_ct) (eq 14)."""
    if not blocks.stopper:
        return sp.Integer(0)
    factor = sp.Integer(1)
    if blocks.switch:
        factor *= step(_gap(q, v, atoms)[0])
    if blocks.adhesion_cut:
        factor *= step(contact_torque(blocks, q, v, atoms))
    return factor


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


@dataclass(frozen=True)
class Contact:
    """One contact of a scene: its name, law and blocks, and its gap delta(q) printed as atoms.

    Everything the runtime needs about a contact is derived from ``gap`` here and emitted: the
    direction e = d(delta)/dq, the gap rate e . v, the law T(delta, d(delta)/dt) and its rate, the
    switched torque and the stored energy. A second stopper is a second Contact (its own name, gap
    and atom symbols); today every scene with a stopper has exactly one, the knee.
    """

    name: str
    blocks: ContactBlocks
    gap: sp.Expr
    law: str = "spring-damper"
    atoms: tuple[sp.Symbol, sp.Symbol] = (DELTA, DELTA_RATE)
    rate_atoms: tuple[sp.Symbol, sp.Symbol] = (DELTA_DOT, DELTA_RATE_DOT)

    def direction(self) -> sp.Matrix:
        """e = d(delta)/dq (n_q x 1)."""
        return sp.Matrix([self.gap]).jacobian(sp.Matrix(s.Q)).T

    def rate(self) -> sp.Expr:
        """d(delta)/dt = d(delta)/dq . v [rad/s]."""
        return sp.expand((self.direction().T * sp.Matrix(s.V))[0, 0])

    def definitions(self) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        """What the atoms delta, d(delta)/dt stand for, in evaluation order."""
        return tuple(zip(self.atoms, (self.gap, self.rate()), strict=True))

    def rate_definitions(self, xdot: tuple[sp.Symbol, ...]) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        """The atoms' derivatives along xdot: d(atom)/dx . xdot."""
        x, xd = sp.Matrix(s.STATE), sp.Matrix(xdot)
        return tuple((sym, sp.expand((sp.Matrix([expr]).jacobian(x) * xd)[0, 0]))
                     for sym, expr in zip(self.rate_atoms, (self.gap, self.rate()), strict=True))

    def _on_atoms(self, expr: sp.Expr) -> sp.Expr:
        return expr.subs({DELTA: self.atoms[0], DELTA_RATE: self.atoms[1]}, simultaneous=True)

    def law_torque(self) -> sp.Expr:
        """T = k delta + c d(delta)/dt without any switch (eq 12) [N m], on the atoms."""
        return self._on_atoms(contact_torque(self.blocks, atoms=True))

    def law_torque_rate(self) -> sp.Expr:
        """dT/dt = dT/dx . xdot through the atoms (the rate atoms stand for d(atom)/dx . xdot)."""
        T = self.law_torque()
        return sum((T.diff(a) * ra for a, ra in zip(self.atoms, self.rate_atoms, strict=True)), sp.Integer(0))

    def torque(self) -> sp.Expr:
        """U(delta) U(T) T, the torque that enters the dynamics (eqs 9, 12, 14) [N m]."""
        return self._on_atoms(contact_switch(self.blocks, atoms=True)) * self.law_torque()

    def force(self) -> sp.Matrix:
        """Generalised contact force Q_c = -torque * e (eqs 15-16) [N m]."""
        return -self.torque() * self.direction()

    def elastic_energy(self) -> sp.Expr:
        """U(delta) k delta^2 / 2 [J] (the switch without the adhesion cut: the stored spring energy)."""
        switch = contact_switch(ContactBlocks(stopper=True, switch=self.blocks.switch, damping=False,
                                              adhesion_cut=False), atoms=True)
        return self._on_atoms(switch * s.k * DELTA**2 / 2)


def input_forces(hip: bool, knee: bool) -> sp.Matrix:
    """Generalised force of a hip torque u1 (ground on link 1) and a knee torque u2 (link 1 on link 2).

    The knee torque acts on link 2 and reacts on link 1: Q_u = (u1 - u2, u2).
    """
    u1 = s.u1 if hip else sp.Integer(0)
    u2 = s.u2 if knee else sp.Integer(0)
    return sp.Matrix([u1 - u2, u2])
