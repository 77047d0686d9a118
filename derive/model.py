"""Assemble the symbolic functions a scene asks for, with baked parameters folded in.

Every function is a list of named, ordered arguments (x, xdot, u, p) and named outputs; this is the
spec the printers and templates render, so argument order is explicit and never taken from
``free_symbols``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import sympy as sp
from sympy.core.sorting import _nodes, default_sort_key, ordered

from . import contact, energies, restitution
from . import symbols as s
from .lagrange import EquationsOfMotion
from .scene import INPUT_NAMES, Output, Scene

NQ = len(s.Q)
NX = len(s.STATE)
XDOT = tuple(sp.Symbol(f"xdot{i}", real=True) for i in range(NX))
#: entry names and units of xdot and of the ODE's output (d/dt of the state)
XDOT_ENTRIES = tuple(f"d{x.name}/dt" for x in s.STATE)
XDOT_UNITS = tuple(s.UNITS[v.name] for v in s.V + s.A)


@dataclass(frozen=True)
class Argument:
    name: str  # C / CasADi argument name
    symbols: tuple[sp.Symbol, ...]
    doc: str
    entries: tuple[str, ...] = ()  # one name per entry (default: the symbols' names)
    units: tuple[str, ...] = ()  # one unit per entry (default: symbols.UNITS)

    def __post_init__(self) -> None:
        if not self.entries:
            object.__setattr__(self, "entries", tuple(x.name for x in self.symbols))
        if not self.units:
            object.__setattr__(self, "units", tuple(s.UNITS[x.name] for x in self.symbols))
        if not len(self.entries) == len(self.units) == len(self.symbols):
            raise ValueError(f"argument {self.name}: {len(self.symbols)} symbols, {len(self.entries)} "
                             f"entry names, {len(self.units)} units")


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
    out_entries: tuple[str, ...] = ()  # one name per output entry
    out_units: tuple[str, ...] = ()  # one unit per output entry

    def substituted(self) -> sp.Matrix:
        """The outputs with the prelude substituted back (for references and symbolic checks); computed once
        per spec (every C build asks which arguments it uses), a copy returned."""
        if "_substituted" not in self.__dict__:
            out = self.out
            for sym, expr in reversed(self.prelude):
                out = out.applyfunc(lambda e, sym=sym, expr=expr: _subs_one(e, sym, expr))
            object.__setattr__(self, "_substituted", out)
        return self.__dict__["_substituted"].copy()


def subs_present(expr: sp.Expr | sp.Matrix, mapping: dict) -> sp.Expr | sp.Matrix:
    """``expr.subs(mapping)`` for a mapping of symbols to values that contain none of its symbols, exactly,
    but faster: only the pairs whose symbol occurs in ``expr`` (a pair whose symbol is absent changes
    nothing, and ``subs`` keeps the remaining pairs in its own order), and on an expression of the node
    types in ``_PLAIN`` each pair replaced by ``_replace`` (memoised across calls) instead of ``_subs``."""
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(lambda e: subs_present(e, mapping))
    present = symbols_in(expr)
    used = {sym: v for sym, v in mapping.items() if sym in present}
    if not used:
        return expr
    if not _plain(expr):
        return expr.subs(used)
    for old in ordered(used, default=False, keys=(lambda x: -_nodes(x), default_sort_key)):  # subs's order
        expr = _replace(expr, old, sp.sympify(used[old]), _REPLACED.setdefault((old, used[old]), {}))
    return expr


def _subs_one(expr: sp.Expr, old: sp.Symbol, new: sp.Expr) -> sp.Expr:
    """``expr.subs(old, new)``, by ``_replace`` on a ``_PLAIN`` tree, unchanged where ``old`` does not occur."""
    if old not in symbols_in(expr):
        return expr
    if not _plain(expr):
        return expr.subs(old, new)
    return _replace(expr, old, new, _REPLACED.setdefault((old, new), {}))


#: node types whose ``_subs`` of a symbol by a value is the plain rebuild ``func(*args)`` from the arguments
#: with the symbol replaced (their ``_eval_subs`` returns None for a symbol, or, Pow with the symbol as its
#: base, new**exp; numbers and symbols are leaves)
_PLAIN = frozenset({sp.Add, sp.Mul, sp.Pow, sp.sin, sp.cos, sp.tan, sp.tanh, sp.exp})
#: (symbol, value) -> {node: node with the symbol replaced}, shared by every function of every scene
_REPLACED: dict[tuple, dict] = {}
#: node -> whether every node of its tree is of a ``_PLAIN`` type, a symbol or a number
_PLAIN_TREES: dict[sp.Basic, bool] = {}
#: node of a plain tree -> its free symbols
_SYMBOLS: dict[sp.Basic, frozenset] = {}


def symbols_in(expr: sp.Basic | sp.MatrixBase) -> frozenset:
    """``expr.free_symbols`` (of every entry of a matrix), each distinct subtree of a plain tree walked once
    (``free_symbols`` walks a shared subtree at every occurrence, and is asked of the same trees by every
    stage: ~0.05 s of a cold ``generate``)."""
    if isinstance(expr, sp.MatrixBase):
        return frozenset().union(*(symbols_in(e) for e in expr))
    if not _plain(expr):
        return frozenset(expr.free_symbols)
    return _symbols(expr)


def _symbols(node: sp.Basic) -> frozenset:
    done = _SYMBOLS.get(node)
    if done is None:
        if not node.args:
            done = frozenset((node,)) if isinstance(node, sp.Symbol) else frozenset()
        else:
            done = frozenset().union(*(_symbols(a) for a in node.args))
        _SYMBOLS[node] = done
    return done


def _plain(node: sp.Basic) -> bool:
    """Every node of the tree is of a ``_PLAIN`` type, a symbol or a number; each distinct subtree judged once
    (a preorder traversal visits a shared subtree at every occurrence: ~0.05 s of a cold ``generate``)."""
    done = _PLAIN_TREES.get(node)
    if done is None:
        done = _PLAIN_TREES[node] = (isinstance(node, (sp.Symbol, sp.Number)) if not node.args else
                                     type(node) in _PLAIN and all(_plain(a) for a in node.args))
    return done


def _replace(node: sp.Basic, old: sp.Symbol, new: sp.Basic, memo: dict) -> sp.Basic:
    """``node._subs(old, new)`` on a ``_PLAIN`` tree: the node rebuilt from its replaced arguments where any
    changed, each distinct subtree once (``_subs`` compares every argument's whole subtree with the old one
    to find out whether it changed: quadratic in the depth, ~0.5 s per scene)."""
    done = memo.get(node)
    if done is not None:
        return done
    if node == old:
        out = new
    elif not node.args:
        out = node
    else:
        args = [_replace(a, old, new, memo) for a in node.args]
        out = node.func(*args) if any(a is not b for a, b in zip(args, node.args)) else node
    memo[node] = out
    return out


def _eom() -> EquationsOfMotion:
    """The double pendulum, derived once per process (shared with the restitution report)."""
    return restitution._eom()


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
    damping = (bool({"c", "chi"} & set(scene.free)) or (ct.c is not None and ct.c > 0)
               or (ct.chi is not None and ct.chi < 1))
    return contact.ContactBlocks(stopper=True, switch=True, damping=damping,
                                 adhesion_cut=ct.adhesion_cut)


def contacts(scene: Scene) -> tuple[contact.Contact, ...]:
    """The scene's contacts, in order: the knee stopper when the scene has one, else none."""
    blocks = contact_blocks(scene)
    return (contact.Contact("knee", blocks, contact.penetration()),) if blocks.stopper else ()


