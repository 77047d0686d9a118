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
    callable takes the flat arguments."""
    import sympy as sp

    arg_syms = [sym for a in spec.args for sym in a.symbols]
    steps, known = [], list(arg_syms)
    for sym, expr in spec.prelude:
        steps.append(sp.lambdify(list(known), expr, "numpy"))
        known.append(sym)
    body = sp.lambdify(known, list(transform(spec.out)), "numpy")

    def evaluate(*flat):
        values = list(flat)
        for f in steps:
            values.append(f(*values))
        return body(*values)

    return evaluate
