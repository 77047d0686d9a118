"""What a row records, checked against the runs it summarises and against hand-made runs."""

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from selfimpact.runtime import Model, SolverOptions, simulate
from selfimpact.runtime.checks import Finding, Verdict
from selfimpact.sweep import summary, task


@pytest.fixture(scope="module")
def paper():
    return Model.load("paper")


def _fake(t, x, energy, momentum, impacts=(), phases=(), findings=()):
    return NS(trajectory=NS(t=np.asarray(t), x=np.asarray(x)), series={"energy": np.asarray(energy),
              "angular_momentum": np.asarray(momentum)}, impacts=list(impacts), phases=list(phases),
              verdict=Verdict(tuple(findings)))


def _impact(t, chi=0.8, v=1.0, sustained=False):
    return NS(t=t, chi=chi, v_before=v, energy_lost=0.01, sustained=sustained, duration=2.7e-8)


def test_upward_crossings_of_a_sine_are_found_to_the_interpolation_error():
    t = np.linspace(0, 3, 3001)
    got = summary.upward_crossings(t, np.sin(2 * np.pi * t - 0.3))
    np.testing.assert_allclose(got, (0.3 / (2 * np.pi) + np.arange(3)), atol=1e-6)


def test_impacts_are_counted_per_complete_cycle_and_slow_ones_can_be_left_out():
    t = np.linspace(0, 3, 3001)
    h = np.sin(2 * np.pi * t - 0.3)     # up-crossings at 0.0477, 1.0477, 2.0477: two complete cycles
    imps = [_impact(0.01), _impact(0.2), _impact(0.5, v=0.05), _impact(0.9), _impact(1.5), _impact(2.5)]
    x = np.zeros((len(t), 4)) - 0.5
    row = summary.summarise(_fake(t, x, np.full(len(t), -0.1), h, imps))
    assert row["impacts_per_cycle"] == [3, 1] and row["cycles"] == 2 and row["impacts"] == 6
    assert row["impacts_per_cycle_median"] == 2.0 and row["impacts_per_cycle_last"] == 1.0
    slow_out = summary.summarise(_fake(t, x, np.full(len(t), -0.1), h, imps), min_impact_speed=0.1)
    assert slow_out["impacts_per_cycle"] == [2, 1]


def test_the_row_carries_the_runs_own_verdict_and_findings():
    t = np.linspace(0, 1, 11)
    x = np.zeros((11, 4))
    e = np.full(11, -0.1)
    assert summary.summarise(_fake(t, x, e, np.sin(t)))["verdict"] == "pass"
    gained = e.copy()
    gained[6:] += 3e-9
    row = summary.summarise(_fake(t, x, gained, np.sin(t), findings=[Finding("energy_rise", "fail", "rose")]))
    assert row["verdict"] == "fail" and row["diagnostics"] == "energy_rise: rose"
    assert row["max_energy_gain"] == pytest.approx(3e-9, rel=1e-6)
    row = summary.summarise(_fake(t, x, e, np.sin(t), findings=[Finding("knee_wrap", "warn", "left"),
                                                                 Finding("solver", "fail", "stopped")]))
    assert row["verdict"] == "warn" and row["diagnostics"] == "knee_wrap: left"   # the stop is the error column


def test_chatter_at_rounding_level_speeds_is_left_out_of_the_chi_eff_statistics():
    t = np.linspace(0, 1, 11)
    run = _fake(t, np.zeros((11, 4)), np.full(11, -0.1), np.sin(t),
                [_impact(0.1, chi=0.6, v=2.0), _impact(0.2, chi=701.4, v=2.9e-9), _impact(0.3, chi=0.62, v=1e-3)])
    row = summary.summarise(run)
    assert row["chi_eff_count"] == 2 and row["chi_eff_mean"] == pytest.approx(0.61, abs=1e-12)
    assert row["verdict"] == "pass" and row["impacts"] == 3


