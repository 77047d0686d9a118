"""model's memoised tree questions answer what SymPy answers, on every expression a scene emits."""

import pytest
import sympy as sp

from selfimpact.derive import model, scene

SCENES = ["paper", str(scene.SCENES_DIR / "examples" / "leg.toml")]


def _traversal_plain(expr) -> bool:
    return all(type(n) in model._PLAIN or isinstance(n, (sp.Symbol, sp.Number)) for n in sp.preorder_traversal(expr))


@pytest.mark.parametrize("name", SCENES)
def test_symbols_in_is_free_symbols_and_plain_is_the_traversal(name):
    sc = scene.load(name)
    for spec in model.functions(sc):
        exprs = [*spec.out, *(e for _, e in spec.prelude)]
        if scene.Target.C in sc.targets and "c" in spec.targets:   # C builds ask what the substituted outputs use
            exprs += list(spec.substituted())
        for expr in exprs:
            assert model.symbols_in(expr) == expr.free_symbols, spec.name
            assert model._plain(expr) == _traversal_plain(expr), spec.name
