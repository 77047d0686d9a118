"""Assemble the symbolic functions a scene asks for, with baked parameters folded in, for any chain.

Every function is a list of named, ordered arguments (x, xdot, u, p) and named outputs; this is the
spec the printers and templates render, so argument order is explicit and never taken from
``free_symbols``. The pieces:

- the chain's M(q) and h(q, v) from the general Lagrangian (``lagrange.chain``), one ``contact.Contact`` per
  stopper, the joint torques of the scene's inputs;
- M a = f + sum_j Q_j solved by an LDL^T factor written out (``linsolve.LDL``), never a closed-form inverse;
- a contact with a damping ratio (a chain's stopper given chi) has c_j = 2 xi_j sqrt(k_j I_j(q)) with
  I_j(q) = 1 / (e_j^T M(q)^-1 e_j) from the same factor, and its rate dI_j/dt = I_j^2 sum_k w^T (dM/dq_k) w v_k
  (w = M^-1 e_j: d(e^T M^-1 e) = -w^T dM w);
- the Jacobian of the ODE as M^-1 (dF/dx - (dM/dx) a) with the same factor (F the total force), so that its
  cost grows like that of the ODE, not like the derivative of a nested expression.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import sympy as sp

from . import contact, energies, geometry, lagrange, restitution
from . import scene as scene_module
from . import symbols as s
from .lagrange import EquationsOfMotion
from .linsolve import LDL
from .scene import INPUT_NAMES, Output, Scene, Stopper
from .trees import _PLAIN, _plain, subs_one, subs_present, symbols_in  # noqa: F401  (re-exported)


def xdot_symbols(nx: int) -> tuple[sp.Symbol, ...]:
    return tuple(sp.Symbol(f"xdot{i}", real=True) for i in range(nx))


@dataclass(frozen=True)
class Argument:
    name: str  # C / CasADi argument name
    symbols: tuple[sp.Symbol, ...]
    doc: str
    entries: tuple[str, ...] = ()  # one name per entry (default: the symbols' names)
    units: tuple[str, ...] = ()  # one unit per entry (default: symbols.unit_of)

    def __post_init__(self) -> None:
        if not self.entries:
            object.__setattr__(self, "entries", tuple(x.name for x in self.symbols))
        if not self.units:
            object.__setattr__(self, "units", tuple(s.unit_of(x.name) for x in self.symbols))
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
    #: the prelude's definitions from this index on are evaluated together with the outputs (one common-
    #: subexpression elimination over both: the effective inertias and accelerations share the factor of M with
    #: the outputs); those before it are printed as they are, in order (the gap atoms, the Newton steps)
    shared_from: int | None = None

    @property
    def verbatim(self) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        return self.prelude[:self.shared_from] if self.shared_from is not None else self.prelude

    @property
    def shared(self) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        return self.prelude[self.shared_from:] if self.shared_from is not None else ()

    def used(self) -> frozenset:
        """The argument symbols the outputs depend on, through the prelude's definitions (without substituting
        them back, which on a chain's nested factor of M costs SymPy's constructors seconds)."""
        needed = set(symbols_in(self.out))
        for sym, expr in reversed(self.prelude):
            if sym in needed:
                needed.discard(sym)
                needed |= symbols_in(expr)
        return frozenset(needed)

    def substituted(self) -> sp.Matrix:
        """The outputs with the prelude substituted back (for references and symbolic checks); computed once
        per spec (every C build asks which arguments it uses), a copy returned."""
        if "_substituted" not in self.__dict__:
            out = self.out
            for sym, expr in reversed(self.prelude):
                out = out.applyfunc(lambda e, sym=sym, expr=expr: subs_one(e, sym, expr))
            object.__setattr__(self, "_substituted", out)
        return self.__dict__["_substituted"].copy()


@cache
def chain_eom(n: int) -> EquationsOfMotion:
    """The n-link chain, derived once per process (for n = 2 shared with the restitution report)."""
    if n == 2:
        return restitution._eom()
    return lagrange.chain(s.chain_symbols(n))


# -- the scene's parameters ------------------------------------------------------------------------------------

#: the damping c = 2 xi(chi) sqrt(k I) computed inside the functions of a scene with chi free
C_OF_CHI = sp.Symbol("damping_c", nonnegative=True)
#: the stiffness argument of the emitted ``damping`` function (an argument even where k is baked)
K_ARG = sp.Symbol("k_arg", positive=True)


def contact_blocks(scene: Scene, stopper: Stopper | None = None) -> contact.ContactBlocks:
    """Only the blocks a stopper needs (default: the scene's first): no stopper -> none; its damping baked at
    0 (c = 0 or chi = 1) -> no damping.

    The adhesion cut stays even without damping: the smooth switch leaks U(delta) k delta < 0 across
    an open gap (delta < 0), an adhesive spring of stiffness ~k/2 within ~1/r of the stopper. Without
    the cut the paper's initial condition (on the stopper, at rest) is glued there: with k = 1e12 and
    r = 1e10 the leak holds up to ~0.1 k/r = 10 N m against a gravity torque of ~0.01 N m, and the
    integrators stall resolving a 1e8 rad/s oscillation (measured: CV_TOO_MUCH_WORK at t = 4.8e-3 s).
    """
    if stopper is None:
        if not scene.stoppers:
            return contact.ContactBlocks.none()
        stopper = scene.stoppers[0]
    free = set(scene.free)
    damping = (bool({stopper.parameter("c"), stopper.parameter("chi")} & free)
               or (stopper.c is not None and stopper.c > 0) or (stopper.chi is not None and stopper.chi < 1))
    return contact.ContactBlocks(stopper=True, switch=True, damping=damping, adhesion_cut=stopper.adhesion_cut)


def stopper_symbols(stopper: Stopper) -> s.StopperSymbols:
    return s.stopper_symbols(None if stopper.bare else stopper.name)


def parameter_table(scene: Scene) -> dict[str, sp.Symbol]:
    """Every model parameter of the scene by name, in argument order: the chain's geometry (m_i, l_i, d_i, J_i,
    g), then per stopper its angle, k, c or xi, r (the two-link format: m1 .. J2, g, phi_s, k, c, r)."""
    if scene.legacy:
        return {sym.name: sym for sym in s.PARAMETERS}
    cs = s.chain_symbols(scene.n)
    table = {sym.name: sym for sym in cs.geometry}
    for sp_ in scene.stoppers:
        ss = stopper_symbols(sp_)
        damping = ss.xi if sp_.damping == "xi" else ss.c
        for sym in (ss.angle, ss.k, damping, ss.r):
            table[sym.name] = sym
    return table


def parameter_symbol(name: str, scene: Scene | None = None) -> sp.Symbol:
    """The symbol of a free parameter's name: a model parameter, chi (a two-link scene with chi free), or a
    chain stopper's ``<name>.chi``, whose argument is its damping ratio ``<name>.xi``."""
    if scene is None or scene.legacy:
        return s.chi if name == "chi" else s.BY_NAME[name]
    if name.endswith(".chi"):
        name = name[:-4] + ".xi"
    return parameter_table(scene)[name]


