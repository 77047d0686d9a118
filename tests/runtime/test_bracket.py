"""Impacts measured from the run's own samples (runtime/bracket.py) against eqs 17-18 and against the
re-integration they replace."""

import numpy as np
import pytest

from selfimpact.runtime import bracket, impacts
from selfimpact.runtime.integrate import Integrator
from selfimpact.runtime.simulate import simulate


def _measure(run, refine_all=False):
    """Measure the impacts of a run made without (impacts=False), as simulate would."""
    integ = Integrator(run.model, run.params, run.options)
    finder = impacts.ImpactFinder(integ)
    finder.refine_all = refine_all
    return finder.find(run.trajectory), finder


@pytest.fixture(scope="module")
def bare_08(paper):
    run = simulate(paper, {"chi": 0.8}, t_end=2.0, impacts=False)
    run.model = paper
    return run


@pytest.fixture(scope="module")
def bare_03(paper):
    run = simulate(paper, {"chi": 0.3}, t_end=1.2, impacts=False)
    run.model = paper
    return run


def test_every_impact_of_a_clean_run_is_measured_from_the_samples(bare_08):
    found, finder = _measure(bare_08)
    # pinned: chi = 0.8 over 2 s has 13 impacts, none sustained, all between force-free samples
    assert finder.counts == {"bracketed": 13, "refined": 0}
    assert finder._brackets[0].rejected == {}
    assert len(found) == 13


@pytest.mark.parametrize("which", ["08", "03"])
def test_restitution_and_duration_match_eqs_17_and_18(which, bare_08, bare_03):
    # fast impacts (v_before > 5 rad/s: the soft switch's 1/(r v) is < 1e-4 of a duration) measure the
    # reduced oscillator: measured |chi_eff - chi| <= 6e-7 and |t_c / t_c(eq 18) - 1| <= 4e-7; bounds 2e-6.
    # (The re-integration this replaces: 1.9e-4 and 2.4e-6, its rtol acting on |theta| ~ 1 rad.)
    run, chi = (bare_08, 0.8) if which == "08" else (bare_03, 0.3)
    found, _ = _measure(run)
    fast = [im for im in found if im.v_before > 5.0]
    assert len(fast) >= 2
    for im in fast:
        assert im.chi == pytest.approx(chi, abs=2e-6)
        assert im.duration == pytest.approx(run.nominal_duration, rel=2e-6)


def test_agrees_with_the_re_integration_within_its_error(bare_08):
    fast, _ = _measure(bare_08)
    slow, finder = _measure(bare_08, refine_all=True)
    assert finder.counts == {"bracketed": 0, "refined": 13}
    for a, b in zip(fast, slow, strict=True):
        # the re-integration's own errors (measured): t 3e-11 s, chi 2e-4, duration 2.5e-6, energy lost 1.3e-3
        assert a.t == pytest.approx(b.t, abs=1e-10)
        assert a.chi == pytest.approx(b.chi, abs=5e-4)
        assert a.duration == pytest.approx(b.duration, rel=1e-5)
        assert a.energy_lost == pytest.approx(b.energy_lost, rel=5e-3)
        assert a.impulse == pytest.approx(b.impulse, rel=2e-3)
        assert a.max_penetration == pytest.approx(b.max_penetration, rel=2e-3)


def test_the_contact_steps_are_converged(bare_03, monkeypatch):
    # 50 RK4 steps per duration against 200: measured |d chi| <= 1e-7 once the switch is resolved by its
    # own steps (without them RK4 stepping over the ~1e-10 s switch erred by ~1e-5)
    # (impacts faster than 0.05 rad/s). The cascades into sticking end in bounces of 1e-3..1e-5 rad/s, whose
    # switch is wider than the steps resolve: there measured |d chi| <= 2.2e-5 above 1e-3 rad/s, and the last
    # bounce below 1e-4 rad/s may be one impact more or a settled contact (one of the two cascades here)
    base, _ = _measure(bare_03)
    monkeypatch.setattr(bracket, "STEPS_PER_DURATION", 200)
    fine, _ = _measure(bare_03)
    assert 0 <= len(fine) - len(base) <= 2
    times = np.array([b.t for b in fine])
    for a in base:
        if a.v_before < 1e-4:
            continue
        k = int(np.argmin(np.abs(times - a.t)))     # the same impact: within 1e-8 s (found by its time, not by
        assert abs(times[k] - a.t) < 1e-8            # its rounding to 7 digits, which a 1e-10 s change can flip)
        b = fine[k]
        if a.v_before > 0.05:
            assert a.chi == pytest.approx(b.chi, abs=5e-7)
            assert a.duration == pytest.approx(b.duration, rel=1e-6)
        else:
            assert a.chi == pytest.approx(b.chi, abs=1e-4)


@pytest.fixture(scope="module")
def bare_001(paper):
    run = simulate(paper, {"chi": 0.01}, t_end=1.2, impacts=False)
    run.model = paper
    return run


def test_a_cascade_into_sticking_is_measured_from_the_samples(bare_001):
    # chi = 0.01: the first two cycles' cascades end pressed against the stopper within one output interval (force
    # at the window's last sample, where the run enters sticking; a slower cascade is handed to the rigid mode
    # before it gets there). Their chains (impacts, then a contact that settles) are vouched for by one plain pass
    # of the integrator and bracketed; nothing is refined (pinned, measured)
    assert len(bare_001.stick_switches) == 2 and not bare_001.handovers
    found, finder = _measure(bare_001)
    b = finder._brackets[0]
    assert b.rejected == {}
    assert finder.counts == {"bracketed": 4, "refined": 0}
    assert len(b.landing) == 2
    times = [im.t for im in found]
    assert times == sorted(times)


def test_a_broken_landing_check_falls_back_rather_than_reporting(bare_08, monkeypatch):
    # with an impossible landing tolerance every window is refused and refined: the result is still the
    # re-integration's, never a bracketed impact that failed its check
    monkeypatch.setattr(bracket, "LAND_ANGLE", -1.0)
    found, finder = _measure(bare_08)
    assert finder.counts == {"bracketed": 0, "refined": 13}
    assert finder._brackets[0].rejected == {"does not land on the run's next sample": 13}


def test_the_free_flight_removes_exactly_this_contact(paper):
    # M a = f + Q with Q = -T e (derive/contact.py): in contact, the scene's acceleration plus M^-1 e T is
    # the free flight's (the bracket builds it from the forcing; the two agree to round-off of the 1e8 terms)
    m = paper
    params = m.parameters({"chi": 0.8})
    integ = Integrator(m, params)
    b = bracket.Bracket(integ, integ.contacts[0], m.impact_duration(params.values), None, None)
    x = np.array([-0.5, -0.5 + 2e-8, 1.0, 2.0])           # 2e-8 rad into the stopper, closing
    p = list(params.vector)
    mass = np.array(m.function("mass_matrix")(x, p)).reshape(2, 2)
    e = integ.contacts[0].direction(x)
    torque = integ.contacts[0].torque(x)
    assert abs(torque) > 1e3
    a_ode = np.array(m.function("ode")(x, p)).ravel()[2:]
    a_free = a_ode + np.linalg.solve(mass, e) * torque
    h = 1e-9
    step = np.array(b._free_step(x, h)[0]).ravel()
    # one RK4 step of 1 ns with the free acceleration: the rates move by a_free h to O(h^2)
    assert np.allclose((step[2:] - x[2:]) / h, a_free, rtol=1e-6, atol=1e-3)
    assert not np.allclose(a_free, a_ode, rtol=1e-3)