#: the quantities emitted per contact: (function suffix, CONTACTS key)
CONTACT_FUNCTIONS = ("gap", "force", "torque", "elastic_energy", "direction")


#: the damping c = 2 xi(chi) sqrt(k I) computed inside the functions of a scene with chi free
C_OF_CHI = sp.Symbol("damping_c", nonnegative=True)
#: the stiffness argument of the emitted ``damping`` function (an argument even where k is baked)
K_ARG = sp.Symbol("k_arg", positive=True)


def parameter_symbol(name: str) -> sp.Symbol:
    """The symbol of a free parameter's name: a model parameter, or chi (a scene with chi free)."""
    return s.chi if name == "chi" else s.BY_NAME[name]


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
    return tuple(parameter_symbol(name) for name in scene.free)


def baked_values(scene: Scene) -> dict[sp.Symbol, float]:
    """The model parameters folded in as constants: every one not free, and never c when chi is free
    (c is then computed from chi inside the functions)."""
    free = set(free_symbols_of(scene))
    return {sym: v for sym, v in parameter_values(scene).items()
            if sym not in free and not (sym is s.c and s.chi in free)}


def baked_substitution(scene: Scene) -> dict[sp.Symbol, sp.Float]:
    return {sym: sp.Float(v, 17) for sym, v in baked_values(scene).items()}