def parameter_values(scene: Scene) -> dict[sp.Symbol, float]:
    """Numeric value of every model parameter for this scene (c from chi where a two-link scene gives chi; a
    chain stopper's xi from its chi, eq 17 inverted)."""
    if scene.legacy:
        values = dict(zip(s.GEOMETRY, scene.geometry.values(), strict=True))
        ct = scene.contact
        c = ct.c
        if c is None and ct.chi is not None:
            c = restitution.report(scene.geometry, ct.k, chi=ct.chi).c
        values.update({s.k: ct.k, s.c: c if c is not None else 0.0, s.r: ct.r})
        return values
    cs = s.chain_symbols(scene.n)
    values = dict(zip(cs.geometry, scene.chain.values(), strict=True))
    for sp_ in scene.stoppers:
        ss = stopper_symbols(sp_)
        values[ss.angle], values[ss.k], values[ss.r] = sp_.angle, sp_.k, sp_.r
        if sp_.damping == "xi":
            values[ss.xi] = restitution.xi_for_chi(sp_.chi) if sp_.chi is not None else 0.0
        else:
            values[ss.c] = sp_.c if sp_.c is not None else 0.0
    return values


def free_symbols_of(scene: Scene) -> tuple[sp.Symbol, ...]:
    """Free parameters in the scene's order."""
    return tuple(parameter_symbol(name, scene) for name in scene.free)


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