def test_a_real_chi_0_8_run_is_summarised_from_its_own_fields(paper):
    run = simulate(paper, {"chi": 0.8}, t_end=2.0)
    row = summary.summarise(run)
    e = run.series["energy"]
    assert row["energy_final"] == e[-1] and row["energy_initial"] == e[0]
    drop = row["energy_initial"] - row["energy_final"]     # J; 0.0199 J in 2 s
    assert row["energy_lost_impacts"] == pytest.approx(drop, rel=1e-5)   # every loss is in a measured impact
    assert row["chi_eff_mean"] == pytest.approx(0.8, abs=1e-3)         # eq 17 target; measured to ~1e-4
    assert row["chi_eff_count"] >= 5 and row["stick_time"] == 0.0
    assert row["cycles"] == 1 and row["impacts_per_cycle"] == [5]   # the paper: 5 per cycle for 0.7 < chi < 1
    assert row["verdict"] == "pass" and row["t_reached"] == pytest.approx(2.0)
    grid = summary.resample(run, 0.01)
    assert len(grid["t"]) == 201 and grid["t"][-1] == pytest.approx(2.0)
    assert grid["energy"][-1] == pytest.approx(e[-1], abs=1e-12)


def test_an_elastic_run_keeps_its_energy_and_a_plastic_one_sticks(paper):
    elastic = summary.summarise(simulate(paper, {"chi": 1.0}, t_end=1.0))
    assert abs(elastic["energy_final"] - elastic["energy_initial"]) < 1e-7   # J
    assert elastic["chi_eff_mean"] == pytest.approx(1.0, abs=1e-4)
    run = simulate(paper, {"chi": 0.05}, t_end=1.0)
    row = summary.summarise(run)
    stick = [p for p in run.phases if p.mode in ("stick", "rigid-stick")]
    assert stick and row["stick_time"] == pytest.approx(sum(p.t1 - p.t0 for p in stick), rel=1e-12)
    assert 0.25 < row["stick_time"] < 0.45    # s: the links stick from ~0.25 s until they separate near 0.58 s


def test_a_failing_point_becomes_an_error_row_with_the_partial_run_summarised():
    rec = {"trajectory": False, "dt": 0.01, "min_impact_speed": 0.0}
    out = task.run_point({"scene": "paper", "mode": "compliant", "settings": {"chi": 0.8}, "x0": [-1, -1, 0, 0],
                          "t_end": 1.0, "solver": {"max_num_steps": 50}, "record": rec})
    assert out["verdict"] == "error" and out["error_type"] == "SimulationError"
    assert "CV_TOO_MUCH_WORK" in out["error"]
    assert out["t_reached"] == pytest.approx(0.187, abs=2e-3) and math.isfinite(out["energy_final"])
    broken = task.run_point({"scene": "paper", "mode": "compliant", "settings": {"chi": 7.0}, "x0": [-1, -1, 0, 0],
                             "t_end": 1.0, "solver": {}, "record": rec})
    assert broken["verdict"] == "error" and broken["error_type"] == "SettingError" and "chi" in broken["error"]


def test_the_worker_cache_loads_a_scene_once():
    first = task.model("paper")
    assert task.model("paper") is first and task._LOADS["paper"] == 1
    assert SolverOptions(**{}).check()


def test_each_stopper_has_its_own_chi_eff_statistics():
    """Impacts of a knee at chi 0.9 and an ankle at 0.6 pool to a mean of neither; per stopper they are apart
    (the scene's order; a stopper without a measured impact has count 0 and nan statistics)."""
    t = np.linspace(0, 1, 11)
    imps = [NS(**vars(_impact(0.1, chi=0.9)), contact="knee"), NS(**vars(_impact(0.2, chi=0.6)), contact="ankle"),
            NS(**vars(_impact(0.3, chi=0.9)), contact="knee")]
    run = _fake(t, np.zeros((11, 6)), np.full(11, -0.1), np.sin(t), imps)
    run.contact_specs = ({"name": "hip"}, {"name": "knee"}, {"name": "ankle"})
    row = summary.summarise(run)
    assert row["chi_eff_mean"] == pytest.approx(0.8, abs=1e-12)
    hip, knee, ankle = row["chi_eff_by_stopper"]
    assert [s["stopper"] for s in (hip, knee, ankle)] == ["hip", "knee", "ankle"]
    assert knee["count"] == 2 and knee["mean"] == pytest.approx(0.9, abs=1e-12) and knee["std"] == 0.0
    assert ankle["count"] == 1 and ankle["max"] == pytest.approx(0.6, abs=1e-12)
    assert hip["count"] == 0 and math.isnan(hip["mean"])


