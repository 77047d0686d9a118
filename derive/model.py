"""Assemble the symbolic functions a scene asks for, with baked parameters folded in.

Every function is a list of named, ordered arguments (x, xdot, u, p) and named outputs; this is the
spec the printers and templates render, so argument order is explicit and never taken from
``free_symbols``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import contact, energies, restitution
from . import symbols as s
from .lagrange import EquationsOfMotion, double_pendulum
from .scene import INPUT_NAMES, Output, Scene

XDOT = tuple(sp.Symbol(f"xdot{i}", real=True) for i in range(4))


@dataclass(frozen=True)
class Argument:
    name: str  # C / CasADi argument name
    symbols: tuple[sp.Symbol, ...]
    doc: str


@dataclass(frozen=True)
class FunctionSpec:
    name: str  # quantity; the C symbol is <scene>_<name>
    doc: str
    args: tuple[Argument, ...]
    out_name: str
    out: sp.Matrix  # column vector (or flattened row-major matrix)
    out_doc: str
    targets: frozenset[str]
    #: (symbol, expression) evaluated first, in order; the gap delta and its rate
    prelude: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()

    def substituted(self) -> sp.Matrix:
        """The outputs with the prelude substituted back (for references and symbolic checks)."""
        out = self.out
        for sym, expr in reversed(self.prelude):
            out = out.subs(sym, expr)
        return out


@cache
def _eom() -> EquationsOfMotion:
    return double_pendulum()


def contact_blocks(scene: Scene) -> contact.ContactBlocks:
    """Only the blocks the scene needs: no stopper -> none; c baked at 0 -> no damping.

    The adhesion cut stays even without damping: the smooth switch leaks U(delta) k delta < 0 across
    an open gap (delta < 0), an adhesive spring of stiffness ~k/2 within ~1/r of the stopper. Without
    the cut the paper's initial condition (on the stopper, at rest) is glued there: with k = 1e12 and
    r = 1e10 the leak holds up to ~0.1 k/r = 10 N m against a gravity torque of ~0.01 N m, and the
    integrators stall resolving a 1e8 rad/s oscillation (measured: CV_TOO_MUCH_WORK at t = 4.8e-3 s).
    """
    ct = scene.contact
    if not ct.stopper:
        return contact.ContactBlocks.none()
    damping = "c" in scene.free or (ct.c is not None and ct.c > 0) or (ct.chi is not None and ct.chi < 1)
    return contact.ContactBlocks(stopper=True, switch=True, damping=damping,
                                 adhesion_cut=ct.adhesion_cut)


def parameter_values(scene: Scene) -> dict[sp.Symbol, float]:
    """Numeric value of every model parameter for this scene (c from chi where chi is given)."""
    values = dict(zip(s.GEOMETRY, scene.geometry.values(), strict=True))
    ct = scene.contact
    c = ct.c
    if c is None and ct.chi is not None:
        c = restitution.report(scene.geometry, ct.k, chi=ct.chi).c
    values.update({s.k: ct.k, s.c: c if c is not None else 0.0, s.r: ct.r})
    return values


def free_symbols_of(scene: Scene) -> tuple[sp.Symbol, ...]:
    """Free parameters in the scene's order."""
    return tuple(s.BY_NAME[name] for name in scene.free)


def baked_substitution(scene: Scene) -> dict[sp.Symbol, sp.Float]:
    free = set(free_symbols_of(scene))
    return {sym: sp.Float(v, 17) for sym, v in parameter_values(scene).items() if sym not in free}


def _outputs(scene: Scene, blocks: contact.ContactBlocks) -> dict[Output, tuple[sp.Expr, str]]:
    T, V = energies.kinetic_energy(), energies.potential_energy()
    switch = contact.contact_switch(contact.ContactBlocks(stopper=blocks.stopper, switch=blocks.switch,
                                                          damping=False, adhesion_cut=False), atoms=True)
    elastic = switch * s.k * contact.DELTA**2 / 2 if blocks.stopper else sp.Integer(0)
    torque = contact.contact_switch(blocks, atoms=True) * contact.contact_torque(blocks, atoms=True)
    return {
        Output.ENERGY: (T + V + elastic, "total energy T + V + U(delta) k delta^2 / 2 [J]"),
        Output.ANGULAR_MOMENTUM: (energies.angular_momentum(), "angular momentum about the upper hinge [kg m^2/s]"),
        Output.CONTACT_TORQUE: (torque, "switched contact torque U U T_ct on the upper link [N m]"),
        Output.KNEE_ANGLE: (s.theta2 - s.theta1, "knee angle theta2 - theta1 [rad]"),
        Output.PENETRATION: (contact.DELTA, "stopper penetration theta2 - theta1 - phi_s [rad]"),
    }