# -- the scene's mechanics -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SceneModel:
    """What every function of a scene is built from: the chain's symbols and equations of motion, its
    contacts, the joint torques of its inputs, the factor of M and the definitions of the atoms."""

    cs: s.ChainSymbols
    eom: EquationsOfMotion
    contacts: tuple[contact.Contact, ...]
    inputs: tuple[sp.Symbol, ...]
    applied: sp.Matrix
    ldl: LDL
    #: (atom, expression): each contact's inertia and its rate (contacts with a damping ratio), in order
    inertia: tuple[tuple[sp.Symbol, sp.Expr], ...]
    #: dM/dq_k for each coordinate (differentiated once: the inertia rates and the ODE's Jacobian use them)
    mass_rates: tuple[sp.Matrix, ...]

    @property
    def nq(self) -> int:
        return self.cs.n

    @property
    def nx(self) -> int:
        return 2 * self.cs.n


def _contact_of(scene: Scene, sp_: Stopper, cs: s.ChainSymbols, baked: dict) -> contact.Contact:
    """The stopper's Contact with its baked parameters as numbers (and, for a two-link scene with chi free, c as
    the symbol C_OF_CHI computed from chi inside the functions)."""
    ss = stopper_symbols(sp_)
    values = s.StopperSymbols(*(baked.get(sym, sym) for sym in (ss.angle, ss.k, ss.c, ss.xi, ss.r)))
    atoms, rate_atoms = contact.contact_atoms(None if sp_.bare else sp_.name)
    gap = contact.joint_gap(cs.q, sp_.joint, sp_.side, values.angle)
    inertia = (sp.Symbol(f"{sp_.name}_I", positive=True), sp.Symbol(f"{sp_.name}_I_rate", real=True)) \
        if sp_.damping == "xi" else (None, None)
    return contact.Contact(sp_.name, contact_blocks(scene, sp_), gap, cs.q, cs.v, values, sp_.damping, atoms=atoms,
                           rate_atoms=rate_atoms, inertia=inertia[0], inertia_rate=inertia[1])


def inertia_rate(ldl: LDL, mass_rates: tuple[sp.Matrix, ...], e: sp.Matrix, v: tuple, inertia: sp.Expr) -> sp.Expr:
    """dI/dt for I = 1/(e^T M^-1 e) along dq/dt = v: I^2 sum_k (w^T dM/dq_k w) v_k, w = M^-1 e (``mass_rates``:
    dM/dq_k)."""
    w = ldl.solve(e)
    terms = [(w.T * dM * w)[0, 0] * vk for dM, vk in zip(mass_rates, v, strict=True) if not dM.is_zero_matrix]
    return inertia**2 * sp.Add(*terms)


