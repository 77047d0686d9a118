"""The generated bounded-time rigid-impact step: ``<prefix>_step.c/.h`` for every C build of a scene with a
stopper (scene key ``[step]``, derive/stepspec.py).

The step advances the k -> infinity model of the runtime's rigid mode (runtime/rigid.py) by a time h with a
fixed worst-case cost: free flight by fixed-step RK4 (``substeps`` per call), the gap crossing located on the
step's cubic Hermite interpolant (a root of a cubic, bounded iterations), Newton's impact law along M^-1 e,
sticking with the stopper torque T_s = I e^T a_free and separation where T_s falls through zero (located on a
quadratic through T_s at the ends and the middle of the step), at most ``max_events`` events per call.
docs: bench/CSTEP_RESULTS.md gives the design's measurements against the Moreau-Jean alternative.

This module supplies the SymPy side only: the helper functions the step calls, built from the same
derivation as the model (mass matrix, forcing, the contact's gap and direction, T + V, the effective inertia
of eq 20, the restitution branches of eq 17), printed through ``printers``; the C algorithm is the template
``templates/step.c.jinja``, which places these pieces and the scene's constants.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import contact, energies, model, printers, restitution
from . import symbols as s
from .backends import CBackend
from .scene import Scene, Target

_X = model.Argument("x", s.STATE, "state (theta1, theta2 [rad], omega1, omega2 [rad/s])")
_XI = model.Argument("xi", (s.xi,), "damping ratio c / (2 sqrt(k I))")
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
    """A step is emitted for a scene with the C target and a stopper, unless ``[step] enabled = false``."""
    return Target.C in scene.targets and scene.contact.stopper and scene.step.enabled


@dataclass(frozen=True)
class StepFunctions:
    dynamics: model.FunctionSpec
    gap: model.FunctionSpec
    energy: model.FunctionSpec
    inertia: model.FunctionSpec
    tau_branches: tuple[model.FunctionSpec, model.FunctionSpec, model.FunctionSpec]
    geometry: tuple[sp.Symbol, ...]   # the free geometry parameters, the helpers' argument g


def functions(scene: Scene) -> StepFunctions:
    """The helpers of the step, with the scene's baked parameters substituted.

    dynamics(x, u, g) -> (a_free[2], w = M^-1 e [2], I = 1/(e^T M^-1 e), e[2]): free accelerations
    M a = f (eqs 5-6 with the joint torques), the impact direction e = d(delta)/dq and its image.
    """
    eom = model._eom()
    (ct,) = model.contacts(scene)
    baked = model.baked_substitution(scene)
    geo = tuple(sym for sym in model.free_symbols_of(scene) if sym in s.GEOMETRY)
    g = (model.Argument("g", geo, "free geometry parameters"),) if geo else ()
    inputs = tuple(model.INPUT_NAMES[n] for n in scene.inputs)
    u = (model.Argument("u", inputs, "joint torques [N m]", tuple(scene.inputs)),) if inputs else ()
    forcing = contact.input_forces("hip" in scene.inputs, "knee" in scene.inputs) - eom.bias
    M = eom.mass_matrix
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    adj = sp.Matrix([[M[1, 1], -M[0, 1]], [-M[1, 0], M[0, 0]]])
    e = ct.direction()
    a = adj * forcing / det
    w = adj * e / det
    inertia = det / (e.T * adj * e)[0, 0]
    c_only = frozenset({"c"})

    def spec(name, args, out, doc, entries, prelude=()):
        out = model.subs_present(sp.Matrix(out), baked)
        return model.FunctionSpec(name, doc, args, "out", out, doc, c_only,
                                  tuple((sym, model.subs_present(ex, baked)) for sym, ex in prelude), entries)

    dyn = spec("dynamics", (_X, *u, *g), [*a, *w, inertia, *e], "free accelerations, M^-1 e, I, e",
               ("a1", "a2", "w1", "w2", "I", "e1", "e2"))
    gap = spec("gap", (_X, *g), [ct.gap, ct.rate()], "gap delta [rad] and its rate [rad/s]", ("delta", "rate"))
    energy = spec("energy", (_X, *g), [energies.kinetic_energy() + energies.potential_energy()],
                  "T + V [J]", ("energy",))
    inertia_s = spec("inertia", g, [restitution.effective_inertia()],
                     "effective knee inertia at the stopper (eq 20) [kg m^2]", ("I",))
    pieces = restitution.contact_end(s.xi).args
    taus = tuple(spec(f"tau_{n}", (_XI,), [expr], f"omega0 t_c, {n} (eq 18)", ("tau",))
                 for n, (expr, _) in zip(("under", "near", "over"), pieces, strict=True))
    return StepFunctions(dyn, gap, energy, inertia_s, taus, geo)


def _print(spec: model.FunctionSpec, scene: Scene, backend: CBackend) -> dict:
    pf = printers.print_function(spec, "c", scene.name, backend)
    sc = backend.scalar
    args = [f"const {sc} {a.name}[{len(a.symbols)}]" for a in spec.args]
    sig = f"static void step_{spec.name}({', '.join(args + [f'{sc} out[{len(pf.outputs)}]'])})"
    used = model.symbols_in(spec.substituted())
    unused = [a.name for a in spec.args if not (set(a.symbols) & used)]
    return {"signature": sig, "temporaries": pf.temporaries, "outputs": pf.outputs, "unused": unused,
            "operations": pf.operations}


def _fields(scene: Scene, literal) -> list[dict]:
    """The parameter struct after chi, resting_speed and contact_tolerance: every free parameter of the scene
    with its default (the rigid step reads the geometry ones; k, c, r belong to the compliant model)."""
    values = model.parameter_values(scene)
    out = []
    for name in scene.free:
        sym = s.BY_NAME[name]
        role = "used by the step" if sym in s.GEOMETRY else "the compliant model's; not used by the rigid step"
        out.append({"name": name, "default": literal(values[sym]), "unit": s.UNITS[name], "doc": role})
    return out


def default_chi(scene: Scene) -> float:
    """The scene's restitution: its chi, else chi of its c at its k (1 for c = 0)."""
    ct = scene.contact
    if ct.chi is not None:
        return ct.chi
    c = model.parameter_values(scene)[s.c]
    if c == 0:
        return 1.0
    return restitution.report(scene.geometry, ct.k, c=c).chi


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
               (fns.dynamics, fns.gap, fns.energy, fns.inertia, *fns.tau_branches)}
    extra = ("c->u, " if scene.inputs else "") + ("c->g, " if fns.geometry else "")
    gextra = "c->g, " if fns.geometry else ""
    opts = scene.step
    step_vars = {
        "header": names["header"], "prefix": prefix,
        "macro": prefix.upper(), "S": backend.scalar, "f": backend.literal_suffix, "m": backend.math_suffix,
        "printed": printed, "dyn_args": extra, "geo_args": gextra, "inertia_args": "c.g, " if fns.geometry else "",
        "has_inputs": bool(scene.inputs), "inputs": list(scene.inputs),
        "geometry": [sym.name for sym in fns.geometry],
        "fields": _fields(scene, literal),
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
    fields = ["chi", "resting_speed", "contact_tolerance", *scene.free]
    return {
        "builds": {b.scalar: {**build_names(b.prefix(scene.ident)), "prefix": f"{b.prefix(scene.ident)}_step"}
                   for b in backends_},
        "params": fields, "geometry": [sym.name for sym in fns.geometry], "inputs": list(scene.inputs),
        "substeps": scene.step.substeps, "max_events": scene.step.max_events,
        "info": ["impacts", "separations", "sticking", "capped", "projected", "t_impact", "v_before", "v_after",
                 "energy_after"],
    }
