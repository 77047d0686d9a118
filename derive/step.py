"""The generated bounded-time rigid-impact step: ``<prefix>_step.c/.h`` for every C build of a scene with a
stopper (scene key ``[step]``, derive/stepspec.py).

The step advances the k -> infinity model of the runtime's rigid mode (runtime/simulators/rigid.py) by a time h with a
fixed worst-case cost: free flight by fixed-step RK4 (``substeps`` per call), the gap crossing located on the
step's cubic Hermite interpolant (a root of a cubic, bounded iterations), Newton's impact law along M^-1 e,
sticking with the stopper torque T_s = I e^T a_free and separation where T_s falls through zero (located on a
quadratic through T_s at the ends and the middle of the step), at most ``max_events`` events per call. The laws
(the locked dynamics and T_s, Newton's law, the plastic lock and projection, c of a damping ratio) are emitted
here from the derivation; the template only places them.
docs: bench/CSTEP_RESULTS.md gives the design's measurements against the Moreau-Jean alternative.

This module supplies the SymPy side only: the helper functions the step calls, built from the same
derivation as the model (mass matrix, forcing, the contact's gap and direction, T + V, the effective inertia
of eq 20, the restitution branches of eq 17), printed through ``printers``; the C algorithm is the template
``templates/step.c.jinja``, which places these pieces and the scene's constants.
"""

from __future__ import annotations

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


def wanted(scene: Scene) -> bool:
    """A step is emitted for a scene with the C target and exactly one stopper, unless ``[step] enabled = false``
    (the step handles one stopper; a scene with several has none, and a ``[step]`` table on one is refused by the
    scene reader)."""
    return Target.C in scene.targets and len(scene.stoppers) == 1 and scene.step.enabled


@dataclass(frozen=True)
class StepFunctions:
    dynamics: model.FunctionSpec
    gap: model.FunctionSpec
    energy: model.FunctionSpec
    inertia: model.FunctionSpec
    impact: model.FunctionSpec        # Newton's law: the rates after an impact
    lock: model.FunctionSpec          # the gap and its rate removed along M^-1 e (projection, plastic lock)
    damping: model.FunctionSpec       # c = 2 xi sqrt(k I), eq 19 solved for c
    tau_branches: tuple[model.FunctionSpec, model.FunctionSpec, model.FunctionSpec]
    geometry: tuple[sp.Symbol, ...]   # the free parameters the helpers take (argument g)
    state_inertia: bool               # the effective inertia depends on the configuration (takes x)
    nq: int


def ct_angle(scene: Scene) -> sp.Symbol:
    """The symbol of the single stopper's limit angle (phi_s in the two-link format)."""
    return model.stopper_symbols(scene.stoppers[0]).angle


