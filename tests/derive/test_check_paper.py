"""Every verdict of ``selfimpact derive --check`` (paper eqs 1-3, 5-21, 26-33), asserted one by one."""

import pytest
import sympy as sp

from selfimpact.derive import check, paper

# The verdicts we expect: all identical except the two equations with a misprint in the formula.
EXPECTED = {eq.number: check.IDENTICAL for eq in paper.equations()}
EXPECTED["8"] = check.FIXED  # l_{21} for l_2
EXPECTED["14"] = check.FIXED  # lost bracket in the exponent


@pytest.fixture(scope="module")
def rows():
    return {r.number: r for r in check.check_all()}


@pytest.mark.parametrize("number", list(EXPECTED))
def test_verdict(rows, number):
    row = rows[number]
    assert row.verdict.split(":")[0] == EXPECTED[number], row.verdict


def test_misprints_really_differ_as_printed():
    """The documented misprints are real: the printed forms disagree with the corrected ones."""
    eqs = {eq.number: eq for eq in paper.equations()}
    for number in ("8", "14"):
        eq = eqs[number]
        assert not check.same(eq.printed, eq.corrected), number


def test_a_wrong_equation_is_reported_as_differing():
    """The checker can fail: a sign flip in eq 5 gives 'differs'."""
    eq = paper.equations()[4]
    assert eq.number == "5"
    wrong = paper.PaperEquation("5", eq.what, eq.printed.subs(sp.Symbol("g", nonnegative=True), -1))
    row = check.check_equation(wrong, check.derived_expressions()["5"]())
    assert row.verdict.startswith(check.DIFFERS) and not row.ok


def test_logistic_equals_tanh_form_eq9():
    x, r = sp.symbols("x r", real=True)
    assert check.same((1 + sp.tanh(r * x)) / 2, 1 / (1 + sp.exp(-2 * r * x)))
