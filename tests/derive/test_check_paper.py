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


def _hard_identity():
    """Zero, but simplify needs seconds for it (expand alone takes longer than 0.05 s)."""
    x = sp.Symbol("x", real=True)
    return (sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1) ** 12 * sp.exp(x), sp.Integer(0)


def test_budget_off_the_main_thread_uses_a_child_process():
    """No alarm can reach another thread: the proof runs in a forked child, killed at the budget."""
    import threading

    results = {}

    def run():
        x = sp.Symbol("x", real=True)
        results["easy"] = check.prove(sp.sin(x) ** 2 + sp.cos(x) ** 2, 1, budget=30)
        results["hard"] = check.prove(*_hard_identity(), budget=0.05)

    worker = threading.Thread(target=run)
    worker.start()
    worker.join(60)
    assert results == {"easy": True, "hard": None}


def test_budget_restores_an_outer_timer():
    """A test runner's own SIGALRM timer survives a budgeted proof (re-armed with its remaining time)."""
    import signal

    fired = []
    previous = signal.signal(signal.SIGALRM, lambda *_: fired.append(1))
    signal.setitimer(signal.ITIMER_REAL, 100.0)
    try:
        assert check.prove(*_hard_identity(), budget=0.05) is None
        remaining, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 90 < remaining <= 100 and not fired
        assert signal.getsignal(signal.SIGALRM) is not None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def test_numeric_precheck_names_the_point():
    """A wrong form is 'differs' from the numeric pre-check alone, with the discrepancy and the point."""
    eq = {e.number: e for e in paper.equations()}["15"]
    wrong = paper.PaperEquation("15", eq.what, eq.printed.subs(sp.Symbol("c", nonnegative=True), 0))
    row = check.check_equation(wrong, check.derived_expressions()["15"](), budget=None)
    assert row.verdict.startswith(check.DIFFERS)
    assert "largest |derived - printed|" in row.verdict and "theta1=" in row.verdict


def test_summary_of_the_correct_derivation_is_unchanged(rows):
    """The count line reads as before when every row is proven (numeric-only rows appear only if any)."""
    line = check.summary(list(rows.values()), 7.9)
    assert line == "29 equations checked in 7.9 s: 27 identical, 2 identical after fixing a misprint, 0 differ"
