"""``derive --check`` beyond the paper's xi < 1: the critically and overdamped continuations of eqs 17-18.

The reference is the printed form continued analytically (``check.continued``), itself checked here against an
integration of the unit oscillator psi'' + 2 xi psi' + psi = 0 by DOP853. Then one-line bugs planted in the
branches the paper does not print (the emitted overdamped closed form, the series around xi = 1, the derivative
the emitted inverse xi(chi) steps with) must each turn the restitution rows to ``differs``, naming the form and
the xi; before the continuation check every one of them passed with 29 rows agreeing.

Tolerances: the continuation agrees with the integration to 1e-9 (DOP853 at rtol 1e-13 measured ~1e-11 at worst);
the planted bugs move chi or tau_c by 1e-3 .. 1 relative, nine decades above the check's 1e-12 (symbolic forms at
30 digits) and 1e-9 (float code) bounds, which the correct code meets at 1e-24 and 2e-15.
"""

from __future__ import annotations

import inspect
import math
import textwrap
import time

import pytest
import sympy as sp

from selfimpact.cli import main
from selfimpact.derive import check, paper, restitution
from tests.derive.test_restitution import integrate_unit_impact

ROWS = ("17", "18", "30", "31", "33")
EQS = {e.number: e for e in paper.equations()}


@pytest.mark.parametrize("xi", check.CONTINUATION_XI)
def test_the_continued_print_is_the_oscillators_answer(xi):
    tau_c, chi = integrate_unit_impact(xi)
    assert float(check.continued(EQS["17"].printed, xi)) == pytest.approx(chi, rel=1e-9)
    at = check.CONTINUATION_AT
    duration = float(check.continued(EQS["18"].printed, xi))
    assert duration == pytest.approx(math.sqrt(at["I_eff"] / at["k"]) * tau_c, rel=1e-9)


def test_the_continuation_is_the_print_where_the_print_holds():
    xi = sp.Symbol("xi", nonnegative=True)
    printed = float(EQS["17"].printed.subs(xi, sp.Rational(3, 10)).evalf(30))
    assert float(check.continued(EQS["17"].printed, 0.3)) == pytest.approx(printed, rel=1e-20)


def test_the_correct_code_meets_the_continuations_far_inside_their_bounds():
    for number in ROWS:
        found = check.continuations()[number](EQS[number].printed)
        assert found.ok and found.relative < 1e-3 * found.tolerance, (number, found)


def _clear() -> None:
    for cached in (restitution._numeric, restitution._series_tau_c, check._inverse):
        cached.cache_clear()


@pytest.fixture
def planted(monkeypatch):
    """Plant a one-line bug in a function of derive/restitution.py (source rewritten, exactly one occurrence)."""
    _clear()

    def plant(function: str, old: str, new: str) -> None:
        func = getattr(restitution, function)
        source = textwrap.dedent(inspect.getsource(func))
        assert source.count(old) == 1, (function, old)
        namespace = dict(vars(restitution))
        exec(compile(source.replace(old, new), inspect.getfile(func), "exec"), namespace)
        monkeypatch.setattr(restitution, function, namespace[function])
        _clear()

    yield plant
    monkeypatch.undo()
    _clear()


BUGS = [
    # the overdamped closed form 2 asinh(sqrt u)/sqrt u without its 2: chi, tau_c and the inverse all off for xi > 1
    ("contact_end", "over = 2 * sp.asinh(sp.sqrt(u))", "over = sp.asinh(sp.sqrt(u))", ROWS, "the emitted"),
    # asin for asinh: complex beyond xi = sqrt(2), wrong from xi = 1
    ("contact_end", "over = 2 * sp.asinh(sp.sqrt(u))", "over = 2 * sp.asin(sp.sqrt(u))", ROWS, "the emitted"),
    # the series around xi = 1 with every sign flipped: wrong only for |xi^2 - 1| <= 1e-3
    ("asinh_series", "2 * (-1) ** n * f(2 * n)", "2 * (-1) ** (n + 1) * f(2 * n)", ROWS, "the emitted"),
    # the derivative Newton steps with, of the wrong sign: only the emitted inverse xi(chi) is off
    ("contact_end_rate", "closed = (xi * tau - 2) / (1 - xi**2)", "closed = (xi * tau + 2) / (1 - xi**2)",
     ("17", "33"), "the emitted inverse xi(chi)"),
]


@pytest.mark.parametrize("function, old, new, rows, names", BUGS, ids=[f"{b[0]}: {b[2]}" for b in BUGS])
def test_a_wrong_branch_beyond_the_print_is_reported(planted, function, old, new, rows, names):
    planted(function, old, new)
    for number in ROWS:
        found = check.continuations()[number](EQS[number].printed)
        if number in rows:
            assert not found.ok and found.form.startswith(names), (number, found)
            assert found.xi >= 0.9996 or names.startswith("the emitted inverse"), found
            assert "largest |ours - printed|" in found.describe()
        else:
            assert found.ok, (number, found)


def test_check_all_reports_it_on_the_restitution_rows(planted, monkeypatch):
    """``check_all`` (what derive --check runs) passes each row its continuation: with the overdamped form wrong,
    the five restitution rows differ (the others are left out here for time; the next test runs them all)."""
    planted("contact_end", "over = 2 * sp.asinh(sp.sqrt(u))", "over = sp.asinh(sp.sqrt(u))")
    monkeypatch.setattr(paper, "equations", lambda: tuple(EQS[n] for n in ROWS))
    rows = check.check_all()
    assert [r.number for r in rows] == list(ROWS) and not any(r.ok for r in rows)
    assert all(r.verdict.startswith("differs: the emitted") and "at xi=" in r.verdict for r in rows)


@pytest.mark.slow
def test_derive_check_fails_on_a_wrong_overdamped_branch(planted, capsys):
    """The whole ``selfimpact derive --check`` with the overdamped closed form missing its 2: exit 1, the five
    restitution rows differ and say where; the 24 others still agree. Measured 3.5-5 s on a shared 2-core machine
    (the correct derivation: 3.5-4.5 s); the 20 s bound is a hang guard, as in test_check_mutations (slow: the
    whole check, ~5 s)."""
    planted("contact_end", "over = 2 * sp.asinh(sp.sqrt(u))", "over = sp.asinh(sp.sqrt(u))")
    t0 = time.perf_counter()
    code = main(["derive", "--check"])
    wall = time.perf_counter() - t0
    out = capsys.readouterr().out
    assert code == 1 and "29 equations checked" in out and ", 5 differ" in out
    lines = {line.split()[0]: line for line in out.splitlines() if line.strip() and line.split()[0] in ROWS}
    for number in ROWS:
        assert "differs: the emitted" in lines[number] and "continued analytically to xi >= 1" in lines[number]
    assert wall < 20.0