@cache
def _scene_model(scene: Scene) -> SceneModel:
    """Built with the baked parameters folded in from the start: the factor of M and everything derived from it
    are then expressions in numbers, the state and the free parameters (substituting into them afterwards
    rebuilt every node: seconds for three links)."""
    cs = s.chain_symbols(scene.n)
    general = chain_eom(scene.n)
    baked = baked_substitution(scene)
    if s.chi in free_symbols_of(scene):
        baked[s.c] = C_OF_CHI
    eom = replace(general, mass_matrix=subs_present(general.mass_matrix, baked), bias=subs_present(general.bias, baked))
    contacts = tuple(_contact_of(scene, sp_, cs, baked) for sp_ in scene.stoppers)
    if scene.legacy:
        inputs = tuple(INPUT_NAMES[n] for n in scene.inputs)
    else:
        inputs = tuple(cs.u[j] for j in scene.input_joints)
    applied = contact.joint_torques(cs.q, dict(zip(scene.input_joints, inputs, strict=True)))
    ldl = LDL(eom.mass_matrix)
    mass_rates = tuple(eom.mass_matrix.diff(q) for q in cs.q)
    atoms = []
    for ct in contacts:
        if ct.damping == "xi":
            e = ct.direction()
            # dI/dt along the xdot argument (the law's rate is dT/dx . xdot, as the gap atoms' rates are)
            atoms += [(ct.inertia, 1 / ldl.inverse_quadratic(e)),
                      (ct.inertia_rate, inertia_rate(ldl, mass_rates, e, xdot_symbols(2 * cs.n)[:cs.n], ct.inertia))]
    return SceneModel(cs, eom, contacts, inputs, applied, ldl, tuple(atoms), mass_rates)


def scene_model(scene: Scene) -> SceneModel:
    """The scene's mechanics, built once per scene and process."""
    return _scene_model(scene)


def contacts(scene: Scene) -> tuple[contact.Contact, ...]:
    """The scene's contacts, in stopper order (the two-link format: the knee when it has a stopper)."""
    return scene_model(scene).contacts


#: the quantities emitted per contact: (function suffix, CONTACTS key)
CONTACT_FUNCTIONS = scene_module.CONTACT_SUFFIXES


def _state_argument(sm: SceneModel) -> Argument:
    n = sm.nq
    angles = "theta1, theta2 [rad]" if n == 2 else f"theta1 .. theta{n} [rad]"
    rates = "omega1, omega2 [rad/s]" if n == 2 else f"omega1 .. omega{n} [rad/s]"
    return Argument("x", sm.cs.state, f"state ({angles}, {rates})")


def _xdot_argument(sm: SceneModel) -> Argument:
    entries = tuple(f"d{x.name}/dt" for x in sm.cs.state)
    units = tuple(s.unit_of(v.name) for v in sm.cs.v + sm.cs.a)
    return Argument("xdot", xdot_symbols(sm.nx), "state derivative, same order as x", entries, units)


def _parameter_argument(scene: Scene) -> tuple[Argument, ...]:
    free = free_symbols_of(scene)
    if not free:
        return ()
    names = ", ".join(f.name for f in free)
    units = tuple("1" if f is s.chi else s.unit_of(f.name) for f in free)
    return (Argument("p", free, f"free parameters ({names})", units=units),)


def _input_argument(scene: Scene, sm: SceneModel) -> tuple[Argument, ...]:
    if not sm.inputs:
        return ()
    if scene.legacy:
        doc = ", ".join({"hip": "u1 hip [N m]", "knee": "u2 knee [N m]"}[n] for n in scene.inputs)
    else:
        doc = ", ".join(f"{sym.name} at the {n} joint [N m]" for sym, n in zip(sm.inputs, scene.inputs))
    return (Argument("u", sm.inputs, f"joint torques ({doc})", tuple(scene.inputs)),)


