"""Every chi at k = 1e12: chatter, sticking and separation without failure (issue 8).

The compliant model locks the links in the rigid sticking mode when they press together slowly, and
hands chatter cascades it cannot afford to the rigid mode until they separate. The rigid mode with
sticking is the independent reference.
"""

import numpy as np
import pytest

from selfimpact.runtime.plant import Plant
from selfimpact.runtime.simulate import simulate

CHIS = [0.6, 0.4, 0.2, 1e-3]   # 1e-3: chi_min, overdamped (xi ~ 15.7)


@pytest.fixture(scope="module", params=CHIS)
def pair(request, paper):
    chi = request.param
    compliant = simulate(paper, {"chi": chi}, t_end=3.0)
    rigid = simulate(paper, {"chi": chi}, t_end=3.0, mode="rigid")
    return chi, compliant, rigid


def test_runs_through_sticking_without_failure(pair):
    chi, compliant, rigid = pair
    for run in (compliant, rigid):
        assert run.ok and run.trajectory.t[-1] == pytest.approx(3.0)
        sticks = [p for p in run.phases if p.mode.endswith("stick")]
        # sticking starts near 0.3-0.6 s in every swing; 3 s covers >= 2 s past the first onset
        assert len(sticks) >= 3 and sticks[0].t0 < 1.0
        assert np.all(np.isfinite(run.trajectory.x))


def test_energy_never_increases(pair):
    # sampling and integration noise only: measured max rise 5e-10 J (E ~ 0.1 J)
    _, compliant, rigid = pair
    for run in (compliant, rigid):
        energy = run.series["energy"]
        assert np.max(energy - np.minimum.accumulate(energy)) < 2e-9
        for p in run.phases:
            assert p.energy1 <= p.energy0 + 2e-9
        for im in run.impacts:
            # an impact that carries the motion (>= 1 rad/s) loses energy to rounding only (1e-12 J); a chatter
            # contact under load (slower, or sustained over > 10 impact durations) carries the integrator's error,
            # the same 2e-9 J as the phases (measured -2.0e-12 J and -1.4e-12 J on two at chi = 0.6 and 0.4)
            loaded = im.sustained or abs(im.v_before) < 1.0
            assert im.energy_lost >= (-2e-9 if loaded else -1e-12)
    for sw in compliant.stick_switches:
        assert 0 <= sw.energy_lost < 1e-9 and abs(sw.speed) < 1e-3


def test_impacts_before_sticking_are_finite_and_reported(pair):
    _, compliant, rigid = pair
    for run in (compliant, rigid):
        first_stick = min(p.t0 for p in run.phases if p.mode.endswith("stick"))
        before = [im for im in run.impacts if im.t < first_stick]
        assert 1 <= len(before) < 100


def test_separation_where_the_stopper_torque_changes_sign(pair, paper):
    chi, compliant, rigid = pair
    locked = Plant(paper, paper.parameters({"chi": chi})).mechanics.locked((0,))
    for run in (compliant, rigid):
        t, x = run.trajectory.t, run.trajectory.x
        ends = [p.t1 for p in run.phases if p.mode.endswith("stick") and p.t1 < 3.0 - 1e-9]
        assert ends
        for te in ends:
            k = np.nonzero(t == te)[0][-1]
            torque = float(locked.multipliers(x[k]))
            # the stopper carries ~1e-2 N m while the links stick; at the located separation ~0
            assert abs(torque) < 1e-9
            # locked: on the stopper. The gap is the difference of two angles each held to the solver's atol
            # (1e-12 rad) through the stick phase: measured up to 1.8e-12 rad at chi = 0.4 (the links near vertical)
            assert abs(x[k][1] - x[k][0]) < 2 * run.options.atol + 1e-13


def test_compliant_and_rigid_agree_on_energy(pair):
    # measured |E_compliant - E_rigid| at 3 s: 3e-7 .. 8e-7 J (at 20 s: 5e-7 .. 1.1e-6 J)
    _, compliant, rigid = pair
    assert abs(compliant.series["energy"][-1] - rigid.series["energy"][-1]) < 2e-6