def test_the_section_window_and_its_impacts_per_cycle():
    t = np.linspace(0, 6, 6001)
    h = np.sin(2 * np.pi * t - 0.3)      # up-crossings at 0.0477 + n: five complete cycles in 6 s
    x = np.stack([0.1 * t, 0.2 * t, np.ones_like(t), 2 * np.ones_like(t)], axis=1)
    imps = [_impact(c + 0.5) for c in range(5) for _ in range(c + 1)]     # 1, 2, 3, 4, 5 impacts per cycle
    row = summary.summarise(_fake(t, x, np.full(len(t), -0.1), h, imps), transient=0.5)
    assert row["impacts_per_cycle"] == [1, 2, 3, 4, 5]
    assert row["section_from"] == 3.0
    np.testing.assert_allclose(row["section_t"], 0.3 / (2 * np.pi) + np.arange(3, 6), atol=1e-6)
    np.testing.assert_allclose(np.array(row["section"])[:, 0], 0.1 * np.array(row["section_t"]), atol=1e-12)
    assert row["impacts_per_cycle_window"] == 4.5       # the cycles from 3.05 and 4.05 s: 4 and 5
    assert row["x_final"] == x[-1].tolist()
    early = summary.summarise(_fake(t, x, np.full(len(t), -0.1), h, imps), transient=0.0)
    assert early["impacts_per_cycle_window"] == 3.0 and len(early["section_t"]) == 6


def test_a_row_records_the_attractor_and_a_worker_checks_the_scene_s_content(paper, tmp_path):
    rec = {"trajectory": False, "dt": 0.01, "min_impact_speed": 0.0}
    point = {"scene": "paper", "mode": "compliant", "settings": {"chi": 0.8}, "x0": [0, 0, 0, 0], "t_end": 0.5,
             "solver": {}, "record": rec, "analysis": {"transient": 0.5}, "scene_sha256": task.scene_digest("paper")}
    out = task.run_point(point)
    assert out["verdict"] == "pass" and out["attractor"] == "rest" and out["period"] is None
    assert out["x_final"] == [0.0, 0.0, 0.0, 0.0] and out["attractor_points"] == 0
    other = task.run_point({**point, "scene_sha256": "0" * 64})
    assert other["verdict"] == "error" and "every worker must read the same scene" in other["error"]
    scene = tmp_path / "s.toml"
    scene.write_bytes(b"name = 's'\n")
    digest = task.scene_digest(str(scene))
    scene.write_bytes(b"name = 's' \n")
    assert task.scene_digest(str(scene)) != digest


def test_a_point_with_the_lyapunov_option_runs_a_twin_and_records_its_estimate():
    rec = {"trajectory": False, "dt": 0.01, "min_impact_speed": 0.0}
    # rtol 1e-12: the twin starts 1e-8 rad away, and at the default rtol 1e-10 the integrator's own error over 20 s
    # (~1e-6) takes part in the separation (measured: 1.17 1/s there, 0.77 at rtol 1e-12, 0.69 with IDAS)
    point = {"scene": "paper", "mode": "compliant", "settings": {"chi": 1.0, "k": 1e12, "r": 1e10},
             "x0": [-1.0, -1.0, 0.0, 0.0], "t_end": 20.0, "solver": {"rtol": 1e-12, "atol": 1e-14}, "record": rec,
             "analysis": {"transient": 0.5, "lyapunov": True}}
    out = task.run_point(point)
    assert out["attractor"] == "chaotic" and 0.5 < out["lyapunov"] < 1.0     # 0.77 1/s
    assert "Lyapunov" in out["attractor_note"] and out["attractor_points"] == 13
