"""The generated bounded-time rigid-impact step: ``<prefix>_step.c/.h`` for every C build of a scene with
stoppers (1 to ``MAX_STOPPERS``; scene key ``[step]``, derive/stepspec.py).

The step advances the active-set rigid model of the runtime's rigid mode (runtime/mechanics.py,
runtime/simulators/rigid.py) by a time h with a fixed worst-case cost: free flight (or flight with a locked set) by
fixed-step RK4 (``substeps`` per call), each free stopper's gap crossing located on the step's cubic Hermite
interpolant (a root of a cubic, bounded iterations; the first wins and every stopper touching there joins the
impact), Newton's law per stopper as one LCP over the touching set, in stages; touching stoppers at rest that the
motion presses lock (the acceleration LCP), a locked stopper releases where its torque lambda falls through zero
(located on a quadratic through lambda at the ends and the middle of the step), at most ``max_events`` events per
call. The LCPs are solved by enumerating the 2^m index sets and the locked sets by small dense solves, in C.
docs: bench/CSTEP_RESULTS.md gives the design's measurements against the Moreau-Jean alternative.

This module supplies the SymPy side only: the helper functions the step calls, built from the same derivation as
the model (mass matrix, forcing, each stopper's gap, rate and direction e_i through M^-1, W = E^T M^-1 E, the gaps'
free accelerations E^T a + dE^T/dt v, T and V, the effective inertias of eq 20, the restitution branches of eq 17,
the held torques' work), printed through ``printers``; the C algorithm is the template ``templates/step.c.jinja``,
which places these pieces and the scene's constants and writes no law of its own. Its trigonometry takes the
angles reduced to (-pi, pi] (``two_pi_parts``), the gaps the raw ones; the float builds' dynamics and energy take
the sine and cosine of each angle instead (``with_angle_trig``), which the template computes once per evaluation
with its own polynomials.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import sympy as sp

from . import energies, model, printers, restitution
from . import symbols as s
from .backends import CBackend
from .scene import Scene, Target

_XI = model.Argument("xi", (s.xi,), "damping ratio c / (2 sqrt(k I))")
_CHI = model.Argument("chi", (s.chi,), "coefficient of restitution")
#: root-finding iterations (bisection-safeguarded Newton on a cubic) per located event, by scalar type:
#: enough for bisection alone to reach the type's resolution of the step's time
ROOT_ITERATIONS = {"double": 60, "float": 30}
#: bisection iterations of chi -> xi
XI_ITERATIONS = {"double": 64, "float": 32}
#: numpy.finfo(...).eps of each scalar type, 2^-(mantissa bits), without importing numpy
MACHINE_EPSILON = {"double": 2.0**-52, "float": 2.0**-23}
#: rad: a gap within this of zero is on the stopper (double: the Python rigid mode's START_PENETRATION;
#: float: a few ulps of an O(1) angle, since delta = theta2 - theta1 - phi_s is rounded to ~6e-8)
CONTACT_TOLERANCE = {"double": 1e-12, "float": 1e-6}
#: rad: a start deeper inside a stopper than this is refused (STEP_ERR_PENETRATION), shallower ones projected;
#: contact_tolerance may be set up to it. Float: ~4 ulps of a 256 rad angle (the state range), so a float state
#: at the range's end, rounded onto its stopper, is still accepted
PROJECTION_LIMIT = {"double": 1e-6, "float": 1e-4}
#: the state and input ranges of the header (STEP_ERR_STATE / STEP_ERR_INPUT outside them): |theta| [rad] (a
#: double angle of 1024 rad is resolved to 2.3e-13 rad, below the contact tolerance; a float one of 256 rad to
#: 3e-5 rad, which is the gap's resolution there), |omega| [rad/s], |u| [N m], h [s]
THETA_MAX = {"double": 1024.0, "float": 256.0}
OMEGA_MAX = 1e4
U_MAX = 1e4
H_MAX = 0.01
#: a call whose energy T + V rises by more than ENERGY_REL (T + |V|) + ENERGY_ABS (+ the held torques' work)
#: fails with STEP_ERR_ENERGY: a guard against a blow-up or a broken law, not an accuracy target. RK4 at h = 1 ms
#: changes the energy by up to 1.8e-6 of T + |V| per call on arm4's flail at ~50 rad/s (found by the fuzz harness;
#: 1e-6 refused those calls); a float energy is rounded to ~1e-7 of T + |V|
ENERGY_REL = {"double": 1e-4, "float": 1e-4}
ENERGY_ABS = {"double": 1e-12, "float": 1e-9}
#: the stored angles' rounding in that bound: an angle is off by up to eps |theta| (half an ulp, and the call's
#: own rounding on top), and |dE/dtheta_i| <= 2 (T + |V| + |V(0)|), so ROUNDING = 2 x 4 eps of the scalar type
#: (a float angle of 246 rad is rounded to 1.5e-5 rad: the plain bound refused such calls with ERR_ENERGY)
ROUNDING = {"double": 8 * 2.0**-52, "float": 8 * 2.0**-23}
#: bits of each part of 2 pi in the angle reduction (Cody-Waite: k P1 and k P2 exact for |k| < 2^(mantissa - bits))
_SPLIT_BITS = {"double": 26, "float": 11}


def two_pi_parts(scalar: str) -> tuple[float, float, float]:
    """2 pi as P1 + P2 + P3, P1 and P2 with ``_SPLIT_BITS`` significant bits each (so k P1 and k P2 are exact in
    the scalar type for every k = round(theta / 2 pi) within THETA_MAX), P3 the rest rounded to the type."""
    import mpmath

    mpmath.mp.prec = 200
    rest = 2 * mpmath.pi
    parts = []
    for _ in range(2):
        e = int(mpmath.floor(mpmath.log(abs(rest), 2)))
        scale = mpmath.mpf(2) ** (_SPLIT_BITS[scalar] - 1 - e)
        part = mpmath.floor(rest * scale) / scale
        parts.append(float(part))
        rest -= part
    if scalar == "float":
        import struct

        parts.append(struct.unpack("f", struct.pack("f", float(rest)))[0])
    else:
        parts.append(float(rest))
    return tuple(parts)


#: stoppers a step handles at most: its LCPs are solved by enumerating the 2^m index sets (16 for leg3's four)
MAX_STOPPERS = 6
#: relative slack of the LCPs' sign conditions, in ulps of the type (runtime/mechanics.py's 1e-12 in double)
LCP_ULPS = 4096
#: a touching stopper's rate within this many ulps of the fastest is at rest within an impact (mechanics'
#: RATE_SLACK = 1e-12 in double)
RATE_ULPS = 4096


def stages(m: int) -> int:
    """Stages of one impact at most: one per stopper and one to find none closing."""
    return m + 1


def wanted(scene: Scene) -> bool:
    """A step is emitted for a scene with the C target and at least one stopper (at most ``MAX_STOPPERS``),
    unless ``[step] enabled = false``."""
    return (Target.C in scene.targets and 1 <= len(scene.stoppers) <= MAX_STOPPERS and scene.step.enabled)


def chi_fields(scene: Scene) -> list[str]:
    """The params struct's restitution fields, one per stopper in the scene's order: ``chi`` for a single stopper,
    ``<stopper>_chi`` for several (the free parameter ``knee.chi`` is the field ``knee_chi``)."""
    if len(scene.stoppers) == 1:
        return ["chi"]
    return [f"{field_name(sp_.name)}_chi" for sp_ in scene.stoppers]


@dataclass(frozen=True)
class StepFunctions:
    dynamics: model.FunctionSpec
    gap: model.FunctionSpec
    energy: model.FunctionSpec
    inertia: model.FunctionSpec
    damping: model.FunctionSpec       # c = 2 xi sqrt(k I), eq 19 solved for c, per stopper
    tau_branches: tuple[model.FunctionSpec, model.FunctionSpec, model.FunctionSpec]
    geometry: tuple[sp.Symbol, ...]   # the free parameters the helpers take (argument g)
    state_inertia: bool               # the effective inertia depends on the configuration (takes x)
    nq: int
    nc: int                           # stoppers
    work: model.FunctionSpec | None = None   # the held torques' work over a change of the angles (inputs only)


def functions(scene: Scene) -> StepFunctions:
    """The helpers of the step, with the scene's baked parameters substituted (m stoppers, nq links).

    dynamics(x, u, g) -> (a_free[nq], M^-1 E [nq x m, row-major], W = E^T M^-1 E [m x m, row-major],
    demand = E^T a_free + dE^T/dt v [m]): free accelerations M a = f (the chain's equations with the joint
    torques), each stopper's direction e_i = d(delta_i)/dq through M^-1 (the LDL^T factor of M, ``linsolve``), the
    Delassus matrix and the gaps' free acceleration; everything the active-set laws need (Newton's law as an LCP
    over W, the locked sets' W_SS lambda = demand_S and a = a_free - M^-1 E_S lambda, the plastic lock and the
    projection along M^-1 E). gap(x, g) -> (delta[m], rate[m]) on the raw angles. The two-link format's inertia
    helper is eq 20's constant on the stopper; a chain's gives I_i = 1 / W_ii at the configuration x.
    """
    sm = model.scene_model(scene)
    cts = sm.contacts
    m, n = len(cts), sm.nq
    x_arg = model.Argument("x", sm.cs.state, "state")
    baked = model.baked_substitution(scene)
    angles = {model.stopper_symbols(sp_).angle for sp_ in scene.stoppers}
    geo = tuple(sym for sym in model.free_symbols_of(scene) if sym in set(sm.cs.geometry) | angles)
    g = (model.Argument("g", geo, "free geometry parameters"),) if geo else ()
    inputs = sm.inputs
    u = (model.Argument("u", inputs, "joint torques [N m]", tuple(scene.inputs)),) if inputs else ()
    forcing = sm.applied - sm.eom.bias
    q, v = sm.cs.state[:n], sm.cs.state[n:]
    E = [ct.direction() for ct in cts]
    a = sm.ldl.solve(forcing)
    ME = [sm.ldl.solve(e) for e in E]
    W = [[(E[i].T * ME[j])[0, 0] for j in range(m)] for i in range(m)]
    # the gap's acceleration is e^T a + (d rate / dq) v: the second term vanishes for gaps linear in q
    bias = [sum(sp.diff(ct.rate(), q[k]) * v[k] for k in range(n)) for ct in cts]
    demand = [(E[i].T * a)[0, 0] + bias[i] for i in range(m)]
    c_only = frozenset({"c"})

    def spec(name, args, out, doc, entries, prelude=()):
        out = model.subs_present(sp.Matrix(out), baked)
        return model.FunctionSpec(name, doc, args, "out", out, doc, c_only,
                                  tuple((sym, model.subs_present(ex, baked)) for sym, ex in prelude), entries)

    names = ([f"a{k + 1}" for k in range(n)] + [f"ME{k + 1}_{i + 1}" for k in range(n) for i in range(m)]
             + [f"W{i + 1}_{j + 1}" for i in range(m) for j in range(m)] + [f"demand{i + 1}" for i in range(m)])
    dyn = spec("dynamics", (x_arg, *u, *g),
               [*a, *(ME[i][k] for k in range(n) for i in range(m)), *(W[i][j] for i in range(m) for j in range(m)),
                *demand],
               "free accelerations, M^-1 E, W = E^T M^-1 E and the gaps' free accelerations E^T a + dE^T/dt v",
               tuple(names))
    gap = spec("gap", (x_arg, *g), [*(ct.gap for ct in cts), *(ct.rate() for ct in cts)],
               "each stopper's gap delta [rad] (> 0 inside), then its rate [rad/s] (> 0 closing)",
               tuple([f"delta{i + 1}" for i in range(m)] + [f"rate{i + 1}" for i in range(m)]))
    energy = spec("energy", (x_arg, *g), [energies.kinetic_energy(sm.cs), energies.potential_energy(sm.cs)],
                  "T and V [J] (T + V the energy, T + |V| its scale)", ("T", "V"))
    if inputs:
        dq = tuple(sp.Symbol(f"dq{i + 1}", real=True) for i in range(n))
        dq_arg = model.Argument("dq", dq, "change of the angles over the call [rad]", units=("rad",) * n)
        work = spec("work", (*u, dq_arg), [sum(sm.applied[i] * dq[i] for i in range(n))],
                    "work of the held joint torques over a change dq of the angles [J]", ("W",))
        if any(sym in set(q) | set(v) for sym in sp.Matrix(sm.applied).free_symbols):
            raise ValueError(f"scene {scene.name!r}: the joint torques depend on the state; the step's energy bound "
                             "takes them as held constant torques")
    else:
        work = None
    if scene.legacy:
        inertia_s = spec("inertia", g, [restitution.effective_inertia()],
                         "effective knee inertia at the stopper (eq 20) [kg m^2]", ("I",))
        held = [restitution.effective_inertia()]
    else:
        held = [1 / W[i][i] for i in range(m)]
        inertia_s = spec("inertia", (x_arg, *g), held,
                         "effective inertia of each stopper at the configuration x (eq 20) [kg m^2]",
                         tuple(f"I_{ct.name}" for ct in cts))
    # the caller's k, never the scene's (a baked k would be substituted into the stopper's own symbol)
    k_any = sp.Symbol("k_any", positive=True)
    k_arg = model.Argument("k", (k_any,), "stiffness [N m/rad]", ("k",), ("N m/rad",))
    damping = spec("damping", (*((x_arg,) if not scene.legacy else ()), *g, _XI, k_arg),
                   [2 * s.xi * sp.sqrt(k_any * i_) for i_ in held], "c = 2 xi sqrt(k I) (eq 19), per stopper",
                   tuple(f"c{i + 1}" for i in range(len(held))))
    pieces = restitution.contact_end(s.xi).args
    taus = tuple(spec(f"tau_{n_}", (_XI,), [expr], f"omega0 t_c, {n_} (eq 18)", ("tau",))
                 for n_, (expr, _) in zip(("under", "near", "over"), pieces, strict=True))
    return StepFunctions(dyn, gap, energy, inertia_s, damping, taus, geo, not scene.legacy, n, m, work)


def with_angle_trig(spec: model.FunctionSpec, nq: int) -> model.FunctionSpec:
    """spec with the sines and cosines of the angles as an argument ``sc`` (sin q_1..q_n, then cos q_1..q_n) after
    x: every sin / cos of an integer combination of the angles (a link's angle difference, a sum along the chain)
    expanded by the angle-addition identities into products of them. The float step computes each angle's pair
    once per model evaluation (one shared quadrant reduction, no trigonometry per difference) and keeps them
    across an impulse, which changes the velocities only. Trigonometry of anything else is left as it is."""
    x_arg = spec.args[0]
    q = x_arg.symbols[:nq]
    sines = tuple(sp.Symbol(f"sin_{v.name}", real=True) for v in q)
    cosines = tuple(sp.Symbol(f"cos_{v.name}", real=True) for v in q)
    table = {**{sp.sin(v): sv for v, sv in zip(q, sines, strict=True)},
             **{sp.cos(v): cv for v, cv in zip(q, cosines, strict=True)}}
    qs = set(q)

    def on_angles(node) -> bool:
        if not isinstance(node, (sp.sin, sp.cos)):
            return False
        arg = sp.expand(node.args[0])
        poly = sp.Poly(arg, *q) if arg.free_symbols <= qs else None
        return (poly is not None and poly.total_degree() == 1 and all(c.is_integer for c in poly.coeffs())
                and not poly.coeff_monomial(1))

    def expanded(e):
        e = e.replace(on_angles, lambda node: sp.expand_trig(type(node)(sp.expand(node.args[0]))))
        return e.xreplace(table)

    sc = model.Argument("sc", sines + cosines, "sin and cos of the (reduced) angles",
                        tuple(f"sin_{v.name}" for v in q) + tuple(f"cos_{v.name}" for v in q), ("1",) * (2 * nq))
    return model.FunctionSpec(spec.name, spec.doc, (x_arg, sc, *spec.args[1:]), spec.out_name,
                              sp.Matrix([expanded(e) for e in spec.out]), spec.out_doc, spec.targets,
                              tuple((sym, expanded(ex)) for sym, ex in spec.prelude), spec.out_entries,
                              spec.out_units, spec.shared_from)


def _print(spec: model.FunctionSpec, scene: Scene, backend: CBackend) -> dict:
    pf = printers.print_function(spec, "c", scene.name, backend)
    sc = backend.scalar
    args = [f"const {sc} {a.name}[{len(a.symbols)}]" for a in spec.args]
    sig = f"static void step_{spec.name}({', '.join(args + [f'{sc} out[{len(pf.outputs)}]'])})"
    used = spec.used()
    unused = [a.name for a in spec.args if not (set(a.symbols) & used)]
    temporaries, outputs = pf.temporaries, pf.outputs
    if backend.single:   # the template's own sin_ / cos_ (on sincos_, templates/step.c.jinja)
        temporaries = tuple((name, _own_trig(text)) for name, text in temporaries)
        outputs = tuple(_own_trig(text) for text in outputs)
    return {"signature": sig, "temporaries": temporaries, "outputs": outputs, "unused": unused,
            "operations": pf.operations}


#: the float step's remaining trigonometry (what with_angle_trig leaves: arguments other than integer combinations
#: of the angles) goes to the template's sin_ / cos_ too, within about 1 ulp at a small part of the C library's
#: cost on a Cortex-M4F
_TRIG = re.compile(r"\b(sin|cos)f\(")


def _own_trig(text: str) -> str:
    return _TRIG.sub(lambda m: f"{m[1]}_(", text)


def field_name(name: str) -> str:
    """A free parameter's name as a C struct field (a chain stopper's ``knee.k``: ``knee_k``)."""
    return name.replace(".", "_")


def _fields(scene: Scene, literal, fns: StepFunctions) -> list[dict]:
    """The parameter struct after chi, resting_speed and contact_tolerance: the free parameters the rigid step
    reads (its free geometry, in the scene's order), with their defaults, units and valid ranges (the compliant
    model's k, c, r are not the step's)."""
    values = model.parameter_values(scene)
    out = []
    for sym in fns.geometry:
        unit = s.unit_of(sym.name)
        lo, hi, allowed = _field_range(unit)
        out.append({"name": field_name(sym.name), "default": literal(values.get(sym, 0.0)), "unit": unit,
                    "doc": allowed, "lo": literal(lo) if lo is not None else None,
                    "hi": literal(hi) if hi is not None else None, "positive": unit in _POSITIVE_UNITS})
    return out


#: units of the free geometry that must be > 0 (masses, lengths, inertias); gravity >= 0; angles within 2 pi
_POSITIVE_UNITS = {"kg", "m", "kg m^2"}
#: the largest value any free geometry field may take (a finite bound keeps the step's arithmetic finite)
GEOMETRY_MAX = 1e6


def _field_range(unit: str) -> tuple[float | None, float | None, str]:
    """(lo, hi, text) of a free geometry field by its unit: lo exclusive for positive quantities."""
    if unit in _POSITIVE_UNITS:
        return 0.0, GEOMETRY_MAX, f"0 < value <= {GEOMETRY_MAX:g}"
    if unit == "rad":
        return -6.283185307179586, 6.283185307179586, "|value| <= 2 pi"
    if unit == "m/s^2":
        return 0.0, 1000.0, "0 <= value <= 1000 (gravity)"
    return -GEOMETRY_MAX, GEOMETRY_MAX, f"|value| <= {GEOMETRY_MAX:g}"


def default_chi(scene: Scene, i: int = 0) -> float:
    """Stopper i's restitution: its chi, else chi of its c at its k (1 for c = 0)."""
    sp_ = scene.stoppers[i]
    if sp_.chi is not None:
        return sp_.chi
    c = sp_.c if sp_.c is not None else 0.0
    if c == 0:
        return 1.0
    # the two-link knee's inertia is eq 20's constant; a chain's stopper's, the one at the scene's start
    inertia = restitution.inertia_of(scene.geometry) if scene.legacy else _start_inertia(scene, i)
    return restitution.report_at(inertia, sp_.k, c=c).chi


