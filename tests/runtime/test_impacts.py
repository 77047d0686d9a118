"""Impacts measured on a coarse grid against the restitution appendix (derived independently in SymPy)."""

import math

import numpy as np
import pytest

from selfimpact.analysis import summarise_run
from selfimpact.derive import geometry, restitution
from selfimpact.runtime.simulate import simulate

GEO = geometry.paper_geometry()
INERTIA = restitution.inertia_of(GEO)


@pytest.mark.parametrize("chi", [0.3, 0.6, 0.9])
def test_measured_restitution_and_duration_of_the_first_impacts(paper, chi):
    run = simulate(paper, {"chi": chi}, t_end=0.36)
    ref = restitution.report(GEO, 1e12, chi=chi)
    first = run.impacts[:3]
    assert len(first) >= 2 and first[0].t == pytest.approx(0.18761, abs=1e-4)  # free fall to the stopper
    for im in first:
        # issue bounds: 1 % on chi, 2 % on duration; measured agreement ~1e-4 and ~1e-6
        assert im.chi == pytest.approx(chi, rel=1e-2)
        assert im.duration == pytest.approx(ref.duration, rel=2e-2)
        # the kinetic energy of the reduced oscillator is what is lost: I (1 - chi^2) v^2 / 2
        lost = 0.5 * INERTIA * (1 - chi**2) * im.v_before**2
        assert im.energy_lost == pytest.approx(lost, rel=2e-3)
        # peak of the underdamped reduced oscillator delta = v/wd e^(-xi w0 t) sin(wd t)
        w0 = math.sqrt(1e12 / INERTIA)
        wd = w0 * math.sqrt(1 - ref.xi**2)
        tp = math.atan2(math.sqrt(1 - ref.xi**2), ref.xi) / wd
        peak = im.v_before / wd * math.exp(-ref.xi * w0 * tp) * math.sin(wd * tp)
        assert im.max_penetration == pytest.approx(peak, rel=2e-2)  # sampled at t_c / 50


def test_five_impacts_in_the_first_cycle_at_chi_08(run_08):
    # paper (section 3.1): five impacts per cycle for 0.7 < chi < 1
    times = np.array([im.t for im in run_08.impacts])
    assert np.sum(times < 0.7) == 5
    assert summarise_run(run_08).impacts_per_cycle[0] == 5


def test_angular_momentum_is_continuous_through_impacts(run_08):
    # the contact torque is internal; only gravity acts on H during the ~2.6e-8 s contact:
    # |dH| <= max gravity torque * duration = (m1 d1 + m2 (l1 + d2)) g * t_c ~ 5e-9 kg m^2/s,
    # against an impulse of ~1.7e-3 N m s that a wrong torque split would put into H
    bound = (0.1 * 0.05 + 0.1 * (0.1 + 0.05)) * 9.81 * run_08.nominal_duration
    assert len(run_08.impacts) == 13
    for im in run_08.impacts:
        assert abs(im.momentum_change) <= bound
        assert im.impulse > 1e-4


def test_finder_converges_with_the_sampling_density(paper, monkeypatch):
    from selfimpact.runtime import impacts

    base = simulate(paper, {"chi": 0.8}, t_end=0.3)
    monkeypatch.setattr(impacts, "DENSE", 200)
    fine = simulate(paper, {"chi": 0.8}, t_end=0.3)
    for a, b in zip(base.impacts, fine.impacts, strict=True):
        assert a.t == pytest.approx(b.t, abs=1e-12)
        assert a.chi == pytest.approx(b.chi, abs=1e-4)
        assert a.duration == pytest.approx(b.duration, rel=1e-5)


def test_energy_lost_by_the_impacts_accounts_for_the_drop_of_energy(run_08):
    # chi = 0.8, 2 s, 13 impacts and no sticking: between impacts E is conserved (rtol 1e-10), so the sum of
    # the measured losses is E(0) - E(2 s): measured agreement 1.2e-6 relative; bound 1e-5. Per impact, the
    # loss against E at the samples either side of it (1 ms apart): measured 2e-5 relative; bound 1e-4. The
    # elastic energy left when the adhesion cut opens (~3 % of a loss here) must be counted as lost.
    e, t = run_08.series["energy"], run_08.trajectory.t
    assert not run_08.switches and len(run_08.impacts) == 13
    drop = e[0] - e[-1]
    assert sum(im.energy_lost for im in run_08.impacts) == pytest.approx(drop, rel=1e-5)
    for im in run_08.impacts:
        k = int(np.searchsorted(t, im.t))
        assert t[k - 1] < im.t and t[k] > im.t + im.duration
        assert im.energy_lost == pytest.approx(e[k - 1] - e[k], rel=1e-4)


def test_impact_rates_and_restitution_have_their_signs(run_08):
    # v_before > 0 closes the gap, v_after < 0 opens it, chi_eff = -v_after / v_before in (0, 1]
    for im in run_08.impacts:
        assert im.v_before > 0 > im.v_after
        assert im.chi == pytest.approx(-im.v_after / im.v_before, rel=1e-15)
        assert im.duration > 0 and im.max_penetration > 0 and not im.sustained


def test_momentum_change_over_an_impact_is_the_gravity_impulse(run_08):
    # H about the hinge changes only by gravity's torque during the contact (the contact torque is internal):
    # H(end) - H(start) = -g (m1 d1 sin th1 + m2 (l1 sin th1 + d2 sin th2)) * duration, angles frozen over the
    # 2.6e-8 s. Measured agreement 1.5e-6 relative over the first impacts; bound 1e-4 (a sign, a torque split
    # or a missing term are all O(1))
    v = run_08.params.values
    for im in run_08.impacts:
        torque = -v["g"] * (v["m1"] * v["d1"] * math.sin(im.theta1)
                            + v["m2"] * (v["l1"] * math.sin(im.theta1) + v["d2"] * math.sin(im.theta2)))
        assert im.momentum_change == pytest.approx(torque * im.duration, rel=1e-4)
