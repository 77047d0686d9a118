"""The paper's printed equations, transcribed as SymPy expressions and tagged with their numbers.

Transcribed as printed, misprints included; where the print is wrong a ``corrected`` expression and a
one-line description of the misprint stand beside it. Equations that are "= 0" are given by their
left-hand side. The paper's scene: uniform rods, stopper at theta2 = theta1.

Symbols: theta_i, dtheta_i/dt, d2theta_i/dt2 are ``theta_i, omega_i, alpha_i``; U is an undefined
Heaviside ``U(x)`` in eqs 7-8; phi, dphi/dt, d2phi/dt2 of the appendix are ``phi, phi_d, phi_dd``;
I is ``I_eff``, omega (approach speed) ``omega``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .symbols import (
    I_eff,
    c,
    g,
    k,
    l1,
    l2,
    m1,
    m2,
    omega_in,
    phi,
    r,
    xi,
)
from .symbols import alpha1 as a1
from .symbols import alpha2 as a2
from .symbols import omega1 as w1
from .symbols import omega2 as w2
from .symbols import theta1 as th1
from .symbols import theta2 as th2

U = sp.Function("U")  # the (exact) Heaviside step of eqs 7-8
l21 = sp.Symbol("l21", positive=True)  # the misprinted length in eq 8
phi_d, phi_dd = sp.symbols("phi_d phi_dd", real=True)
t_c, phid_c = sp.symbols("t_c phid_c")
r_m, r_l = sp.symbols("r_m r_l", positive=True)


@dataclass(frozen=True)
class PaperEquation:
    number: str
    what: str
    printed: sp.Expr
    corrected: sp.Expr | None = None
    misprint: str | None = None


def _logistic(x: sp.Expr) -> sp.Expr:
    return 1 / (1 + sp.exp(-2 * r * x))


C = sp.cos(th1 - th2)
S = sp.sin(th1 - th2)

T_1 = m1 * l1**2 * w1**2 / 6 + m2 / 2 * (l2**2 * w2**2 / 3 + l1**2 * w1**2 + l1 * l2 * w1 * w2 * C)
V_1 = -m1 * g * l1 * sp.cos(th1) / 2 - m2 * g * (l1 * sp.cos(th1) + l2 * sp.cos(th2) / 2)
L_3 = (m1 * l1**2 * w1**2 / 6 + m2 / 2 * (l2**2 * w2**2 / 3 + l1**2 * w1**2 + l1 * l2 * w1 * w2 * C)
       + m1 * g * l1 * sp.cos(th1) / 2 + m2 * g * (l1 * sp.cos(th1) + l2 * sp.cos(th2) / 2))

EQ5 = ((m1 + 3 * m2) / 3 * l1**2 * a1 + m2 * l1 * l2 * a2 * C / 2 + m2 * l1 * l2 * w2**2 * S / 2
       + (m1 + 2 * m2) / 2 * g * l1 * sp.sin(th1))


def _eq6(l_mid: sp.Expr) -> sp.Expr:
    return (m2 * l2**2 * a2 / 3 + m2 * l1 * l2 * a1 * C / 2 - m2 * l1 * l_mid * w1**2 * S / 2
            + m2 * g * l2 * sp.sin(th2) / 2)


EQ6 = _eq6(l2)
SPRING1 = k * (th1 - th2) + c * (w1 - w2)  # k(theta1 - theta2) + c(dtheta1 - dtheta2)
SPRING2 = k * (th2 - th1) + c * (w2 - w1)
T_CT1 = k * (th2 - th1) + c * (w2 - w1)  # eq 12

EQ14_TANH = (1 + sp.tanh(r * (k * (th2 - th1) + c * (w2 - w1)))) / 2
# as printed: e^{-2 r k (theta2 - theta1) + c (dtheta2 - dtheta1)}: the bracket around the torque is lost
EQ14_PRINTED = 1 / (1 + sp.exp(-2 * r * k * (th2 - th1) + c * (w2 - w1)))
EQ14_CORRECTED = _logistic(T_CT1)

I_20 = (4 * r_m + 3) * m2 * l1**2 / (6 * (6 * r_l**2 + 6 * r_l + 2 * r_m * r_l**2 + 2))
RATIOS = {r_m: m1 / m2, r_l: l1 / l2}
CHI_17 = sp.exp(-xi / sp.sqrt(1 - xi**2) * sp.acos(2 * xi**2 - 1))
DT_18 = sp.sqrt(I_eff / k) * sp.acos(2 * xi**2 - 1) / sp.sqrt(1 - xi**2)
XI_19 = c / (2 * sp.sqrt(k * I_eff))


def equations() -> tuple[PaperEquation, ...]:
    """Every equation the toolkit derives, as printed (eqs 1-3, 5-21, 26-33)."""
    both = _logistic(th2 - th1) * _logistic(T_CT1)
    return (
        PaperEquation("1a", "kinetic energy T", T_1),
        PaperEquation("1b", "potential energy V (datum at the upper hinge)", V_1),
        PaperEquation("2", "Lagrangian L = T - V", T_1 - V_1),
        PaperEquation("3", "Lagrangian, expanded", L_3),
        PaperEquation("5", "equation of motion, upper link", EQ5),
        PaperEquation("6", "equation of motion, lower link", EQ6),
        PaperEquation("7", "upper link with Heaviside-switched stopper", EQ5 + U(th2 - th1) * SPRING1),
        PaperEquation("8", "lower link with Heaviside-switched stopper",
                      _eq6(l21) + U(th2 - th1) * SPRING2, EQ6 + U(th2 - th1) * SPRING2,
                      "the centripetal term reads l_{21}; it is l_2 (m2 l1 l2 dtheta1^2 sin/2)"),
        PaperEquation("9", "smooth Heaviside: (1 + tanh(r x))/2 = 1/(1 + exp(-2 r x))",
                      _logistic(th2 - th1)),
        PaperEquation("10", "upper link, logistic switch", EQ5 + SPRING1 * _logistic(th2 - th1)),
        PaperEquation("11", "lower link, logistic switch", EQ6 + SPRING2 * _logistic(th2 - th1)),
        PaperEquation("12", "contact torque on the upper link T_ct^1", T_CT1),
        PaperEquation("13", "contact torque on the lower link T_ct^2", SPRING1),
        PaperEquation("14", "adhesion cut U(T_ct^1)", EQ14_PRINTED, EQ14_CORRECTED,
                      "the logistic form lost the bracket: exp(-2 r k (theta2-theta1) + c (...)) for "
                      "exp(-2 r (k (theta2-theta1) + c (...))); the tanh form beside it is right"),
        PaperEquation("15", "working equation, upper link (switch x adhesion cut)", EQ5 + SPRING1 * both),
        PaperEquation("16", "working equation, lower link (switch x adhesion cut)", EQ6 + SPRING2 * both),
        PaperEquation("17", "coefficient of restitution chi(xi), xi < 1", CHI_17),
        PaperEquation("18", "impact duration delta t", DT_18),
        PaperEquation("19", "damping ratio xi", XI_19),
        PaperEquation("20", "effective knee inertia I", I_20.subs(RATIOS)),
        PaperEquation("21", "I depends on masses and lengths through m2 l1^2 f(r_m, r_l) only",
                      sp.simplify(I_20 / (m2 * l1**2))),
        PaperEquation("26", "reduced contact equation, upper link",
                      (m1 + 3 * m2) / 3 * l1**2 * a1 + m2 * l1 * l2 * a2 / 2 + SPRING1),
        PaperEquation("27", "reduced contact equation, lower link",
                      m2 * l2**2 * a2 / 3 + m2 * l1 * l2 * a1 / 2 + SPRING2),
        PaperEquation("28", "reduced oscillator I phi'' + c phi' + k phi", I_eff * phi_dd + c * phi_d + k * phi),
        PaperEquation("29", "effective inertia (= eq 20)", I_20.subs(RATIOS)),
        PaperEquation("30", "contact end t_c (= eq 18)", DT_18),
        PaperEquation("31", "separation speed dphi/dt at t_c", omega_in * sp.exp(
            -xi / sp.sqrt(1 - xi**2) * sp.acos(2 * xi**2 - 1))),
        PaperEquation("32", "damping ratio (= eq 19)", XI_19),
        PaperEquation("33", "coefficient of restitution (= eq 17)", CHI_17),
    )


#: misprints and slips outside the equations, reported with the check table
TEXT_MISPRINTS = (
    "Section 3.1: k = 10^12 'N m'; a torsional stiffness is in N m/rad.",
    "Eq 15: the exponent's bracket opens with '(' and closes with '}' (typographical; the meaning is clear).",
    "Fig. 5 caption: '(a) theta1 (alpha = 0.9)' for chi = 0.9.",
    "Nomenclature: the rows 'k spring stiffness / damping coefficient' and 'c coefficient in logistic "
    "function / contact force torque' are shifted: c is the damping coefficient, r the logistic coefficient.",
    "Section 3.1.1: omega(t) is said to be shown in Fig. 10; Fig. 10 shows energy for two initial "
    "conditions (omega(t) is Fig. 13, for chi = 0).",
)

__all__ = ["TEXT_MISPRINTS", "PaperEquation", "U", "equations"]
