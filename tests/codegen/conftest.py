"""Helpers: compiled C through runtime.cbuild (strict warnings) and the generated CasADi module."""

import importlib.util
import shutil
from pathlib import Path

import numpy as np
import pytest

from selfimpact.runtime import cbuild

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
#: warnings are errors for the generated C (on top of cbuild.FLAGS: -std=c99 -O2 -fPIC -shared)
STRICT = ("-Wall", "-Wextra", "-Werror", "-pedantic")


def c_model(scene: str, c_type: str = "double", params=None) -> cbuild.CModel:
    """The scene's C build through cbuild with strict warnings; params default to zeros (tests pass
    p explicitly through ``CFunction.raw``)."""
    if shutil.which("cc") is None and shutil.which("gcc") is None and shutil.which("clang") is None:
        pytest.skip("no C compiler")
    import json

    free = json.loads((GENERATED / scene / "manifest.json").read_text())["free"]
    return cbuild.CModel(scene, np.zeros(len(free)) if params is None else params, c_type=c_type,
                         extra=STRICT)


def load_casadi_module(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def reference(spec, transform=lambda out: out):
    """A numpy reference of a FunctionSpec from its SymPy expressions: the prelude's definitions evaluated in
    order (each may use the arguments and the definitions before it), then ``transform(spec.out)``; the
    callable takes the flat arguments, and ``shift={symbol name: offset}`` adds an offset to a definition's
    value (``gap_allowance`` moves the gaps by their rounding)."""
    import sympy as sp

    arg_syms = [sym for a in spec.args for sym in a.symbols]
    steps, known = [], list(arg_syms)
    for sym, expr in spec.prelude:
        steps.append((sym.name, sp.lambdify(list(known), expr, "numpy", cse=True)))
        known.append(sym)
    # SymPy's own common subexpressions (a chain's nested factor of M printed without them is exponentially long)
    body = sp.lambdify(known, list(transform(spec.out)), "numpy", cse=True)

    def evaluate(*flat, shift=None):
        """Flat arguments as numbers, or as arrays of one value per state (then every output is such an array)."""
        values = list(flat)
        for name, f in steps:
            values.append(f(*values) + (shift or {}).get(name, 0.0))
        out = body(*values)
        shape = np.shape(flat[0]) if flat else ()
        return [np.broadcast_to(np.asarray(v, dtype=float), shape) for v in out] if shape else out

    return evaluate


def gap_allowance(ref, spec, flat, sc) -> float:
    """How much a function's value can move with the unavoidable rounding of its gaps: a gap is the difference
    theta_joint - theta_parent - angle, rounded to ~eps (|phi| + |delta|) whatever the order of evaluation, and
    inside the smooth switch (r delta ~ 1) the switched torque changes by U'(delta) T
    times that (with a damping torque c delta' of ~1e3 N m and r ~ 1e10: 1e-4 N m for 1e-16 rad). The largest
    change of the reference when one gap moves by its rounding bound (below); per state when the arguments are
    arrays of states."""
    import numpy as np

    from selfimpact.derive import model

    gap_of = {st: "delta" if st.bare else f"{st.name}_delta" for st in sc.stoppers}     # contact.contact_atoms
    gaps = {sym.name for sym, _ in spec.prelude} & set(gap_of.values())
    if not gaps:
        return 0.0
    x = flat[:2 * sc.n]
    base = np.array(ref(*flat), dtype=float)
    values = model.parameter_values(sc)
    worst = 0.0
    for st, name in gap_of.items():
        if name not in gaps:
            continue
        angle = values.get(model.stopper_symbols(st).angle, st.angle)
        phi = x[st.joint] - (x[st.joint - 1] if st.joint else 0.0)
        # phi = theta_j - theta_parent rounds by eps |phi| (exactly 0 for the paper's knee near contact, where
        # theta2 ~ theta1: Sterbenz), and phi - angle by eps |delta|
        eta = 4 * np.finfo(float).eps * (abs(phi) + abs(phi - angle))
        moved = np.array(ref(*flat, shift={name: eta}), dtype=float)
        worst = np.maximum(worst, np.max(np.abs(moved - base), axis=0))
    return worst


def random_states(rng, sc, n: int, theta: float = 3.0, omega: float = 20.0) -> np.ndarray:
    """Random states of scene ``sc`` (n, 2N); a third of them within 1e-9 rad of one of its stoppers (either
    side), the joint's angle set there by moving the stopper's link."""
    nq = sc.n
    x = np.column_stack([rng.uniform(-theta, theta, (n, nq)), rng.uniform(-omega, omega, (n, nq))])
    for i in range(1, nq):            # joints within +-0.5 rad of straight, as the two-link tests did
        x[:, i] = x[:, i - 1] + rng.uniform(-0.5, 0.5, n)
    if sc.stoppers:
        near = np.nonzero(rng.random(n) < 1 / 3)[0]
        for k in near:
            st = sc.stoppers[k % len(sc.stoppers)]
            parent = x[k, st.joint - 1] if st.joint > 0 else 0.0
            x[k, st.joint] = parent + st.angle + rng.uniform(-1e-9, 1e-9)
    return x


def random_params(sc, rng) -> np.ndarray:
    """Random free parameters of scene ``sc``, by role (c, k, r, xi; the others at the scene's values)."""
    from selfimpact.derive import model

    values = model.parameter_values(sc)
    sample = {"c": rng.uniform(0, 2e3), "k": 10 ** rng.uniform(6, 12), "r": 10 ** rng.uniform(6, 10),
              "xi": rng.uniform(0.0, 0.5)}
    out = []
    for sym in model.free_symbols_of(sc):
        role = sym.name.rpartition(".")[2]
        out.append(sample.get(role, values.get(sym, 0.5)))
    return np.array(out)
