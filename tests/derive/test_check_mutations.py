"""``derive --check`` must catch plausible one-line bugs in the derivation, and catch them fast.

Each case rewrites one line of one function's source (or one transcribed expression of the paper),
runs the check on the equations the bug affects and asserts each is reported as ``differs``; the
other equations must still agree numerically (the check does not cry wolf). Before the numeric
pre-check, a bug in the contact switch kept simplify busy on eqs 15-16 for ~15 minutes.

WALL_S is a correctness bound on a hang, not a speed benchmark: the timed part (re-deriving the
affected equations with the bug, then checking them) measured 0.02-6 s on a shared 2-core machine at
load ~3; 20 s leaves room for more load and still fails long before a simplify that cannot end.
"""

from __future__ import annotations

import inspect
import textwrap
import time
from dataclasses import dataclass

import pytest
import sympy as sp

from selfimpact.derive import check, contact, energies, lagrange, paper, restitution

# slow: about 70 s: each injected bug re-derives the model (run with -m slow)
pytestmark = pytest.mark.slow

WALL_S = 20.0


@dataclass(frozen=True)
class Mutation:
    name: str
    module: object
    function: str  # a function of ``module``, or a module-level expression for ``replace``
    old: str
    new: str
    affected: frozenset[str]


def _rows(*numbers: str) -> frozenset[str]:
    return frozenset(numbers)


MOTION = ("5", "6", "7", "8", "10", "11", "15", "16")  # every equation of motion
CONTACT = ("12", "13", "14", "15", "16")

MUTATIONS = [
    # eq 19/32: c = 2 xi sqrt(k I), the float code derive/model.py uses to bake c from chi
    Mutation("damping factor 2 in c = 2 xi sqrt(kI) (report)", restitution, "report_at",
             "c = 2 * xi * math.sqrt(k * inertia)", "c = xi * math.sqrt(k * inertia)", _rows("32")),
    Mutation("damping factor 2 in xi = c / (2 sqrt(kI)) (damping_ratio)", restitution, "damping_ratio",
             "c / (2 * sp.sqrt(k * inertia))", "c / sp.sqrt(k * inertia)", _rows("19")),
    # eq 12: delta and its rate swapped, in the emitted (gap atom) form only
    Mutation("delta / delta_rate swapped in the emitted gap", contact, "_gap",
             "(DELTA, DELTA_RATE) if atoms", "(DELTA_RATE, DELTA) if atoms", _rows("9", *CONTACT)),
    # eq 12: swapped in the torque itself (both forms)
    Mutation("delta / delta_rate swapped in T_ct", contact, "contact_torque",
             "delta, rate = _gap(q, v, atoms)", "rate, delta = _gap(q, v, atoms)",
             _rows("7", "8", "10", "11", *CONTACT)),
    # eq 14: the adhesion cut of the wrong sign (this is what made simplify run for 15 minutes)
    Mutation("adhesion cut U(-T_ct)", contact, "switches",
             "factor *= step(torque)", "factor *= step(-torque)", _rows("14", "15", "16")),
    # eq 1: potential energy of the wrong sign
    Mutation("sign of V", energies, "potential_energy", "return cs.g * sp.Add(", "return -cs.g * sp.Add(",
             _rows("1b", "2", "3", *MOTION)),
    # eq 1: the 1/2 of the kinetic energy lost: M doubles, so does I
    Mutation("missing 1/2 in T", energies, "kinetic_energy",
             "+ cs.inertia[k] * cs.v[k] ** 2) / 2", "+ cs.inertia[k] * cs.v[k] ** 2)",
             _rows("1a", "2", "3", *MOTION, "20", "21", "26", "27", "29")),
    # eq 1: m1 for m2 on the lower link's translation (the first link's mass on every link's)
    Mutation("m1 for m2 in T", energies, "kinetic_energy", "(cs.mass[k] * _speed_squared(cs, k)",
             "(cs.mass[0] * _speed_squared(cs, k)",
             _rows("1a", "2", "3", *MOTION, "20", "21", "26", "27", "29")),
    # eq 4: d/dt dL/dv + dL/dq
    Mutation("sign in Euler-Lagrange", lagrange, "euler_lagrange",
             "- sp.diff(L, qi)", "+ sp.diff(L, qi)",
             _rows(*MOTION)),
    # eqs 17-18: the first zero of the contact force misplaced
    Mutation("contact end gamma / s for (pi - gamma) / s", restitution, "underdamped",
             "tau_c = (sp.pi - gamma) / _s", "tau_c = gamma / _s", _rows("17", "18", "30", "31", "33")),
    # eqs 17-18 as emitted (one Piecewise in xi)
    Mutation("emitted tau_c missing its factor 2", restitution, "contact_end",
             "under = 2 * sp.asin(sp.sqrt(-u))", "under = sp.asin(sp.sqrt(-u))", _rows("17", "18", "30", "33")),
]

