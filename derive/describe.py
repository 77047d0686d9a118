"""What a generated scene says about itself: its contacts, its outputs and every function's signature.

The same data goes into the CasADi module (``CONTACTS``, ``OUTPUTS``, ``SIGNATURES``) and into
``manifest.json``, so that the runtime loops over it instead of re-deriving anything: a second contact
or a new function shows up here without a change outside ``derive/``.
"""

from __future__ import annotations

import json

from . import model
from .scene import Scene


def signature(spec: model.FunctionSpec) -> dict:
    """{"doc", "args": ({"name", "size", "entries", "units"}, ...), "outputs": ({...},)} of one function.

    Arguments are in call order (C: then one output array). Sizes are entry counts."""
    return {
        "doc": spec.doc,
        "args": tuple({"name": a.name, "size": len(a.symbols), "entries": a.entries, "units": a.units}
                      for a in spec.args),
        "outputs": ({"name": spec.out_name, "size": len(spec.out), "entries": spec.out_entries,
                     "units": spec.out_units},),
    }


def signatures(specs: tuple[model.FunctionSpec, ...], target: str) -> dict[str, dict]:
    """Signature of every function emitted for ``target`` ('casadi' or 'c'), in emission order."""
    return {f.name: signature(f) for f in specs if target in f.targets}


def contacts(scene: Scene) -> tuple[dict, ...]:
    """One entry per contact: name, law, blocks, the names of its emitted functions, where it sits (the joint's
    link index and name, the side) and the names of its parameters by role (angle, k, c or xi, r: the damping
    ``c``, a constant, or ``xi``, the damping ratio with c = 2 xi sqrt(k I(q))), each an entry of the functions'
    ``p`` where free, else a baked value."""
    out = []
    links = [lk.name for lk in scene.chain.links]
    for ct, stopper in zip(model.contacts(scene), scene.stoppers, strict=True):
        roles = ("angle", "k", stopper.damping, "r")
        out.append({"name": ct.name, "law": ct.law, "blocks": dict(sorted(ct.blocks.__dict__.items())),
                    "functions": {q: f"{ct.name}_{q}" for q in model.CONTACT_FUNCTIONS},
                    "joint": stopper.joint, "joint_name": links[stopper.joint], "side": stopper.side,
                    "damping": stopper.damping, "parameters": {role: stopper.parameter(role) for role in roles}})
    return tuple(out)


def outputs(scene: Scene) -> tuple[str, ...]:
    """The scene's requested outputs, in scene order."""
    return tuple(o.value for o in scene.outputs)


def python_literal(value, indent: int = 0) -> str:
    """Deterministic Python source for nested dicts, tuples, strings, numbers and booleans: a dict
    holding dicts gets one key per line, one of plain values one line; tuples of dicts one entry a line."""
    pad, inner = " " * indent, " " * (indent + 4)
    if isinstance(value, dict):
        if not value:
            return "{}"
        if not any(isinstance(v, dict) or (isinstance(v, (tuple, list)) and any(isinstance(w, dict) for w in v))
                   for v in value.values()):
            return "{" + ", ".join(f"{python_literal(k)}: {python_literal(v)}" for k, v in value.items()) + "}"
        items = [f"{inner}{python_literal(k)}: {python_literal(v, indent + 4)}," for k, v in value.items()]
        return "{\n" + "\n".join(items) + f"\n{pad}}}"
    if isinstance(value, (tuple, list)):
        if not value:
            return "()"
        if any(isinstance(v, dict) for v in value):
            items = [f"{inner}{python_literal(v, indent + 4)}," for v in value]
            return "(\n" + "\n".join(items) + f"\n{pad})"
        return "(" + ", ".join(python_literal(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (bool, int)):
        return repr(value)
    raise TypeError(f"python_literal: {type(value).__name__} is not emitted")
