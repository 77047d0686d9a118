"""runtime.checks: each check fires at its stated bound, and normal runs do not trip any (no false alarm)."""

import dataclasses
import math

import numpy as np
import pytest

from selfimpact.runtime import checks
from selfimpact.runtime.result import Phase


def _copy(run, **changes):
    new = dataclasses.replace(run, **changes)
    return new


def _checks(run):
    return {f.check: f for f in run.verdict.findings}


def test_normal_runs_pass_with_no_finding(run_08, rigid_08, run_08_idas):
    for run in (run_08, rigid_08, run_08_idas):
        assert run.verdict.status == "pass" and run.verdict.findings == (), run.verdict.findings


@pytest.mark.parametrize("scene, kwargs", [
    ("free", {"t_end": 2.0}), ("swing", {}), ("paper-elastic", {"t_end": 3.0}),
    ("paper", {"t_end": 5.0, "settings": {"chi": 1.0}, "x0": [1.4, 1.4, 0.0, 0.0]}),   # E0 ~ 0: scale from V_min
    ("paper", {"t_end": 3.0, "settings": {"chi": 0.3}}),
])
def test_shipped_scenes_at_their_defaults_raise_no_false_alarm(scene, kwargs):
    from selfimpact.runtime import simulate
    run = simulate(scene, kwargs.pop("settings", None), **kwargs)
    assert not [f for f in run.verdict.findings if f.severity == "fail"], run.verdict.findings
    assert {f.check for f in run.verdict.findings} <= {"joint_wrap", "below_resolution"}, run.verdict.findings


def test_energy_rise_fails_above_its_bound_and_not_below(paper, run_08):
    e = run_08.series["energy"].copy()
    bound = (max(checks.ENERGY_FLOOR, checks.ENERGY_PER_RTOL * run_08.options.rtol) * checks.energy_scale(paper, run_08)
             + checks.switch_artefact(paper, run_08) + checks.ENERGY_ABS)
    for factor, fires in ((0.9, False), (1.1, True)):
        rose = e.copy()
        rose[1000:] += factor * bound + (e[999] - np.minimum.accumulate(e)[999])   # rise over the running min
        run = _copy(run_08, series={**run_08.series, "energy": rose})
        found = _checks(_copy(run, verdict=checks.judge(paper, run)))
        assert ("energy_rise" in found) == fires
        if fires:
            assert found["energy_rise"].severity == "fail" and found["energy_rise"].bound == pytest.approx(bound)


def test_an_impact_with_chi_above_one_or_energy_gain_fails(paper, run_08):
    im = run_08.impacts[0]
    for change, fires in (({"chi": 1.0 + 2 * checks.IMPACT_TOL}, True), ({"chi": 1.0 + 0.5 * checks.IMPACT_TOL}, False),
                          ({"energy_lost": -1e-3}, True), ({"energy_lost": -1e-12}, False)):
        run = _copy(run_08, impacts=[dataclasses.replace(im, **change), *run_08.impacts[1:]])
        v = checks.judge(paper, run)
        assert any(f.check == "unphysical_impact" and f.severity == "fail" for f in v.findings) == fires, change


def test_chi_band_warns_only_where_eq_17_applies(paper, run_08):
    im = run_08.impacts[0]                                     # closes at 13 rad/s: judged
    (knee,) = paper.contacts(run_08.params)
    assert abs(im.v_before) > checks.judged_speed(knee, run_08.x0)
    for chi, fires in ((0.8 + 2 * checks.CHI_BAND, True), (0.8 + 0.5 * checks.CHI_BAND, False)):
        run = _copy(run_08, impacts=[dataclasses.replace(im, chi=chi), *run_08.impacts[1:]])
        assert any(f.check == "chi_band" for f in checks.judge(paper, run).findings) == fires
    slow = dataclasses.replace(im, chi=0.9, v_before=0.05)     # chatter under load: not judged
    run = _copy(run_08, impacts=[slow, *run_08.impacts[1:]])
    assert not any(f.check == "chi_band" for f in checks.judge(paper, run).findings)


def test_the_switch_is_judged_at_the_measured_speeds(paper, run_08):
    values = run_08.params.values
    omega0 = math.sqrt(values["k"] / paper.inertia(values))
    for sharp, severity in ((0.5, "fail"), (5.0, "warn"), (50.0, None)):
        r = sharp * omega0 / min(abs(i.v_before) for i in run_08.impacts if abs(i.v_before) >= checks.BAND_SPEED)
        params = dataclasses.replace(run_08.params, values={**values, "r": r})
        found = _checks(_copy(run_08, verdict=checks.judge(paper, _copy(run_08, params=params))))
        assert (found["switch_too_soft"].severity if "switch_too_soft" in found else None) == severity, sharp


