"""`selfimpact stress`: every case's outcome pinned (tests/data/stress/outcomes_*.csv), with a reason for
every warn and fail; known traps are named. A changed outcome fails and names the case; re-pin on purpose
by editing the CSV, with the reason in the commit message."""

import re
import warnings

import numpy as np
import pytest

from selfimpact.cli import main
from selfimpact.derive import scene
from selfimpact.runtime.model import SettingError
from selfimpact.runtime.simulate import simulate
from selfimpact.stress import suite as stress
from tests import golden


@pytest.fixture(scope="module")
def quick():
    return {o.case.name: o for o in stress.run_all(quick=True, workers=2)}


def test_quick_outcomes_are_the_pinned_ones(quick):
    golden.assert_pinned("stress/outcomes_quick.csv", {name: o.outcome for name, o in quick.items()}, noun="case")
    for o in quick.values():
        if o.outcome != "pass":
            assert o.diagnostics and all(d.strip() for d in o.diagnostics)


def test_the_quick_cases_are_full_cases_with_the_same_pinned_outcomes():
    # --quick selects cases, it does not change them: its table is the full table restricted to them
    full, quick = golden.load("stress/outcomes_full.csv"), golden.load("stress/outcomes_quick.csv")
    assert [c.name for c in stress.cases(False)] == list(full)
    assert [c.name for c in stress.cases(True)] == list(quick)
    assert quick == {name: full[name] for name in quick}


@pytest.mark.slow
def test_full_outcomes_are_the_pinned_ones(tmp_path):
    # `selfimpact stress` (64 cases, ~150 s on 2 workers); the table is bench/STRESS_RESULTS.md's
    assert main(["stress", "--out", str(tmp_path), "--workers", "2", "--no-progress"]) == 0
    rows = [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in (tmp_path / "REPORT.md").read_text().splitlines() if re.match(r"\| .* \| \*\*\w+\*\* \|", line)]
    golden.assert_pinned("stress/outcomes_full.csv", {r[0]: r[3].strip("*") for r in rows}, noun="case")


def test_known_traps_are_named(quick):
    soft = quick["r=10"]
    assert soft.outcome == "fail" and any("far too soft" in d and "use r >=" in d for d in soft.diagnostics)
    leak = quick["c=0 without cut"]
    assert any("adhesive torque" in d for d in leak.diagnostics)
    f32 = quick["float32 C, k=1e12"]
    assert f32.outcome == "warn" and any("precision runs out" in d for d in f32.diagnostics)
    # at k = 1e15 the switch r = 1e10 is still sharp at the measured impact speeds (r v / omega0 ~ 35 at
    # 13 rad/s; chi_eff 0.800..0.803): the checks judge the speeds that occur, not a nominal 1 rad/s
    assert quick["k=1e+15"].outcome == "pass", quick["k=1e+15"].diagnostics
    soft = stress.evaluate(stress.Case("k=1e15, r=1e8", "stiffness", {**stress._links(), "chi": 0.8, "k": 1e15,
                                                                      "r": 1e8}, t_end=0.6))
    # r v / omega0 = 0.36 at 13 rad/s: the switch sits near 1/2 through the impact (chi_eff 0.8397..0.8438 for
    # 0.8 measured from the samples; the old re-integration said 0.845, see tests/hostile/test_corpus.py)
    assert soft.outcome == "fail" and any("too soft for k = 1e+15" in d and "measured chi_eff 0.839" in d
                                          for d in soft.diagnostics)
    for name in ("k=100", "chi=0.001", "idas", "rigid chi=0.3", "m1/m2=0.001"):
        assert quick[name].outcome == "pass", quick[name].diagnostics


def test_a_knee_turning_a_full_turn_is_reported():
    case = next(c for c in stress.cases(False) if c.name == "knee turns open a full turn")
    o = stress.evaluate(case)
    assert any("knee stopper's gap reached" in d and "below -2 pi" in d for d in o.diagnostics)


def test_float32_is_fine_only_for_a_soft_wide_contact():
    # float32 needs a switch wider than the gap's resolution (1/r >> 1.2e-7 rad) and r v / omega0 >> 1
    soft = stress.evaluate(next(c for c in stress.cases(False) if c.name == "float32 C, k=1e4"))
    assert soft.outcome == "pass" and soft.energy_error < 1e-2, soft.diagnostics
    mid = stress.evaluate(next(c for c in stress.cases(False) if c.name == "float32 C, k=1e6"))
    assert mid.outcome == "warn" and any("1/r >>" in d for d in mid.diagnostics)


def _scene_text(r: float, k: float = 1e12, cut: bool = True) -> str:
    text = (scene.SCENES_DIR / "paper-elastic.toml").read_text()
    return text.replace("r = 1e10", f"r = {r:g}" + ("" if cut else "\nadhesion_cut = false")).replace(
        "k = 1e12", f"k = {k:g}")


def test_scene_validation_refuses_a_far_too_soft_switch_and_suggests_r():
    with pytest.raises(scene.SceneError, match=r"contact.r = 10.0.*far too soft.*use r >= 1.2e\+10"):
        scene.parse(_scene_text(10.0), "soft.toml")


def test_scene_validation_warns_on_soft_switch_leak_and_steps():
    for text, words in ((_scene_text(1e8), "is soft for k"), (_scene_text(1e10, cut=False), "adhesive torque"),
                        (_scene_text(1e14), "effectively discontinuous")):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            scene.parse(text, "w.toml")
        assert any(words in str(w.message) for w in caught), words


@pytest.mark.parametrize("kwargs, words", [
    ({"mode": "fast"}, "compliant | rigid"),
    ({"t_end": 0.0}, "t_end > 0"),
    ({"t_end": float("inf")}, "t_end > 0"),
    ({"x0": [0.0, float("nan"), 0.0, 0.0]}, "4 finite numbers"),
    ({"x0": [0.0, 0.0, 0.0]}, "4 finite numbers"),
])
def test_bad_simulate_arguments(paper, kwargs, words):
    with pytest.raises(SettingError, match=words):
        simulate(paper, {"chi": 0.8}, **{"t_end": 0.1, **kwargs})


def test_rigid_mode_refuses_a_start_inside_the_stopper(paper):
    with pytest.raises(SettingError, match="penetration"):
        simulate(paper, {"chi": 0.8}, x0=[-1.0, -0.9, 0.0, 0.0], t_end=0.1, mode="rigid")


@pytest.mark.parametrize("argv, words", [
    (["stress", "--workers", "0"], "--workers = 0"),
    (["reproduce", "--workers", "-2"], "--workers = -2"),
    (["stress", "--out", "/nonexistent-dir/x"], "does not exist or is not writable"),
    (["bench", "--out", "/nonexistent-dir/x"], "does not exist or is not writable"),
])
def test_bad_report_commands(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_report_out_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["reproduce", "--out", str(f)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert f.read_text() == "x"


def test_energy_never_rises_in_random_stress_starts():
    for case in [c for c in stress.cases(False) if c.group == "random"][:2]:
        o = stress.evaluate(case)
        assert o.outcome in ("pass", "warn") and not any("energy gain" in d for d in o.diagnostics)
        assert np.isfinite(o.energy_error)