def functions(scene: Scene) -> tuple[FunctionSpec, ...]:
    """The functions generated for a scene, with baked parameters substituted."""
    blocks = contact_blocks(scene)
    baked = baked_substitution(scene)
    eom = _eom()
    inputs = tuple(INPUT_NAMES[n] for n in scene.inputs)
    hip, knee = "hip" in scene.inputs, "knee" in scene.inputs
    forces = contact.contact_forces(blocks, atoms=True) + contact.input_forces(hip, knee)
    acc = eom.accelerations(forces)
    xdot = sp.Matrix([s.omega1, s.omega2, acc[0], acc[1]])
    res_mech = eom.mass_matrix * sp.Matrix(XDOT[2:]) + eom.bias - forces
    residual = sp.Matrix([XDOT[0] - s.omega1, XDOT[1] - s.omega2, res_mech[0], res_mech[1]])

    x = Argument("x", s.STATE, "state (theta1, theta2 [rad], omega1, omega2 [rad/s])")
    xd = Argument("xdot", XDOT, "state derivative, same order as x")
    u = (Argument("u", inputs, "joint torques (" + ", ".join(
        {"hip": "u1 hip [N m]", "knee": "u2 knee [N m]"}[n] for n in scene.inputs) + ")"),) if inputs else ()
    free = free_symbols_of(scene)
    p = (Argument("p", free, "free parameters (" + ", ".join(f.name for f in free) + ")"),) if free else ()

    both = frozenset({"casadi", "c"})
    specs = [
        FunctionSpec("ode", "explicit ODE xdot = f(x, u, p): M(q) a = Q - h solved by Cramer's rule",
                     (x, *u, *p), "xdot", xdot, "state derivative", both),
        FunctionSpec("dae_res", "implicit residual in mass-matrix form: (xdot[0:2] - v, M(q) xdot[2:4] + h - Q)",
                     (x, xd, *u, *p), "res", residual, "residual, zero on solutions", frozenset({"casadi"})),
    ]
    if scene.jacobian:
        gap_syms = sp.Matrix([sym for sym, _ in contact.gap_definitions()])
        gap_exprs = sp.Matrix([e for _, e in contact.gap_definitions()])
        # chain rule through the gap atoms: d/dx = partial/partial x + partial/partial gap * dgap/dx
        jac = xdot.jacobian(sp.Matrix(s.STATE)) + xdot.jacobian(gap_syms) * gap_exprs.jacobian(sp.Matrix(s.STATE))
        specs.append(FunctionSpec("ode_jac", "Jacobian d(xdot)/dx of the explicit ODE", (x, *u, *p), "jac",
                                  sp.Matrix(list(jac)), "4x4 Jacobian, row-major: jac[4*i + j] = d xdot_i / d x_j",
                                  both))
    table = _outputs(scene, blocks)
    for output in scene.outputs:
        expr, doc = table[output]
        specs.append(FunctionSpec(output.value, doc, (x, *p), output.value, sp.Matrix([expr]), doc, both))
    if blocks.stopper:
        # the restitution relation, for converting a target chi to c at run time (CasADi only)
        xi_arg = Argument("xi", (s.xi,), "damping ratio c / (2 sqrt(k I))")
        inertia = restitution.effective_inertia(eom)
        geo_free = tuple(f for f in free if f in s.GEOMETRY)
        specs += [
            FunctionSpec("effective_inertia", "effective knee inertia I = 1/(e^T M^-1 e) at the stopper (eq 20)",
                         (Argument("p", geo_free, "free geometry parameters"),) if geo_free else (),
                         "inertia", sp.Matrix([inertia]), "I [kg m^2]", frozenset({"casadi"})),
            FunctionSpec("restitution", "coefficient of restitution chi(xi), every damping branch (eq 17)",
                         (xi_arg,), "chi", sp.Matrix([restitution.restitution()]), "chi", frozenset({"casadi"})),
            FunctionSpec("contact_end", "omega0 * impact duration as a function of xi (eq 18)", (xi_arg,),
                         "tau_c", sp.Matrix([restitution.contact_end()]), "omega0 t_c", frozenset({"casadi"})),
        ]
    gaps = contact.gap_definitions()
    result = []
    for f in specs:
        prelude = tuple((sym, expr.subs(baked)) for sym, expr in gaps if f.out.has(sym))
        result.append(FunctionSpec(f.name, f.doc, f.args, f.out_name, f.out.subs(baked), f.out_doc,
                                   f.targets, prelude))
    return tuple(result)


def check_arguments(spec: FunctionSpec) -> None:
    """Every symbol of the output must be one of the declared arguments (PyDy's rule)."""
    declared = {sym for a in spec.args for sym in a.symbols} | {sym for sym, _ in spec.prelude}
    missing = sorted(str(x) for x in spec.out.free_symbols - declared)
    if missing:
        raise ValueError(f"function {spec.name}: symbols {missing} are neither arguments nor baked")
