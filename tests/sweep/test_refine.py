"""Adaptive refinement: which intervals are bisected, where the midpoints go, when it stops, what it refuses;
a bisection against a known jump, and a real one on a local cluster."""

import math

import pytest

from selfimpact.cli import main
from selfimpact.sweep import dataset, refine
from selfimpact.sweep import spec as sp

X0 = (-1.0, -1.0, 0.0, 0.0)
SPEC = sp.parse({"scene": "paper", "t_end": 1.0, "grid": {"chi": {"start": 0.6, "stop": 0.75, "num": 16}}})


def _row(index, chi, ipc, kind="transient", period=None, verdict="pass", line=()):
    return {"index": index, "key": f"k{index}", "axes": [{"name": "chi", "value": chi}] +
            [{"name": k, "value": v} for k, v in line], "verdict": verdict, "attractor": kind, "period": period,
            "impacts_per_cycle_window": ipc, "refine_round": 0}


def _jump(chi: float) -> float:
    """The impacts per cycle of a made-up scan: 30 up to chi = 0.663725, 9 beyond."""
    return 30.0 if chi < 0.663725 else 9.0


def _options(**kw):
    points = SPEC.plan(X0)
    return refine.check(SPEC, points, kw.pop("rounds", 20), kw.pop("axis", None), kw.pop("resolution", 1e-4),
                        kw.pop("jump", 3.0))


def test_only_intervals_whose_neighbours_differ_are_bisected_at_a_short_decimal():
    rows = [_row(i, c, _jump(c)) for i, c in enumerate(SPEC.grid[0].values)]
    rows[3]["impacts_per_cycle_window"] = 32.0            # a change of 2 < jump: not bisected
    options = _options()
    assert options.axis == "chi" and options.span == pytest.approx(0.15) and options.width == pytest.approx(1.5e-5)
    found = refine.changes(rows, options)
    assert [(c.lo, c.hi) for c in found] == [(0.66, 0.67)] and "30 impacts per cycle -> transient, 9" in c_text(found)
    new = refine.midpoints(SPEC, options, rows, 16, X0)
    assert [(p.index, dict(p.settings)["chi"]) for p in new] == [(16, 0.665)]
    assert refine.midpoints(SPEC, _options(jump=25.0), rows, 16, X0) == []
    rows[5]["attractor"], rows[5]["period"] = "period", 2             # a new attractor counts whatever the count
    assert {(c.lo, c.hi) for c in refine.changes(rows, options)} == {(0.64, 0.65), (0.65, 0.66), (0.66, 0.67)}
    rows[5]["period"] = 3
    assert "period-3" in c_text(refine.changes(rows, options))


def c_text(changes):
    return " | ".join(c.describe("chi") for c in changes)


def test_failed_runs_are_passed_over_and_lines_are_refined_apart():
    rows = [_row(0, 0.6, 30.0), _row(1, 0.65, 9.0, verdict="error"), _row(2, 0.7, 9.0)]
    rows += [_row(3 + i, c, 30.0, line=(("k", 1e6),)) for i, c in enumerate((0.6, 0.65, 0.7))]
    found = refine.changes(rows, _options())
    assert [(c.lo, c.hi, c.line) for c in found] == [(0.6, 0.7, ())]
    # the failed midpoint is not proposed again: the interval stays, nothing new runs
    assert refine.midpoints(SPEC, _options(), rows, 9, X0) == []


def test_a_bisection_locates_a_jump_to_the_resolution_in_a_few_runs_per_round():
    options = _options()
    rows = [_row(i, c, _jump(c)) for i, c in enumerate(SPEC.grid[0].values)]
    rounds = 0
    while new := refine.midpoints(SPEC, options, rows, len(rows), X0):
        rounds += 1
        assert len(new) == 1                                 # one interval differs: one run a round
        rows += [_row(p.index, dict(p.settings)["chi"], _jump(dict(p.settings)["chi"])) for p in new]
    [change] = refine.changes(rows, options)
    assert change.lo < 0.663725 <= change.hi and change.width <= options.width
    assert rounds == len(rows) - 16 <= math.ceil(math.log2(0.01 / options.width)) + 1   # 10 rounds, 10 runs


