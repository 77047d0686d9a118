"""The printers' whitelist is enforced before printing, for both back ends, and constants are printed
as exact double literals (C99 has no M_LN10, M_SQRT2: those are POSIX)."""

import math

import pytest
import sympy as sp

from selfimpact.derive import emit, model, printers, scene

X = sp.Symbol("theta1", real=True)
Y = sp.Symbol("theta2", real=True)

#: what SymPy's printers would print themselves without the walk (issue 13)
OUTSIDE = {
    "erf": sp.erf(X), "atan": sp.atan(X), "sinh": sp.sinh(X), "floor": sp.floor(X), "sign": sp.sign(X),
    "atan2": sp.atan2(X, Y), "gamma": sp.gamma(X), "Max": sp.Max(X, Y), "Min": sp.Min(X, Y),
    "Heaviside": sp.Heaviside(X),
}


def _spec(expr, name="probe"):
    x = model.Argument("x", (X, Y, sp.Symbol("omega1", real=True), sp.Symbol("omega2", real=True)), "state")
    return model.FunctionSpec(name, "probe", (x,), "out", sp.Matrix([expr]), "out", frozenset({"casadi", "c"}))


@pytest.mark.parametrize("lang", ["casadi", "c"])
@pytest.mark.parametrize("label", sorted(OUTSIDE))
def test_function_outside_the_whitelist_is_refused(lang, label):
    expr = 1 + 2 * OUTSIDE[label]
    with pytest.raises(printers.UnsupportedFunction) as err:
        printers.print_function(_spec(expr, "probe_fn"), lang, scene="demo")
    message = str(err.value)
    assert "scene 'demo'" in message and "function 'probe_fn'" in message, message
    assert type(OUTSIDE[label]).__name__ in message and lang in message, message


def test_piecewise_only_for_casadi():
    expr = sp.Piecewise((X, X < 0), (Y, True))
    assert "ca.if_else" in printers.print_function(_spec(expr), "casadi").outputs[0]
    with pytest.raises(printers.UnsupportedFunction, match="StrictLessThan|Piecewise"):
        printers.print_function(_spec(expr), "c", scene="demo")


@pytest.mark.parametrize("lang", ["casadi", "c"])
def test_constants_are_exact_double_literals(lang):
    """log(x, 10) = log(x) / log(10): log(10) is printed as its nearest double, not as M_LN10; the
    printed CasADi text evaluates to SymPy's value within 4 eps (a handful of roundings)."""
    expr = sp.log(X, 10) + sp.sqrt(2) * Y - sp.pi * sp.exp(1) * X
    out = printers.print_function(_spec(expr), lang).outputs[0]
    assert "M_" not in out and "log(10" not in out and "sqrt(2" not in out, out
    for value in (math.log(10), math.sqrt(2), math.pi, math.e):
        assert repr(value) in out, (value, out)
    if lang == "casadi":
        import casadi as ca

        x = [0.7, -1.3, 0.0, 0.0]
        got = float(eval(out, {"ca": ca, "x": x}))  # noqa: S307 - our own printed text
        want = float(expr.subs({X: x[0], Y: x[1]}).evalf(30))
        assert abs(got - want) <= 4 * 2.2e-16 * (abs(math.log(0.7) / math.log(10)) + 1.3 * math.sqrt(2)
                                                 + 0.7 * math.pi * math.e)


@pytest.mark.parametrize("lang", ["casadi", "c"])
def test_non_finite_constant_is_refused(lang):
    with pytest.raises(printers.UnsupportedFunction, match="not a finite real number"):
        printers.print_function(_spec(X + sp.zoo), lang, scene="demo")


def test_render_names_the_scene(monkeypatch):
    """Through the generator: the error names the scene file's scene and the function."""
    real = model.functions

    def with_probe(sc):
        return (*real(sc), _spec(sp.erf(X), "leaky"))

    monkeypatch.setattr(model, "functions", with_probe)
    with pytest.raises(printers.UnsupportedFunction, match=r"scene 'paper-elastic', function 'leaky': erf"):
        emit.render(scene.load("paper-elastic"))