@cache
def _damping_ratio_steps() -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """xi(chi) as Newton steps, built once per process (~0.3 s; a scene with chi free needs them twice)."""
    return restitution.damping_ratio_steps(s.chi)


def damping_from_chi(inertia: sp.Expr) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """Definitions ending in ``C_OF_CHI`` = 2 xi(chi) sqrt(k I) (eq 19 with xi from the inverse of eq 17)."""
    steps = _damping_ratio_steps()
    return (*steps, (C_OF_CHI, 2 * steps[-1][0] * sp.sqrt(s.k * inertia)))


#: per output: (entry name, unit)
_OUTPUT_UNITS = {
    Output.ENERGY: ("energy", "J"),
    Output.ANGULAR_MOMENTUM: ("H", "kg m^2/s"),
    Output.CONTACT_TORQUE: ("torque", "N m"),
    Output.KNEE_ANGLE: ("knee_angle", "rad"),
    Output.PENETRATION: ("delta", "rad"),
}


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


_JAC_UNITS = {("rad/s", "rad"): "1/s", ("rad/s", "rad/s"): "1", ("rad/s^2", "rad"): "1/s^2",
              ("rad/s^2", "rad/s"): "1/s"}


def _contact_specs(ct: contact.Contact, x: Argument, xd: Argument, p: tuple[Argument, ...],
                   both: frozenset[str]) -> list[FunctionSpec]:
    """The five functions of one contact (see CONTACT_FUNCTIONS), named <contact>_<quantity>."""
    n = ct.name
    e = ct.direction()
    return [
        FunctionSpec(f"{n}_gap", f"{n}: gap delta (> 0: the stopper is compressed) and its rate d(delta)/dt",
                     (x, *p), "gap", sp.Matrix(ct.atoms), "(delta [rad], d(delta)/dt [rad/s])", both,
                     out_entries=("delta", "delta_rate"), out_units=("rad", "rad/s")),
        FunctionSpec(f"{n}_force", f"{n}: contact law T = k delta + c d(delta)/dt without switches (eq 12) "
                     "and its rate dT/dt = dT/dx . xdot", (x, xd, *p), "force",
                     sp.Matrix([ct.law_torque(), ct.law_torque_rate()]), "(T [N m], dT/dt [N m/s])", both,
                     out_entries=("T", "T_rate"), out_units=("N m", "N m/s")),
        FunctionSpec(f"{n}_torque", f"{n}: switched torque U(delta) U(T) T that enters the dynamics "
                     "(eqs 9, 12, 14); Q_c = -torque * e", (x, *p), "torque", sp.Matrix([ct.torque()]),
                     "torque [N m]", both, out_entries=("torque",), out_units=("N m",)),
        FunctionSpec(f"{n}_elastic_energy", f"{n}: stored elastic energy U(delta) k delta^2 / 2",
                     (x, *p), "energy", sp.Matrix([ct.elastic_energy()]), "elastic energy [J]", both,
                     out_entries=("energy",), out_units=("J",)),
        FunctionSpec(f"{n}_direction", f"{n}: impact direction e = d(delta)/dq", (x, *p), "e", e,
                     "e = d(delta)/dq [1], one entry per coordinate", both,
                     out_entries=tuple(f"d(delta)/d{q.name}" for q in s.Q), out_units=("1",) * NQ),
    ]