def functions(scene: Scene) -> StepFunctions:
    """The helpers of the step, with the scene's baked parameters substituted.

    dynamics(x, u, g) -> (a_free[nq], w = M^-1 e [nq], I = 1/(e^T M^-1 e), e[nq]): free accelerations
    M a = f (the chain's equations with the joint torques), the impact direction e = d(delta)/dq and its image,
    by the LDL^T factor of M (``linsolve``). The two-link format's inertia helper is eq 20's constant on the
    stopper; a chain's is I at the configuration x.
    """
    sm = model.scene_model(scene)
    (ct,) = sm.contacts
    x_arg = model.Argument("x", sm.cs.state, "state")
    baked = model.baked_substitution(scene)
    geo = tuple(sym for sym in model.free_symbols_of(scene) if sym in set(sm.cs.geometry) | {ct_angle(scene)})
    g = (model.Argument("g", geo, "free geometry parameters"),) if geo else ()
    inputs = sm.inputs
    u = (model.Argument("u", inputs, "joint torques [N m]", tuple(scene.inputs)),) if inputs else ()
    forcing = sm.applied - sm.eom.bias
    e = ct.direction()
    a = sm.ldl.solve(forcing)
    w = sm.ldl.solve(e)
    inertia = 1 / sm.ldl.inverse_quadratic(e)
    c_only = frozenset({"c"})
    n = sm.nq

    def spec(name, args, out, doc, entries, prelude=()):
        out = model.subs_present(sp.Matrix(out), baked)
        return model.FunctionSpec(name, doc, args, "out", out, doc, c_only,
                                  tuple((sym, model.subs_present(ex, baked)) for sym, ex in prelude), entries)

    # the locked links (e^T a = 0): the stopper torque T_s = I e^T a_free and a = a_free - M^-1 e T_s
    torque = inertia * (e.T * a)[0, 0]
    locked = [a[i] - w[i] * torque for i in range(n)]
    names = ([f"{stem}{i + 1}" for stem in ("a", "w") for i in range(n)] + ["I"] + [f"e{i + 1}" for i in range(n)]
             + ["Ts"] + [f"al{i + 1}" for i in range(n)])
    dyn = spec("dynamics", (x_arg, *u, *g), [*a, *w, inertia, *e, torque, *locked],
               "free accelerations, M^-1 e, I, e, the stopper torque and the accelerations of the locked links",
               tuple(names))
    gap = spec("gap", (x_arg, *g), [ct.gap, ct.rate()], "gap delta [rad] and its rate [rad/s]", ("delta", "rate"))
    energy = spec("energy", (x_arg, *g), [energies.kinetic_energy(sm.cs) + energies.potential_energy(sm.cs)],
                  "T + V [J]", ("energy",))
    q, v = sm.cs.state[:n], sm.cs.state[n:]
    closing = sum(e[i] * v[i] for i in range(n))
    impact = spec("impact", (x_arg, *g, _CHI), [v[i] - (1 + s.chi) * inertia * closing * w[i] for i in range(n)],
                  "Newton's law at a closing gap: v+ = v - (1 + chi) I (e^T v) M^-1 e",
                  tuple(f"v{i + 1}" for i in range(n)))
    lock = spec("lock", (x_arg, *g), [*(q[i] - ct.gap * inertia * w[i] for i in range(n)),
                                      *(v[i] - ct.rate() * inertia * w[i] for i in range(n))],
                "the state with the gap and its rate removed along M^-1 e (exact for a gap linear in q)",
                tuple(f"{stem}{i + 1}" for stem in ("q", "v") for i in range(n)))
    if scene.legacy:
        inertia_s = spec("inertia", g, [restitution.effective_inertia()],
                         "effective knee inertia at the stopper (eq 20) [kg m^2]", ("I",))
        held = restitution.effective_inertia()
    else:
        inertia_s = spec("inertia", (x_arg, *g), [inertia],
                         f"effective inertia of the {ct.name} stopper at the configuration x (eq 20) [kg m^2]", ("I",))
        held = inertia
    # the caller's k, never the scene's (a baked k would be substituted into the stopper's own symbol)
    k_any = sp.Symbol("k_any", positive=True)
    k_arg = model.Argument("k", (k_any,), "stiffness [N m/rad]", ("k",), ("N m/rad",))
    damping = spec("damping", (*((x_arg,) if not scene.legacy else ()), *g, _XI, k_arg),
                   [2 * s.xi * sp.sqrt(k_any * held)], "c = 2 xi sqrt(k I) (eq 19)", ("c",))
    pieces = restitution.contact_end(s.xi).args
    taus = tuple(spec(f"tau_{n_}", (_XI,), [expr], f"omega0 t_c, {n_} (eq 18)", ("tau",))
                 for n_, (expr, _) in zip(("under", "near", "over"), pieces, strict=True))
    return StepFunctions(dyn, gap, energy, inertia_s, impact, lock, damping, taus, geo, not scene.legacy, n)