def _start_inertia(scene: Scene, i: int = 0) -> float:
    """Stopper i's effective inertia at the scene's start [kg m^2] (a chain's varies with q)."""
    from .scene import stopper_direction

    sp_ = scene.stoppers[i]
    return scene.chain.effective_inertia(stopper_direction(sp_, scene.n), scene.initial_state[:scene.n])


def param_defaults(scene: Scene, fns: StepFunctions, scalar: str) -> dict[str, float]:
    """The params struct's fields in order with their defaults in one build (``<P>_STEP_PARAMS_DEFAULT``; the
    contact tolerance depends on the scalar type)."""
    values = model.parameter_values(scene)
    out = {name: float(default_chi(scene, i)) for i, name in enumerate(chi_fields(scene))}
    out["resting_speed"] = float(scene.step.resting_speed)
    out["contact_tolerance"] = float(CONTACT_TOLERANCE[scalar])
    out.update({field_name(sym.name): float(values.get(sym, 0.0)) for sym in fns.geometry})
    return out


def max_evaluations(scene: Scene) -> dict[str, int]:
    """The bound on model evaluations (step_dynamics calls) per call: base + max_events x per_event, and the
    total. Every pass of the call (at most substeps + 2 max_events + 1) costs an RK4 step (3), its end (1) and a
    release's midpoint (1); the start costs 1 and a start event up to 3; every event up to 3 more (its state, the
    state after the impulses, the state after the lock)."""
    opts = scene.step
    per_pass, per_event = 5, 3
    base = 1 + 3 + per_pass * (opts.substeps + 1)
    event = per_event + 2 * per_pass
    return {"base": base, "per_event": event, "max_events": opts.max_events,
            "total": base + opts.max_events * event}