def _jacobian(sm: SceneModel, total: sp.Matrix, acc: sp.Matrix) -> sp.Matrix:
    """d(xdot)/dx, row-major, with xdot = (v, a) and M a = F(x, gap atoms, inertia atoms):
    da/dx_k = M^-1 (dF/dx_k - (dM/dx_k) a), dF/dx_k through the gap atoms (linear in x) and the inertia atoms
    (dI/dq_k = I^2 w^T dM/dq_k w)."""
    cs, ldl = sm.cs, sm.ldl
    n = sm.nq
    state = cs.state
    zero = sp.zeros(n, n)
    mass_rates = sm.mass_rates + (zero,) * n           # M depends on q only
    links = []   # (atom, d atom / d x as a row)
    for ct in sm.contacts:
        for atom, expr in ct.definitions():
            links.append((atom, [sp.diff(expr, x) for x in state]))
        if ct.damping == "xi":
            w = ldl.solve(ct.direction())
            inertia = ct.inertia
            links.append((inertia, [inertia**2 * (w.T * dM * w)[0, 0] if not dM.is_zero_matrix else sp.Integer(0)
                                    for dM in mass_rates]))
    by_atom = {atom: total.diff(atom) for atom, row in links if any(v != 0 for v in row)}
    a_atoms = sp.Matrix(cs.a)
    columns = []
    for k, x in enumerate(state):
        dF = total.diff(x)
        for atom, row in links:
            if row[k] != 0:
                dF += by_atom[atom] * row[k]
        dM = mass_rates[k]
        rhs = dF - dM * a_atoms if not dM.is_zero_matrix else dF
        columns.append(ldl.solve(rhs))
    jac = sp.zeros(2 * n, 2 * n)
    for i in range(n):
        jac[i, n + i] = sp.Integer(1)
    for k in range(2 * n):
        for i in range(n):
            jac[n + i, k] = columns[k][i]
    return jac


def _unit_pair(out_unit: str, in_unit: str) -> str:
    table = {("rad/s", "rad"): "1/s", ("rad/s", "rad/s"): "1", ("rad/s^2", "rad"): "1/s^2", ("rad/s^2", "rad/s"): "1/s"}
    return table[(out_unit, in_unit)]


def _outputs(scene: Scene, sm: SceneModel) -> dict[Output, tuple[sp.Matrix, str, tuple[str, ...], str]]:
    """Per output: (expression column, doc, entry names, unit)."""
    cs = sm.cs
    T, V = energies.kinetic_energy(cs), energies.potential_energy(cs)
    elastic = sp.Add(*(ct.elastic_energy() for ct in sm.contacts))
    cts = sm.contacts
    one = len(cts) == 1 and scene.legacy
    names = tuple(ct.name for ct in cts)
    joint = [cs.q[0]] + [cs.q[i] - cs.q[i - 1] for i in range(1, cs.n)]
    hip = "the upper hinge" if scene.legacy else "the hip"
    table = {
        Output.ENERGY: (sp.Matrix([T + V + elastic]), "total energy T + V + sum of U(delta) k delta^2 / 2 [J]",
                        ("energy",), "J"),
        Output.ANGULAR_MOMENTUM: (sp.Matrix([energies.angular_momentum(cs)]),
                                  f"angular momentum about {hip} [kg m^2/s]", ("H",), "kg m^2/s"),
        Output.CONTACT_TORQUE: (sp.Matrix([ct.torque() for ct in cts]),
                                "switched contact torque U U T_ct on the upper link [N m]" if one else
                                "switched torque U(delta) U(T) T of each stopper [N m]",
                                ("torque",) if one else names, "N m"),
        Output.PENETRATION: (sp.Matrix([ct.atoms[0] for ct in cts]),
                             "stopper penetration theta2 - theta1 - phi_s [rad]" if one else
                             "each stopper's gap delta (> 0: compressed) [rad]", ("delta",) if one else names, "rad"),
        Output.JOINT_ANGLES: (sp.Matrix(joint), "joint angles: theta_1 (hip), theta_i - theta_(i-1) [rad]",
                              tuple(lk.name for lk in scene.chain.links), "rad"),
    }
    if scene.legacy:                            # the two-link format's knee (a chain has joint_angles)
        table[Output.KNEE_ANGLE] = (sp.Matrix([cs.q[1] - cs.q[0]]), "knee angle theta2 - theta1 [rad]",
                                    ("knee_angle",), "rad")
    return table


def gravity_load(cs: s.ChainSymbols, joint: int) -> sp.Expr:
    """The largest gravity torque about a joint [N m]: g times the first moment of the links beyond it, with the
    links aligned, g sum_{k >= j} m_k (l_j + ... + l_(k-1) + d_k) (for the paper's knee m2 g d2): the static load
    a stopper there carries at most, against which the contact's traps are judged (the switch's leak)."""
    return cs.g * geometry.first_moment(cs.mass, cs.length, cs.com, joint)


