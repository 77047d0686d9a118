"""Compare what the toolkit derives with the paper's printed equations (``derive --check``).

Each row: equation number, what it is, verdict. A verdict is ``identical`` when
simplify(derived - printed) == 0, ``identical after fixing misprint: ...`` when only the documented
correction agrees, and ``differs: ...`` otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import contact, energies, paper, restitution
from . import symbols as s
from .lagrange import EquationsOfMotion, double_pendulum

#: the paper's links: uniform rods (COM at l/2, inertia m l^2/12), stopper at theta2 = theta1
UNIFORM = {s.d1: s.l1 / 2, s.d2: s.l2 / 2, s.J1: s.m1 * s.l1**2 / 12, s.J2: s.m2 * s.l2**2 / 12,
           s.phi_s: 0}

IDENTICAL = "identical"
FIXED = "identical after fixing misprint"
DIFFERS = "differs"


@dataclass(frozen=True)
class Row:
    number: str
    what: str
    verdict: str
    detail: str = ""

    @property
    def ok(self) -> bool:
        return not self.verdict.startswith(DIFFERS)


def _exp_as_tanh(expr: sp.Expr) -> sp.Expr:
    """exp(z) = (1 + tanh(z/2)) / (1 - tanh(z/2)), tanh arguments expanded: the logistic and the
    tanh forms of a switch become the same rational function of one tanh atom."""
    expr = expr.replace(sp.exp, lambda z: (1 + sp.tanh(z / 2)) / (1 - sp.tanh(z / 2)))
    return expr.replace(sp.tanh, lambda z: sp.tanh(sp.expand(z)))


def _canonical_acos(expr: sp.Expr) -> sp.Expr:
    """acos(y) = pi - acos(-y): keep whichever of y, -y sorts first, so both sides agree."""
    def pick(y: sp.Expr) -> sp.Expr:
        y, neg = sp.expand(y), sp.expand(-y)
        return sp.acos(y) if sp.default_sort_key(y) <= sp.default_sort_key(neg) else sp.pi - sp.acos(neg)
    return expr.replace(sp.acos, pick)


def same(a: sp.Expr, b: sp.Expr) -> bool:
    """simplify(a - b) == 0, helped by two exact identities (logistic = tanh form, acos reflection)
    so that the cheap steps decide most rows."""
    diff = sp.sympify(a) - sp.sympify(b)
    if sp.expand(diff) == 0:
        return True
    if diff.has(sp.tanh):
        rational = _exp_as_tanh(diff)
        atoms = {a: sp.Dummy() for a in rational.atoms(sp.tanh, sp.sin, sp.cos)}
        numerator, _ = sp.fraction(sp.together(rational.xreplace(atoms)))
        if sp.expand(numerator) == 0:
            return True
    return sp.simplify(_canonical_acos(diff)) == 0


@cache
def _eom() -> EquationsOfMotion:
    return double_pendulum()


def _residual(blocks: contact.ContactBlocks | None, step: contact.Step) -> sp.Matrix:
    forces = None if blocks is None else contact.contact_forces(blocks, step)
    return _eom().residual(forces).subs(UNIFORM)


NO_CUT = contact.ContactBlocks(switch=True, damping=True, adhesion_cut=False)
FULL = contact.ContactBlocks(switch=True, damping=True, adhesion_cut=True)


def _xi_from_scaling() -> sp.Expr:
    """Eq 19 from the nondimensionalisation: c/I = 2 xi omega0 with omega0 = sqrt(k/I)."""
    return sp.solve(sp.Eq(s.c / s.I_eff, 2 * s.xi * sp.sqrt(s.k / s.I_eff)), s.xi)[0]


def _inertia_in_ratios() -> sp.Expr:
    """I / (m2 l1^2) with m1 = r_m m2, l1 = r_l l2: must depend on r_m, r_l alone (eq 21)."""
    inertia = restitution.effective_inertia(_eom()).subs(UNIFORM)
    scaled = inertia.subs({s.m1: paper.r_m * s.m2, s.l1: paper.r_l * s.l2})
    return sp.simplify(scaled / (s.m2 * (paper.r_l * s.l2) ** 2))


def derived_expressions() -> dict[str, Callable[[], sp.Expr]]:
    """Our derivation of each printed equation, in the paper's setting (uniform rods, phi_s = 0)."""
    heav = paper.U
    dt = lambda: sp.sqrt(s.I_eff / s.k) * restitution.underdamped().tau_c
    chi = lambda: restitution.underdamped().chi
    inertia = lambda: restitution.effective_inertia(_eom()).subs(UNIFORM)
    return {
        "1a": lambda: energies.kinetic_energy().subs(UNIFORM),
        "1b": lambda: energies.potential_energy().subs(UNIFORM),
        "2": lambda: _eom().lagrangian.subs(UNIFORM),
        "3": lambda: _eom().lagrangian.subs(UNIFORM),
        "5": lambda: _residual(None, heav)[0],
        "6": lambda: _residual(None, heav)[1],
        "7": lambda: _residual(NO_CUT, heav)[0],
        "8": lambda: _residual(NO_CUT, heav)[1],
        "9": lambda: contact.smooth_heaviside(s.theta2 - s.theta1),
        "10": lambda: _residual(NO_CUT, contact.smooth_heaviside)[0],
        "11": lambda: _residual(NO_CUT, contact.smooth_heaviside)[1],
        "12": lambda: contact.contact_torque(FULL).subs(UNIFORM),
        "13": lambda: -contact.contact_torque(FULL).subs(UNIFORM),
        "14": lambda: contact.smooth_heaviside(contact.contact_torque(FULL).subs(UNIFORM)),
        "15": lambda: _residual(FULL, contact.smooth_heaviside)[0],
        "16": lambda: _residual(FULL, contact.smooth_heaviside)[1],
        "17": chi,
        "18": dt,
        "19": _xi_from_scaling,
        "20": inertia,
        "21": _inertia_in_ratios,
        "26": lambda: restitution.reduced_equations(_eom()).subs(UNIFORM)[0],
        "27": lambda: restitution.reduced_equations(_eom()).subs(UNIFORM)[1],
        "28": lambda: restitution.reduced_oscillator(_eom()).subs(sp.Symbol("phi_d", real=True), paper.phi_d)
        .subs(sp.Symbol("phi_dd", real=True), paper.phi_dd),
        "29": inertia,
        "30": dt,
        "31": lambda: s.omega_in * chi(),
        "32": _xi_from_scaling,
        "33": chi,
    }


def check_equation(eq: paper.PaperEquation, derived: sp.Expr) -> Row:
    if same(derived, eq.printed):
        return Row(eq.number, eq.what, IDENTICAL)
    if eq.corrected is not None and same(derived, eq.corrected):
        return Row(eq.number, eq.what, f"{FIXED}: {eq.misprint}")
    return Row(eq.number, eq.what, f"{DIFFERS}: derived {sp.sstr(derived)[:120]} vs printed "
                                   f"{sp.sstr(eq.printed)[:120]}")


def check_all() -> list[Row]:
    derived = derived_expressions()
    return [check_equation(eq, derived[eq.number]()) for eq in paper.equations()]


def format_table(rows: list[Row]) -> str:
    width = max(len(r.what) for r in rows)
    lines = [f"{'eq':>4}  {'what':<{width}}  verdict", f"{'-' * 4}  {'-' * width}  {'-' * 7}"]
    lines += [f"{r.number:>4}  {r.what:<{width}}  {r.verdict}" for r in rows]
    lines += ["", "Misprints outside the equations:"] + [f"  - {m}" for m in paper.TEXT_MISPRINTS]
    return "\n".join(lines)