def build_names(prefix: str) -> dict[str, str]:
    return {"source": f"{prefix}_step.c", "header": f"{prefix}_step.h"}


def render(scene: Scene, backend: CBackend, env, preamble, variables: dict,
           fns: StepFunctions | None = None) -> dict[str, str]:
    """File name -> text of the step of one C build (``variables``: the model build's template variables;
    ``fns``: the scene's ``functions``, when the caller has them already: they are the same for every build)."""
    if not wanted(scene):
        return {}
    prefix = backend.prefix(scene.ident)
    names = build_names(prefix)
    literal = (printers._single_literal if backend.single else printers._float_literal)
    fns = fns or functions(scene)
    # float builds: the hot helpers take each angle's sin and cos (computed once per evaluation by the template)
    hot = (lambda f: with_angle_trig(f, fns.nq)) if backend.single else (lambda f: f)
    dyn_spec, energy_spec = hot(fns.dynamics), hot(fns.energy)
    printed = {f.name: _print(f, scene, backend) for f in
               (dyn_spec, fns.gap, energy_spec, fns.inertia, fns.damping,
                *fns.tau_branches, *((fns.work,) if fns.work is not None else ()))}

    def reads_angles(f: model.FunctionSpec) -> bool:
        return bool(set(f.args[0].symbols[:fns.nq]) & f.used())

    dyn_angles, energy_angles = reads_angles(dyn_spec), reads_angles(energy_spec)
    extra = ("c->u, " if scene.inputs else "") + ("c->g, " if fns.geometry else "")
    gextra = "c->g, " if fns.geometry else ""
    opts = scene.step
    step_vars = {
        "header": names["header"], "prefix": prefix,
        "macro": prefix.upper(), "S": backend.scalar, "f": backend.literal_suffix, "m": backend.math_suffix,
        "printed": printed, "dyn_args": extra, "geo_args": gextra, "inertia_args": "c.g, " if fns.geometry else "",
        "has_inputs": bool(scene.inputs), "inputs": list(scene.inputs),
        "geometry": [field_name(sym.name) for sym in fns.geometry],
        "fields": _fields(scene, literal, fns), "nx": 2 * fns.nq, "nq": fns.nq,
        "state_inertia": fns.state_inertia,
        "chis": [{"name": name, "default": literal(default_chi(scene, i)), "stopper": scene.stoppers[i].name}
                 for i, name in enumerate(chi_fields(scene))],
        "stoppers": [sp_.name for sp_ in scene.stoppers],
        "resting_speed": literal(opts.resting_speed),
        "contact_tolerance": literal(CONTACT_TOLERANCE[backend.scalar]),
        "substeps": opts.substeps, "max_events": opts.max_events,
        "root_iterations": ROOT_ITERATIONS[backend.scalar], "xi_iterations": XI_ITERATIONS[backend.scalar],
        "series_half_width": literal(float(restitution.SERIES_HALF_WIDTH)),
        "one_sixth": literal(1.0 / 6.0),
        "eps": literal(MACHINE_EPSILON[backend.scalar]),
        "projection_limit": literal(PROJECTION_LIMIT[backend.scalar]),
        "theta_max": literal(THETA_MAX[backend.scalar]), "omega_max": literal(OMEGA_MAX), "u_max": literal(U_MAX),
        "h_max": literal(H_MAX), "energy_rel": literal(ENERGY_REL[backend.scalar]),
        "energy_abs": literal(ENERGY_ABS[backend.scalar]), "rounding": literal(ROUNDING[backend.scalar]),
        "two_pi": [literal(v) for v in two_pi_parts(backend.scalar)],
        "inv_two_pi": literal(1.0 / (2.0 * 3.141592653589793)),
        "angle_trig": backend.single, "dyn_angles": dyn_angles, "energy_angles": energy_angles,
        "need_reduced": not backend.single or dyn_angles or energy_angles or fns.state_inertia,
        "own_trig": [name for name in ("sin", "cos") if backend.single and any(
            f"{name}_(" in text for fn in printed.values() for text in (*fn["outputs"], *(e for _, e in fn["temporaries"])))],
        "two_over_pi": literal(2.0 / 3.141592653589793),
        "pi_half": ["1.5703125f", "4.837512969970703125e-4f", "7.54978995489188216e-8f"],
        "bits": 64 if backend.scalar == "double" else 32,
        "exponent_mask": "0x7ff0000000000000u" if backend.scalar == "double" else "0x7f800000u",
        "params": [*chi_fields(scene), "resting_speed", "contact_tolerance",
                   *(fl["name"] for fl in _fields(scene, literal, fns))],
        "nc": fns.nc, "max_stages": stages(fns.nc), "lcp_tol": literal(LCP_ULPS * MACHINE_EPSILON[backend.scalar]),
        "rate_slack": literal(RATE_ULPS * MACHINE_EPSILON[backend.scalar]), "rate_ulps": RATE_ULPS,
        "evaluations": max_evaluations(scene),
        "text": {"h_max": f"{H_MAX:g}", "theta_max": f"{THETA_MAX[backend.scalar]:g}", "omega_max": f"{OMEGA_MAX:g}",
                 "u_max": f"{U_MAX:g}", "projection_limit": f"{PROJECTION_LIMIT[backend.scalar]:g}"},
    }
    out = {}
    for tname, fname in (("step.h.jinja", names["header"]), ("step.c.jinja", names["source"])):
        out[fname] = env.get_template(tname).render(preamble=preamble(tname, scene), **variables, **step_vars)
    return out