def _contact_specs(ct: contact.Contact, sm: SceneModel, x: Argument, xd: Argument, p: tuple[Argument, ...],
                   both: frozenset[str], joint: int) -> list[FunctionSpec]:
    """The functions of one contact (see CONTACT_FUNCTIONS), named <contact>_<quantity>."""
    n = ct.name
    e = ct.direction()
    inertia = 1 / sm.ldl.inverse_quadratic(e)
    return [
        FunctionSpec(f"{n}_gap", f"{n}: gap delta (> 0: the stopper is compressed) and its rate d(delta)/dt",
                     (x, *p), "gap", sp.Matrix(ct.atoms), "(delta [rad], d(delta)/dt [rad/s])", both,
                     out_entries=("delta", "delta_rate"), out_units=("rad", "rad/s")),
        FunctionSpec(f"{n}_force", f"{n}: contact law T = k delta + c d(delta)/dt without switches (eq 12) "
                     "and its rate dT/dt = dT/dx . xdot", (x, xd, *p), "force",
                     sp.Matrix([ct.law_torque(), ct.law_torque_rate()]),
                     "(T [N m], dT/dt [N m/s])", both, out_entries=("T", "T_rate"), out_units=("N m", "N m/s")),
        FunctionSpec(f"{n}_torque", f"{n}: switched torque U(delta) U(T) T that enters the dynamics "
                     "(eqs 9, 12, 14); Q_c = -torque * e", (x, *p), "torque",
                     sp.Matrix([ct.torque()]), "torque [N m]", both,
                     out_entries=("torque",), out_units=("N m",)),
        FunctionSpec(f"{n}_elastic_energy", f"{n}: stored elastic energy U(delta) k delta^2 / 2",
                     (x, *p), "energy", sp.Matrix([ct.elastic_energy()]), "elastic energy [J]", both,
                     out_entries=("energy",), out_units=("J",)),
        FunctionSpec(f"{n}_direction", f"{n}: impact direction e = d(delta)/dq", (x, *p), "e", e,
                     "e = d(delta)/dq [1], one entry per coordinate", both,
                     out_entries=tuple(f"d(delta)/d{q.name}" for q in sm.cs.q), out_units=("1",) * sm.nq),
        FunctionSpec(f"{n}_inertia", f"{n}: effective inertia I = 1/(e^T M(q)^-1 e) at the configuration x (eq 20 "
                     "per impact; for the paper's knee constant on the stopper)", (x, *p), "inertia",
                     sp.Matrix([inertia]), "I [kg m^2]", both, out_entries=("I",), out_units=("kg m^2",)),
        FunctionSpec(f"{n}_load", f"{n}: the largest gravity torque about its joint, g times the first moment of the "
                     "links beyond it (aligned)", (x, *p), "load", sp.Matrix([gravity_load(sm.cs, joint)]),
                     "load [N m]", both, out_entries=("load",), out_units=("N m",)),
    ]