# eq 20 transcribed with m1 for m2 in the numerator (a slip in paper.py, not in the derivation)
I_20_M1 = (4 * paper.r_m + 3) * paper.m1 * paper.l1**2 / (
    6 * (6 * paper.r_l**2 + 6 * paper.r_l + 2 * paper.r_m * paper.r_l**2 + 2))


def _clear_caches() -> None:
    check._eom.cache_clear()
    check.sample_points.cache_clear()
    restitution._numeric.cache_clear()
    restitution._eom.cache_clear()
    restitution._effective_inertia.cache_clear()
    restitution._series_tau_c.cache_clear()
    for branch in (restitution.underdamped, restitution.critically_damped, restitution.overdamped):
        branch.cache_clear()


@pytest.fixture
def fresh(monkeypatch):
    """Caches emptied before and after, so that a mutation neither sees nor leaves stale results."""
    _clear_caches()
    yield monkeypatch
    _clear_caches()


def _inject(monkeypatch, m: Mutation) -> None:
    """Replace ``m.function`` by its source with ``m.old`` -> ``m.new`` (exactly one occurrence)."""
    func = getattr(m.module, m.function)
    source = textwrap.dedent(inspect.getsource(func))
    assert source.count(m.old) == 1, f"{m.name}: {m.old!r} not found once in {m.function}"
    namespace = dict(vars(m.module))
    exec(compile(source.replace(m.old, m.new), inspect.getfile(inspect.unwrap(func)), "exec"), namespace)
    monkeypatch.setattr(m.module, m.function, namespace[m.function])


def _run(affected: frozenset[str]) -> tuple[dict[str, check.Row], dict[str, bool], float]:
    """Rows of the affected equations (full check), numeric verdicts of the others; wall time of the
    affected rows, derivation included."""
    equations = {eq.number: eq for eq in paper.equations()}
    t0 = time.perf_counter()
    derived = {n: f() for n, f in check.derived_expressions().items() if n in affected}
    floats = check.implementations()
    rows = {n: check.check_equation(equations[n], derived[n], implementation=floats.get(n)) for n in affected}
    wall = time.perf_counter() - t0
    others = {}
    for n, make in check.derived_expressions().items():
        if n not in affected:
            eq = equations[n]
            expr = make()
            forms = [eq.printed] + ([eq.corrected] if eq.corrected is not None else [])
            others[n] = any(not check.discrepancy(expr, form).clear for form in forms)
    return rows, others, wall


@pytest.mark.parametrize("m", MUTATIONS, ids=lambda m: m.name)
def test_one_line_bug_is_reported_as_differing_fast(fresh, m):
    _inject(fresh, m)
    rows, others, wall = _run(m.affected)
    missed = {n: r.verdict[:80] for n, r in rows.items() if r.ok}
    assert not missed, f"{m.name}: not reported as differing: {missed}"
    for row in rows.values():
        assert "largest |" in row.verdict, row.verdict  # the detail names the discrepancy and the point
    assert wall <= WALL_S, f"{m.name}: {wall:.1f} s to 'differs' (bound {WALL_S} s)"
    assert all(others.values()), f"{m.name}: unaffected rows flagged: {[n for n, ok in others.items() if not ok]}"


def test_misprinted_transcription_of_eq20_is_reported(fresh):
    """m1 for m2 in the transcribed eq 20 (paper.py): eqs 20, 21, 29 differ; the float check agrees."""
    fresh.setattr(paper, "I_20", I_20_M1)
    rows, others, wall = _run(_rows("20", "21", "29"))
    assert all(not r.ok for r in rows.values()), {n: r.verdict for n, r in rows.items()}
    assert wall <= WALL_S and all(others.values())


def test_unaffected_check_is_unchanged_after_the_mutations(fresh):
    """The caches are rebuilt from the restored code: the correct derivation is proven again."""
    eq = {e.number: e for e in paper.equations()}["15"]
    row = check.check_equation(eq, check.derived_expressions()["15"]())
    assert row.verdict == check.IDENTICAL


def test_a_slow_proof_is_numeric_not_identical():
    """With a budget too small for simplify the verdict is 'identical numerically ... not completed
    within', not 'identical' and not 'differs'; the summary counts it apart."""
    eq = {e.number: e for e in paper.equations()}["3"]
    x = sp.Symbol("theta1", real=True)
    # an identity simplify needs time for: a high power of sin^2 + cos^2 - 1 added to the printed form
    hard = eq.printed + (sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1) ** 12 * sp.exp(x)
    row = check.check_equation(paper.PaperEquation("3", eq.what, hard), check.derived_expressions()["3"](),
                               budget=0.05)
    assert row.verdict.startswith(check.NUMERIC) and row.ok and row.numeric_only, row.verdict
    assert "not completed within 0.05 s" in row.verdict
    assert "1 identical numerically only" in check.summary([row], 1.0)
