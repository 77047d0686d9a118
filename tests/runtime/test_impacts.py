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