@pytest.mark.slow
@pytest.mark.parametrize("chi", CHIS)
def test_compliant_and_rigid_agree_on_energy_at_20_s(paper, chi):
    compliant = simulate(paper, {"chi": chi}, t_end=20.0)
    rigid = simulate(paper, {"chi": chi}, t_end=20.0, mode="rigid")
    assert abs(compliant.series["energy"][-1] - rigid.series["energy"][-1]) < 3e-6


def test_random_initial_conditions_at_low_chi(paper):
    rng = np.random.default_rng(8)
    for _ in range(3):
        th1 = rng.uniform(-1.2, 1.2)
        x0 = [th1, th1 - rng.uniform(0.0, 1.0), rng.uniform(-2, 2), rng.uniform(-2, 2)]
        run = simulate(paper, {"chi": 0.3}, x0=x0, t_end=2.0)
        energy = run.series["energy"]
        assert run.ok and np.max(energy - np.minimum.accumulate(energy)) < 2e-9


def test_the_measured_losses_account_for_the_drop_of_energy(pair):
    # E(0) - E(3 s) against the losses of every impact (compliant, and rigid ones inside a chatter cascade
    # handed to the rigid mode) plus what the mode switches removed. Measured: rigid runs 1e-8 .. 6e-8
    # relative; compliant runs 1.8e-5 .. 4.9e-5 for chi 0.6 .. 0.2, 4.2e-3 at chi = 1e-3 (overdamped: the
    # last contact of a swing ends in sticking, not as a measured impact). Bounds: 1e-6, 2e-4, 1e-2.
    chi, compliant, rigid = pair
    for run, bound in ((rigid, 1e-6), (compliant, 2e-4 if chi >= 0.2 else 1e-2)):
        e = run.series["energy"]
        booked = sum(im.energy_lost for im in run.impacts) + sum(s.energy_lost for s in run.switches)
        assert booked == pytest.approx(e[0] - e[-1], rel=bound), run.mode


def test_impacts_of_a_cascade_handed_to_the_rigid_mode_are_reported(pair):
    # a handover integrates the chatter rigidly from t to t_end; its rigid impacts (duration 0) belong to the
    # run's impacts. Measured: chi 0.6: 4 handovers with 8, 12, 15, 13 impacts; 0.4: 5, 0, 0, 8; 0.2: 0, 6;
    # 1e-3: no handover
    chi, compliant, _ = pair
    for s in compliant.handovers:
        inside = [im for im in compliant.impacts if s.t <= im.t <= s.t_end]
        assert len(inside) == s.impacts
        assert all(im.duration == 0.0 and im.energy_lost >= -1e-15 for im in inside)
    if chi >= 0.2:
        assert sum(s.impacts for s in compliant.handovers) >= 1


def test_a_cascade_reached_only_with_the_full_step_budget_is_handed_over(paper):
    # chi = 0.5 at rtol 1e-12: the cascade budget fails at an impact closing at 1.08 rad/s (not a cascade), the
    # caller's full budget (200k steps per interval) gets to a resting knee at t = 0.408 s and fails there; that
    # state is a cascade and goes to the rigid mode (before, the run failed). Measured: E(0.5 s) within 1.9e-9 J
    # of the default tolerance's run, which hands over at 0.405 s; bound 1e-7 J.
    from selfimpact.runtime.integrate import SolverOptions

    tight = simulate(paper, {"chi": 0.5}, t_end=0.5, impacts=False, options=SolverOptions(rtol=1e-12, atol=1e-14))
    default = simulate(paper, {"chi": 0.5}, t_end=0.5, impacts=False)
    assert tight.verdict.status == "pass"
    assert [s.kind for s in tight.switches] == ["handover"] and 0.40 < tight.switches[0].t < 0.41
    assert abs(tight.series["energy"][-1] - default.series["energy"][-1]) < 1e-7