def functions(scene: Scene) -> tuple[FunctionSpec, ...]:
    """The functions generated for a scene, with baked parameters substituted."""
    blocks = contact_blocks(scene)
    cts = contacts(scene)
    baked = baked_substitution(scene)
    eom = _eom()
    inputs = tuple(INPUT_NAMES[n] for n in scene.inputs)
    hip, knee = "hip" in scene.inputs, "knee" in scene.inputs
    applied = contact.input_forces(hip, knee)
    forces = sum((ct.force() for ct in cts), sp.zeros(NQ, 1)) + applied
    acc = eom.accelerations(forces)
    xdot = sp.Matrix([*s.V, *acc])
    res_mech = eom.mass_matrix * sp.Matrix(XDOT[NQ:]) + eom.bias - forces
    residual = sp.Matrix([*(XDOT[i] - s.V[i] for i in range(NQ)), *res_mech])

    x = Argument("x", s.STATE, "state (theta1, theta2 [rad], omega1, omega2 [rad/s])")
    xd = Argument("xdot", XDOT, "state derivative, same order as x", XDOT_ENTRIES, XDOT_UNITS)
    u = (Argument("u", inputs, "joint torques (" + ", ".join(
        {"hip": "u1 hip [N m]", "knee": "u2 knee [N m]"}[n] for n in scene.inputs) + ")",
        tuple(scene.inputs)),) if inputs else ()
    free = free_symbols_of(scene)
    p = (Argument("p", free, "free parameters (" + ", ".join(f.name for f in free) + ")",
                  units=tuple("1" if f is s.chi else s.UNITS[f.name] for f in free)),) if free else ()

    both = frozenset({"casadi", "c"})
    torques = tuple(f"Q{i + 1}" for i in range(NQ))
    specs = [
        FunctionSpec("ode", "explicit ODE xdot = f(x, u, p): M(q) a = Q - h solved by Cramer's rule",
                     (x, *u, *p), "xdot", xdot, "state derivative", both,
                     out_entries=XDOT_ENTRIES, out_units=XDOT_UNITS),
        FunctionSpec("dae_res", "implicit residual in mass-matrix form: (xdot[0:2] - v, M(q) xdot[2:4] + h - Q)",
                     (x, xd, *u, *p), "res", residual, "residual, zero on solutions", frozenset({"casadi"}),
                     out_entries=tuple(f"kinematics{i + 1}" for i in range(NQ)) + torques,
                     out_units=XDOT_UNITS[:NQ] + ("N m",) * NQ),
    ]
    if scene.jacobian:
        gap_syms = sp.Matrix([sym for sym, _ in contact.gap_definitions()])
        gap_exprs = sp.Matrix([e for _, e in contact.gap_definitions()])
        # chain rule through the gap atoms: d/dx = partial/partial x + partial/partial gap * dgap/dx
        jac = xdot.jacobian(sp.Matrix(s.STATE)) + xdot.jacobian(gap_syms) * gap_exprs.jacobian(sp.Matrix(s.STATE))
        specs.append(FunctionSpec("ode_jac", "Jacobian d(xdot)/dx of the explicit ODE", (x, *u, *p), "jac",
                                  sp.Matrix(list(jac)), "4x4 Jacobian, row-major: jac[4*i + j] = d xdot_i / d x_j",
                                  both,
                                  out_entries=tuple(f"d({o})/d{i.name}" for o in XDOT_ENTRIES for i in s.STATE),
                                  out_units=tuple(_JAC_UNITS[(o, s.UNITS[i.name])] for o in XDOT_UNITS
                                                  for i in s.STATE)))
    table = _outputs(scene, blocks)
    inertia = restitution.effective_inertia() if blocks.stopper else None
    for output in scene.outputs:
        expr, doc = table[output]
        entry, unit = _OUTPUT_UNITS[output]
        specs.append(FunctionSpec(output.value, doc, (x, *p), output.value, sp.Matrix([expr]), doc, both,
                                  out_entries=(entry,), out_units=(unit,)))
    if blocks.stopper:
        # the restitution relation, for converting a target chi to c at run time (CasADi only)
        xi_arg = Argument("xi", (s.xi,), "damping ratio c / (2 sqrt(k I))")
        geo_free = tuple(f for f in free if f in s.GEOMETRY)
        specs += [
            FunctionSpec("effective_inertia", "effective knee inertia I = 1/(e^T M^-1 e) at the stopper (eq 20)",
                         (Argument("p", geo_free, "free geometry parameters"),) if geo_free else (),
                         "inertia", sp.Matrix([inertia]), "I [kg m^2]", frozenset({"casadi"}),
                         out_entries=("I",), out_units=("kg m^2",)),
            FunctionSpec("restitution", "coefficient of restitution chi(xi), every damping branch (eq 17)",
                         (xi_arg,), "chi", sp.Matrix([restitution.restitution()]), "chi", frozenset({"casadi"}),
                         out_entries=("chi",), out_units=("1",)),
            FunctionSpec("contact_end", "omega0 * impact duration as a function of xi (eq 18)", (xi_arg,),
                         "tau_c", sp.Matrix([restitution.contact_end()]), "omega0 t_c", frozenset({"casadi"}),
                         out_entries=("tau_c",), out_units=("1",)),
        ]
    # added after everything that existed before, so that existing files change only by additions
    specs += [
        FunctionSpec("mass_matrix", "mass matrix M(q) of M(q) a = forcing + sum of contact forces (eqs 5-6)",
                     (x, *p), "M", sp.Matrix(list(eom.mass_matrix)),
                     f"{NQ}x{NQ} mass matrix, row-major: M[{NQ}*i + j]", both,
                     out_entries=tuple(f"M{i + 1}{j + 1}" for i in range(NQ) for j in range(NQ)),
                     out_units=("kg m^2",) * (NQ * NQ)),
        FunctionSpec("forcing", "forcing f = Q_u - h(q, v): everything but the contacts, so that "
                     "M(q) a = f + sum over contacts of Q_c", (x, *u, *p), "f", applied - eom.bias,
                     "generalised force on each coordinate [N m]", both,
                     out_entries=torques, out_units=("N m",) * NQ),
    ]
    if Output.ENERGY in scene.outputs:
        # T + V alone: the rigid mode's energy. Subtracting the elastic term from ``energy`` instead would
        # cancel catastrophically when the switch is soft (k delta^2 / 2 ~ 1e10 J at r = 10, k = 1e12)
        specs.append(FunctionSpec("mechanical_energy", "mechanical energy T + V, without any contact's elastic "
                                  "energy (eqs 1-2) [J]", (x, *p), "energy",
                                  sp.Matrix([energies.kinetic_energy() + energies.potential_energy()]),
                                  "T + V [J]", both, out_entries=("energy",), out_units=("J",)))
    for ct in cts:
        specs += _contact_specs(ct, x, xd, p, both)
    if blocks.stopper:
        specs += _restitution_specs(inertia, free)
    gaps = dict(contact.gap_definitions())
    for ct in cts:
        gaps.update(ct.definitions())
        gaps.update(ct.rate_definitions(XDOT))
    substitution, chain = dict(baked), ()
    if s.chi in free:
        substitution[s.c] = C_OF_CHI
        chain = tuple((sym, subs_present(expr, baked)) for sym, expr in damping_from_chi(inertia))
    result = []
    for f in specs:
        out = subs_present(f.out, substitution)
        prelude = tuple((sym, subs_present(expr, baked)) for sym, expr in f.prelude)
        prelude += chain if out.has(C_OF_CHI) else ()
        prelude += tuple((sym, subs_present(expr, baked)) for sym, expr in gaps.items() if f.out.has(sym))
        result.append(replace(f, out=out, prelude=prelude))
    return tuple(result)