def test_joint_wrap_and_mostly_rigid_warn(paper, run_08):
    x = run_08.trajectory.x.copy()
    x[500, 1] = x[500, 0] - 7.0                                # knee angle -7 rad < -2 pi
    traj = dataclasses.replace(run_08.trajectory, x=x)
    found = _checks(_copy(run_08, verdict=checks.judge(paper, _copy(run_08, trajectory=traj))))
    assert found["joint_wrap"].severity == "warn" and "knee stopper" in found["joint_wrap"].message
    phases = [Phase("compliant", 0.0, 0.5, 0, 0), Phase("rigid-stick", 0.5, 2.0, 0, 0)]
    found = checks.judge(paper, _copy(run_08, phases=phases)).findings
    assert [f.check for f in found] == ["mostly_rigid"]


def test_a_note_does_not_change_the_verdict(paper, run_08):
    slow = dataclasses.replace(run_08.impacts[0], v_before=1e-9)
    v = checks.judge(paper, run_08, [slow])
    assert [f.severity for f in v.findings] == ["note"] and v.status == "pass"


def test_contacts_below_the_gaps_resolution_are_not_impacts(paper, run_08):
    (knee,) = paper.contacts(run_08.params)
    v_res = checks.resolution_speed(knee, np.array([1.0, 1.0, 0.0, 0.0]))
    assert 1e-7 < v_res < 1e-5           # omega0 * 100 ulps of 1 rad: 1.17e8 * 2.2e-14 = 2.6e-6 rad/s
    fast = run_08.impacts[0]
    slow = dataclasses.replace(fast, v_before=0.5 * v_res, angles=(-0.5, -0.5))
    keep, below = checks.screen_impacts(paper, _copy(run_08, impacts=[fast, slow]))
    assert keep == [fast] and below == [slow]


def test_an_unmeasured_contact_window_is_a_finding_by_its_size(paper, run_08):
    """A contact window the impact measurement could not re-integrate was printed, not judged: its impacts are
    simply missing. Over the first impact (chi 0.8 takes 36 % of the kinetic energy there) it fails; over a stretch
    of free flight (the energy changes by rounding alone) it warns."""
    t_hit = run_08.impacts[0].t
    for window, severity in (((t_hit - 2e-3, t_hit + 2e-3), "fail"), ((0.05, 0.06), "warn")):
        run = _copy(run_08, unresolved=[(*window, "CV_CONV_FAILURE")])
        found = _checks(_copy(run, verdict=checks.judge(paper, run)))
        f = found["unmeasured_contact"]
        assert f.severity == severity and "CV_CONV_FAILURE" in f.message
        assert f.bound == pytest.approx(checks.UNMEASURED_FAIL * checks.energy_scale(paper, run_08))
        assert (f.value > f.bound) == (severity == "fail")


@pytest.mark.parametrize("err, severity", [(None, None), (9e-7, None), (1.1e-6, "warn"), (1e-3, "warn"),
                                           (1.01e-3, "fail"), (math.inf, "fail"), (math.nan, "fail")])
def test_the_c_steps_halving_error_is_judged(err, severity):
    found = checks._halving({} if err is None else {"halving_error": err})
    assert [f.severity for f in found] == ([] if severity is None else [severity])


def test_a_start_resting_on_the_stopper_is_no_soft_switch():
    """Folded onto the knee stop at rest: the first closings are rounding (1.8e-15 rad/s) and read as impacts they
    asked for r >= 6.6e25 (a fail). Judged at the impacts that happened there is none: the run warns only that the
    rigid mode carried it (its sticking at the start)."""
    from selfimpact.runtime import simulate
    run = simulate("paper", {"chi": 0.8}, t_end=0.3, x0=[1.0, 1.0, 0.0, 0.0])
    assert [(f.check, f.severity) for f in run.verdict.findings] == [("mostly_rigid", "warn")]


@pytest.mark.parametrize("r", [1e5, 1e6])
def test_the_r_advice_passes_its_check(r):
    """The advice names an r this check passes at (it named 100x the bound at the soft run's slowest impact, while
    r = 1e6 then passed silently): the bound at BAND_SPEED, the slowest impact the check judges while any impact
    carries the motion (at a sharper r the slowest one changes)."""
    import re

    from selfimpact.runtime import simulate
    soft = simulate("paper", {"chi": 0.8, "r": r}, t_end=0.6)
    found = _checks(soft)["switch_too_soft"]
    advised = float(re.search(r"use r >= ([0-9.e+]+)", found.message).group(1))
    assert advised >= 0.95 * checks.SHARP_WARN * r / found.value    # at least the bound at the soft run's impacts
    again = simulate("paper", {"chi": 0.8, "r": advised * 1.06}, t_end=0.6)   # 1.06: the advice's two digits
    assert "switch_too_soft" not in _checks(again)