def describe(scene: Scene, backends_: list[CBackend], fns: StepFunctions | None = None) -> dict:
    """The manifest's ``step`` entry: files per build, the struct fields in order, the caps."""
    if not wanted(scene):
        return {}
    fns = fns or functions(scene)
    fields = [*chi_fields(scene), "resting_speed", "contact_tolerance", *(field_name(sym.name) for sym in fns.geometry)]
    return {
        "builds": {b.scalar: {**build_names(b.prefix(scene.ident)), "prefix": f"{b.prefix(scene.ident)}_step",
                              "defaults": param_defaults(scene, fns, b.scalar)}
                   for b in backends_},
        "params": fields, "geometry": [field_name(sym.name) for sym in fns.geometry], "inputs": list(scene.inputs),
        "nx": 2 * fns.nq, "state_inertia": fns.state_inertia,
        "substeps": scene.step.substeps, "max_events": scene.step.max_events,
        "info": ["impacts", "separations", "sticking", "capped", "projected", "t_impact", "v_before", "v_after",
                 "energy_after", "stopper", "evaluations", "grazes"],
        "nq": fns.nq, "nc": fns.nc, "stoppers": [sp_.name for sp_ in scene.stoppers],
        "max_evaluations": max_evaluations(scene),
        # the header's ranges and bounds by scalar type (STEP_ERR_H, _STATE, _INPUT, _PENETRATION, _ENERGY)
        "ranges": {b.scalar: {"h_max": H_MAX, "theta_max": THETA_MAX[b.scalar], "omega_max": OMEGA_MAX,
                              "u_max": U_MAX, "projection_limit": PROJECTION_LIMIT[b.scalar],
                              "contact_tolerance": CONTACT_TOLERANCE[b.scalar],
                              "energy_rel": ENERGY_REL[b.scalar], "energy_abs": ENERGY_ABS[b.scalar],
                              "rounding": ROUNDING[b.scalar]}
                   for b in backends_},
        "return_codes": {"OK": 0, "CAPPED": 1, "PROJECTED": 2, "ERR_NULL": -1, "ERR_H": -2, "ERR_STATE": -3,
                         "ERR_INPUT": -4, "ERR_PARAMS": -5, "ERR_PENETRATION": -6, "ERR_RESULT": -7,
                         "ERR_ENERGY": -8},
    }