def functions(scene: Scene) -> tuple[FunctionSpec, ...]:
    """The functions generated for a scene, with baked parameters substituted."""
    sm = scene_model(scene)
    cs, eom, cts = sm.cs, sm.eom, sm.contacts
    nq, nx = sm.nq, sm.nx
    baked = baked_substitution(scene)
    forces = sum((ct.force() for ct in cts), sp.zeros(nq, 1)) + sm.applied
    total = forces - eom.bias
    acc = sm.ldl.solve(total)
    xdot = sp.Matrix([*cs.v, *acc])
    xd_syms = xdot_symbols(nx)
    res_mech = eom.mass_matrix * sp.Matrix(xd_syms[nq:]) + eom.bias - forces
    residual = sp.Matrix([*(xd_syms[i] - cs.v[i] for i in range(nq)), *res_mech])

    x, xd = _state_argument(sm), _xdot_argument(sm)
    u = _input_argument(scene, sm)
    p = _parameter_argument(scene)
    free = free_symbols_of(scene)
    xdot_entries, xdot_units = xd.entries, xd.units

    both = frozenset({"casadi", "c"})
    torques = tuple(f"Q{i + 1}" for i in range(nq))
    specs = [
        FunctionSpec("ode", "explicit ODE xdot = f(x, u, p): M(q) a = Q - h solved by an LDL^T factor of M",
                     (x, *u, *p), "xdot", xdot, "state derivative", both,
                     out_entries=xdot_entries, out_units=xdot_units),
        FunctionSpec("dae_res", f"implicit residual in mass-matrix form: (xdot[0:{nq}] - v, M(q) xdot[{nq}:{nx}] + h "
                     "- Q)", (x, xd, *u, *p), "res", residual, "residual, zero on solutions", frozenset({"casadi"}),
                     out_entries=tuple(f"kinematics{i + 1}" for i in range(nq)) + torques,
                     out_units=xdot_units[:nq] + ("N m",) * nq),
    ]
    if scene.jacobian:
        jac = _jacobian(sm, total, acc)
        specs.append(FunctionSpec("ode_jac", "Jacobian d(xdot)/dx of the explicit ODE", (x, *u, *p), "jac",
                                  sp.Matrix(list(jac)), f"{nx}x{nx} Jacobian, row-major: jac[{nx}*i + j] = "
                                  "d xdot_i / d x_j", both,
                                  out_entries=tuple(f"d({o})/d{i.name}" for o in xdot_entries for i in cs.state),
                                  out_units=tuple(_unit_pair(o, s.unit_of(i.name)) for o in xdot_units
                                                  for i in cs.state)))
    table = _outputs(scene, sm)
    legacy_stopper = scene.legacy and bool(cts)
    inertia = restitution.effective_inertia() if legacy_stopper else None
    for output in scene.outputs:
        expr, doc, entries, unit = table[output]
        specs.append(FunctionSpec(output.value, doc, (x, *p), output.value, expr, doc, both,
                                  out_entries=entries, out_units=(unit,) * len(entries)))
    if cts:
        # the restitution relation, for converting a target chi to c (or xi) at run time (CasADi only)
        xi_arg = Argument("xi", (s.xi,), "damping ratio c / (2 sqrt(k I))")
        geo_free = tuple(f for f in free if f in s.GEOMETRY)
        if legacy_stopper:
            specs.append(FunctionSpec(
                "effective_inertia", "effective knee inertia I = 1/(e^T M^-1 e) at the stopper (eq 20)",
                (Argument("p", geo_free, "free geometry parameters"),) if geo_free else (),
                "inertia", sp.Matrix([inertia]), "I [kg m^2]", frozenset({"casadi"}),
                out_entries=("I",), out_units=("kg m^2",)))
        specs += [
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
                     f"{nq}x{nq} mass matrix, row-major: M[{nq}*i + j]", both,
                     out_entries=tuple(f"M{i + 1}{j + 1}" for i in range(nq) for j in range(nq)),
                     out_units=("kg m^2",) * (nq * nq)),
        FunctionSpec("forcing", "forcing f = Q_u - h(q, v): everything but the contacts, so that "
                     "M(q) a = f + sum over contacts of Q_c", (x, *u, *p), "f", sm.applied - eom.bias,
                     "generalised force on each coordinate [N m]", both,
                     out_entries=torques, out_units=("N m",) * nq),
    ]
    if Output.ENERGY in scene.outputs:
        # T + V alone: the rigid mode's energy. Subtracting the elastic term from ``energy`` instead would
        # cancel catastrophically when the switch is soft (k delta^2 / 2 ~ 1e10 J at r = 10, k = 1e12)
        specs.append(FunctionSpec("mechanical_energy", "mechanical energy T + V, without any contact's elastic "
                                  "energy (eqs 1-2) [J]", (x, *p), "energy",
                                  sp.Matrix([energies.kinetic_energy(cs) + energies.potential_energy(cs)]),
                                  "T + V [J]", both, out_entries=("energy",), out_units=("J",)))
    for ct, stopper in zip(cts, scene.stoppers, strict=True):
        specs += _contact_specs(ct, sm, x, xd, p, both, stopper.joint)
    if legacy_stopper:
        specs += _restitution_specs(inertia, free)
    elif cts:
        specs.append(_damping_ratio_spec())
    ends = energies.joint_positions(cs)
    specs.append(FunctionSpec("joint_positions", "the distal end of each link (joint 2 .. N, then the tip), x and y "
                              "from the hip (x to the right, y up) [m]", (x, *p), "points",
                              sp.Matrix([c for pt in ends for c in pt]), "(x_1, y_1, ..., x_N, y_N) [m]", both,
                              out_entries=tuple(f"{ax}_{lk.name}" for lk in scene.chain.links for ax in "xy"),
                              out_units=("m",) * (2 * nq)))
    gaps = {}
    for ct in cts:
        gaps.update(ct.definitions())
        gaps.update(ct.rate_definitions(xd_syms))
    # evaluated with the outputs: the contacts' inertias, and for the Jacobian the accelerations (atoms alpha_i)
    shared_defs = dict(sm.inertia)
    if scene.jacobian:
        shared_defs.update(zip(cs.a, acc, strict=True))
    shared_defs = {sym: subs_present(expr, baked) for sym, expr in shared_defs.items()}
    substitution, chain = dict(baked), ()
    if s.chi in free:
        substitution[s.c] = C_OF_CHI
        chain = tuple((sym, subs_present(expr, baked)) for sym, expr in damping_from_chi(inertia))
    result = []
    for f in specs:
        out = subs_present(f.out, substitution)
        needed = set(symbols_in(out))
        shared = []
        for sym in reversed(list(shared_defs)):
            if sym in needed:
                shared.append((sym, shared_defs[sym]))
                needed |= symbols_in(shared_defs[sym])
        prelude = tuple((sym, subs_present(expr, baked)) for sym, expr in f.prelude)
        prelude += chain if C_OF_CHI in needed else ()
        prelude += tuple((sym, subs_present(expr, baked)) for sym, expr in gaps.items() if sym in needed)
        result.append(replace(f, out=out, prelude=prelude + tuple(reversed(shared)),
                              shared_from=len(prelude) if shared else None))
    return tuple(result)