def _restitution_specs(inertia: sp.Expr, free: tuple[sp.Symbol, ...]) -> list[FunctionSpec]:
    """The inverse restitution relation as functions (CasADi only: the branches are if_else), so that chi
    can be a decision variable of an NLP: damping_ratio(chi) and damping(chi, k[, p])."""
    chi = Argument("chi", (s.chi,), "coefficient of restitution, 0 < chi <= 1", units=("1",))
    k = Argument("k", (K_ARG,), "stopper stiffness [N m/rad]", entries=("k",), units=("N m/rad",))
    geo_free = tuple(f for f in free if f in s.GEOMETRY)
    geo = (Argument("p", geo_free, "free geometry parameters"),) if geo_free else ()
    steps = _damping_ratio_steps()
    xi = steps[-1][0]
    casadi = frozenset({"casadi"})
    return [
        FunctionSpec("damping_ratio", "damping ratio xi(chi), the inverse of eq 17 by Newton steps on the "
                     "emitted chi(xi); differentiable in chi", (chi,), "xi", sp.Matrix([xi]), "xi", casadi,
                     prelude=steps, out_entries=("xi",), out_units=("1",)),
        FunctionSpec("damping", "damping c = 2 xi(chi) sqrt(k I) giving restitution chi at stiffness k "
                     "(eqs 17, 19, 20); differentiable in chi, k and the free geometry", (chi, k, *geo), "c",
                     sp.Matrix([2 * xi * sp.sqrt(K_ARG * inertia)]), "c [N m s/rad]", casadi,
                     prelude=steps, out_entries=("c",), out_units=("N m s/rad",)),
    ]


def check_arguments(spec: FunctionSpec) -> None:
    """Every symbol of the output must be one of the declared arguments (PyDy's rule)."""
    declared = {sym for a in spec.args for sym in a.symbols}
    for sym, expr in spec.prelude:   # a definition may use the arguments and the definitions before it
        missing = sorted(str(x) for x in symbols_in(expr) - declared)
        if missing:
            raise ValueError(f"function {spec.name}: {sym} uses {missing}, neither arguments nor defined before")
        declared.add(sym)
    missing = sorted(str(x) for x in symbols_in(spec.out) - declared)
    if missing:
        raise ValueError(f"function {spec.name}: symbols {missing} are neither arguments nor baked")