def test_midpoints_are_short_decimals_near_the_middle():
    assert refine.midpoint(0.66, 0.67) == 0.665 and refine.midpoint(0.665, 0.67) == 0.6675
    assert refine.midpoint(0.0, 1.0) == 0.5 and refine.midpoint(1e-9, 2e-9) == 1.5e-9
    m = refine.midpoint(0.1, 0.1 + 1e-15)
    assert 0.1 < m < 0.1 + 1e-15


@pytest.mark.parametrize("kw, words", [
    ({"rounds": -1}, ["--refine -1", "0..60"]),
    ({"rounds": 61}, ["--refine 61", "0..60"]),
    ({"resolution": 0.0}, ["--refine-resolution 0.0", "0 < R < 1"]),
    ({"resolution": math.nan}, ["--refine-resolution nan", "0 < R < 1"]),
    ({"resolution": 1.0}, ["--refine-resolution 1.0"]),
    ({"jump": 0.0}, ["--refine-jump 0.0", "> 0"]),
    ({"jump": math.inf}, ["--refine-jump inf"]),
    ({"axis": "theta1"}, ["--refine-axis 'theta1'", "not an axis of the spec; allowed chi"]),
])
def test_bad_refinement_options_name_the_option_the_value_and_the_range(kw, words):
    with pytest.raises(sp.SpecError) as info:
        _options(**kw)
    for w in words:
        assert w in str(info.value)


def test_an_axis_with_one_value_or_an_integer_option_cannot_be_refined():
    one = sp.parse({"scene": "paper", "t_end": 1.0, "grid": {"chi": [0.5], "max_order": [2, 3]}})
    with pytest.raises(sp.SpecError, match="the axis chi has 1 value"):
        refine.check(one, one.plan(X0), 3, None, 1e-4, 3.0)
    with pytest.raises(sp.SpecError, match="integer solver option cannot be bisected; allowed chi"):
        refine.check(one, one.plan(X0), 3, "max_order", 1e-4, 3.0)
    assert refine.check(one, one.plan(X0), 0, None, 1e-4, 3.0) is None


REST = """
name = "rest-edge"
scene = "paper"
t_end = 1.0
x0 = [0.0, 0.0, 0.0, 0.0]
[settings]
chi = 0.8
[grid]
theta1 = [0.0, 0.4]
"""


def test_a_local_sweep_refines_into_the_same_dataset_and_resumes_without_rerunning(write_spec, tmp_path, capsys):
    """At rest only from theta1 = 0: three rounds halve the interval next to it, one run each."""
    spec = write_spec(REST)
    out = tmp_path / "ds"
    assert main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--refine", "3", "--no-figures"]) == 0
    text = capsys.readouterr()
    assert "refinement round 3/3: 1 midpoints on theta1" in text.err
    assert "refinement on theta1: 3 runs in 3 rounds" in text.out and "theta1 in [0.0, 0.05]" in text.out
    rows = sorted(dataset.read_runs(out).to_pylist(), key=lambda r: r["index"])
    assert [(r["index"], r["refine_round"], r["theta1_0"]) for r in rows] == [
        (0, 0, 0.0), (1, 0, 0.4), (2, 1, 0.2), (3, 2, 0.1), (4, 3, 0.05)]
    assert rows[0]["attractor"] == "rest" and {r["attractor"] for r in rows[1:]} == {"unclassified"}
    assert main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--resume", "--refine", "1",
                 "--no-figures"]) == 0
    text = capsys.readouterr()
    assert "1 runs in" in text.out and "(2 were already there)" in text.out
    assert "refinement on theta1: 1 runs in 1 rounds" in text.out
    assert [r["theta1_0"] for r in sorted(dataset.read_runs(out).to_pylist(), key=lambda r: r["index"])][-1] == 0.025