def _chi_argument() -> Argument:
    return Argument("chi", (s.chi,), "coefficient of restitution, 0 < chi <= 1", units=("1",))


def _damping_ratio_spec() -> FunctionSpec:
    steps = _damping_ratio_steps()
    return FunctionSpec("damping_ratio", "damping ratio xi(chi), the inverse of eq 17 by Newton steps on the "
                        "emitted chi(xi); differentiable in chi", (_chi_argument(),), "xi", sp.Matrix([steps[-1][0]]),
                        "xi", frozenset({"casadi"}), prelude=steps, out_entries=("xi",), out_units=("1",))


def _restitution_specs(inertia: sp.Expr, free: tuple[sp.Symbol, ...]) -> list[FunctionSpec]:
    """The inverse restitution relation as functions (CasADi only: the branches are if_else), so that chi
    can be a decision variable of an NLP: damping_ratio(chi) and damping(chi, k[, p])."""
    k = Argument("k", (K_ARG,), "stopper stiffness [N m/rad]", entries=("k",), units=("N m/rad",))
    geo_free = tuple(f for f in free if f in s.GEOMETRY)
    geo = (Argument("p", geo_free, "free geometry parameters"),) if geo_free else ()
    steps = _damping_ratio_steps()
    xi = steps[-1][0]
    return [
        _damping_ratio_spec(),
        FunctionSpec("damping", "damping c = 2 xi(chi) sqrt(k I) giving restitution chi at stiffness k "
                     "(eqs 17, 19, 20); differentiable in chi, k and the free geometry", (_chi_argument(), k, *geo),
                     "c", sp.Matrix([2 * xi * sp.sqrt(K_ARG * inertia)]), "c [N m s/rad]", frozenset({"casadi"}),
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