def _print(spec: model.FunctionSpec, scene: Scene, backend: CBackend) -> dict:
    pf = printers.print_function(spec, "c", scene.name, backend)
    sc = backend.scalar
    args = [f"const {sc} {a.name}[{len(a.symbols)}]" for a in spec.args]
    sig = f"static void step_{spec.name}({', '.join(args + [f'{sc} out[{len(pf.outputs)}]'])})"
    used = spec.used()
    unused = [a.name for a in spec.args if not (set(a.symbols) & used)]
    return {"signature": sig, "temporaries": pf.temporaries, "outputs": pf.outputs, "unused": unused,
            "operations": pf.operations}


def field_name(name: str) -> str:
    """A free parameter's name as a C struct field (a chain stopper's ``knee.k``: ``knee_k``)."""
    return name.replace(".", "_")


def _fields(scene: Scene, literal, fns: StepFunctions) -> list[dict]:
    """The parameter struct after chi, resting_speed and contact_tolerance: every free parameter of the scene
    with its default (the rigid step reads the geometry ones; k, c, r belong to the compliant model)."""
    values = model.parameter_values(scene)
    out = []
    for sym in model.free_symbols_of(scene):
        role = "used by the step" if sym in fns.geometry else "the compliant model's; not used by the rigid step"
        value = values.get(sym, 1.0 if sym is s.chi else 0.0)
        out.append({"name": field_name(sym.name), "default": literal(value), "unit": s.unit_of(sym.name),
                    "doc": role})
    return out


def default_chi(scene: Scene) -> float:
    """The scene's restitution: its chi, else chi of its c at its k (1 for c = 0)."""
    (sp_,) = scene.stoppers
    if sp_.chi is not None:
        return sp_.chi
    c = sp_.c if sp_.c is not None else 0.0
    if c == 0:
        return 1.0
    # the two-link knee's inertia is eq 20's constant; a chain's stopper's, the one at the scene's start
    inertia = restitution.inertia_of(scene.geometry) if scene.legacy else _start_inertia(scene)
    return restitution.report_at(inertia, sp_.k, c=c).chi


def _start_inertia(scene: Scene) -> float:
    """The single stopper's effective inertia at the scene's start [kg m^2] (a chain's varies with q)."""
    from .scene import stopper_direction

    (sp_,) = scene.stoppers
    return scene.chain.effective_inertia(stopper_direction(sp_, scene.n), scene.initial_state[:scene.n])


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
    printed = {f.name: _print(f, scene, backend) for f in
               (fns.dynamics, fns.gap, fns.energy, fns.inertia, fns.impact, fns.lock, fns.damping,
                *fns.tau_branches)}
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
        "chi": literal(default_chi(scene)), "resting_speed": literal(opts.resting_speed),
        "contact_tolerance": literal(CONTACT_TOLERANCE[backend.scalar]),
        "substeps": opts.substeps, "max_events": opts.max_events,
        "root_iterations": ROOT_ITERATIONS[backend.scalar], "xi_iterations": XI_ITERATIONS[backend.scalar],
        "series_half_width": literal(float(restitution.SERIES_HALF_WIDTH)),
        "one_sixth": literal(1.0 / 6.0),
        "eps": literal(MACHINE_EPSILON[backend.scalar]),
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
    free = [field_name(sym.name) for sym in model.free_symbols_of(scene)]
    fields = ["chi", "resting_speed", "contact_tolerance", *free]
    return {
        "builds": {b.scalar: {**build_names(b.prefix(scene.ident)), "prefix": f"{b.prefix(scene.ident)}_step"}
                   for b in backends_},
        "params": fields, "geometry": [field_name(sym.name) for sym in fns.geometry], "inputs": list(scene.inputs),
        "nx": 2 * fns.nq, "state_inertia": fns.state_inertia,
        "substeps": scene.step.substeps, "max_events": scene.step.max_events,
        "info": ["impacts", "separations", "sticking", "capped", "projected", "t_impact", "v_before", "v_after",
                 "energy_after"],
    }
