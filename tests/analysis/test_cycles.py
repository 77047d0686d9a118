"""Cycle detection and the paper's fits (eqs 22, 23) on synthetic data with known answers."""

import numpy as np
import pytest

from selfimpact import analysis
from selfimpact.analysis import fit


def test_stretched_exponential_recovers_table_1_like_parameters():
    t = np.linspace(0.3, 19.5, 26)
    y = 0.02574 * np.exp(-(t / 21.9) ** 0.59)
    f = fit.stretched_exponential(t, y)
    assert f.converged and f.r2 > 1 - 1e-12
    assert f["A"] == pytest.approx(0.02574, rel=1e-6)
    assert f["alpha"] == pytest.approx(21.9, rel=1e-5)
    assert f["beta"] == pytest.approx(0.59, rel=1e-5)


def test_exponential_chirp_recovers_table_2_like_parameters():
    t = np.linspace(0.4, 19.6, 26)
    w = 8.53 - 0.491 * np.exp(-t / 12.0)
    f = fit.exponential_chirp(t, w)
    assert f.converged
    assert (f["B"], f["C"], f["tau"]) == pytest.approx((8.53, 0.491, 12.0), rel=1e-6)


def test_no_decay_is_reported_as_not_converged():
    t = np.linspace(0.3, 19.5, 26)
    f = fit.stretched_exponential(t, np.full_like(t, 0.02))
    assert not f.converged


def test_cycles_of_a_known_signal():
    # H = A e^{-t/10} sin(2 pi t / 0.74): period 0.74 s, peaks decaying
    t = np.arange(0, 20, 1e-3)
    h = 0.02 * np.exp(-t / 10) * np.sin(2 * np.pi * t / 0.74)
    c = analysis.cycles(t, h)
    assert c.count == 26
    assert np.allclose(c.periods, 0.74, atol=1e-6)
    assert c.mean_period() == pytest.approx(0.74, abs=1e-6)
    assert np.allclose(c.peak_h, 0.02 * np.exp(-c.peak_t / 10), rtol=1e-3)


def test_cycles_start_at_upward_zero_crossings_of_h():
    # H = sin(2 pi (t - 0.13) / 0.74) on an irregular grid: up through zero at 0.13 + 0.74 n, down at
    # 0.13 + 0.37 + 0.74 n. Linear interpolation at a zero of a sine errs by O(h^3 w^3) ~ 1e-9 s here.
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 5000))
    h = np.sin(2 * np.pi * (t - 0.13) / 0.74)
    up = 0.13 + 0.74 * np.arange(0, 10)
    up = up[(up > t[0]) & (up < t[-1])]
    assert np.allclose(analysis.upward_crossings(t, h), up, atol=1e-7)
    c = analysis.cycles(t, h)
    assert np.allclose(c.starts, up, atol=1e-7)
    assert np.allclose(c.mid_t, 0.5 * (up[:-1] + up[1:]), atol=1e-7)
    assert np.allclose(c.omega, 2 * np.pi / 0.74, rtol=1e-6)
    # the envelope point of each cycle is its maximum, a quarter period after the start
    assert np.allclose(c.peak_t, up[:-1] + 0.74 / 4, atol=1e-4)


def test_envelope_points_are_refined_between_samples():
    # 20 ms samples of a 0.74 s sine: the best sample misses the peak by up to 10 ms and 3.6e-3 relative;
    # the parabola through the three samples around it lands within 1e-4 s and 1e-5 relative (measured
    # 2e-6 s, 3e-6)
    t = np.arange(0, 8, 0.02) + 0.007
    h = 0.02 * np.sin(2 * np.pi * t / 0.74)
    c = analysis.cycles(t, h)
    assert c.count == 9
    assert np.allclose(c.peak_t, c.starts[:-1] + 0.74 / 4, atol=1e-4)
    assert np.allclose(c.peak_h, 0.02, rtol=1e-5)


def test_mean_period_is_averaged_over_the_second_half_of_the_cycles():
    # cycles of known, different lengths: 6 cycles, the asymptotic zone is the last 3
    periods = np.array([0.80, 0.78, 0.76, 0.75, 0.745, 0.74])
    edges = np.concatenate([[0.1], 0.1 + np.cumsum(periods)])
    t = np.arange(0, edges[-1] + 0.2, 1e-4)
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(periods) - 1)
    phase = (t - edges[k]) / periods[k]
    h = np.where(t < edges[0], -np.sin(np.pi * t / edges[0]), np.sin(2 * np.pi * phase))
    c = analysis.cycles(t, h)
    assert np.allclose(c.starts, edges, atol=1e-6)
    assert np.allclose(c.periods, periods, atol=1e-6)
    assert c.mean_period() == pytest.approx(np.mean(periods[3:]), abs=1e-6)


def test_impacts_are_counted_in_the_cycle_they_fall_in():
    from selfimpact.runtime.result import Impact

    t = np.arange(3000) * 1e-3
    h = np.sin(2 * np.pi * (t - 0.1) / 0.74)
    up = [100, 840, 1580, 2320]                       # cycles start at these samples, where H is exactly 0
    h[up] = 0.0
    # 1 before, 4 in [0.1, 0.84), 3 in [0.84, 1.58) (one at its start), 2 in [1.58, 2.32), 1 after
    times = [0.05, 0.2, 0.3, 0.5, 0.83, t[840], 0.85, 1.0, 1.6, 2.31, 2.5]
    impacts = [Impact(t=ti, duration=2.7e-8, angles=(0.0, 0.0), v_before=1.0, v_after=-0.8, chi=0.8,
                      energy_lost=0.0, impulse=0.0, max_penetration=0.0) for ti in times]
    c = analysis.cycles(t, h, impacts)
    assert c.starts.tolist() == t[up].tolist()
    assert c.impacts.tolist() == [4, 3, 2]            # a cycle is [start, next start)


def _series():
    # 2 s at 1 ms: H a decaying 0.74 s sine (up through zero at 0.44, 1.18, 1.92 s); E falls at 50 mJ/s with two
    # bumps: +3 mJ over its running minimum by 0.32 s, +15 mJ by 1.1 s, each rising 0.15 mJ per sample at most
    t = np.arange(0, 2.0005, 1e-3)
    h = 0.02 * np.exp(-t / 5) * np.sin(2 * np.pi * (t + 0.3) / 0.74)
    e = 0.13 - 0.05 * t + np.interp(t, [0.3, 0.32, 0.34], [0, 0.004, 0]) + np.interp(t, [1.0, 1.1, 1.2], [0, 0.02, 0])
    return t, e, h


def test_summary_reports_the_largest_rise_of_energy_over_its_running_minimum():
    t, e, h = _series()
    s = analysis.summarise(t, e, h, [])
    assert s.max_energy_gain == pytest.approx(0.015, abs=1e-9)   # J, e(1.1) - e(1.0); not the largest step
    assert analysis.summarise(t, 0.13 - 0.05 * t, h, []).max_energy_gain == 0.0


def test_summary_fields_of_a_known_series():
    from selfimpact.runtime.result import Impact

    t, e, h = _series()
    impacts = [Impact(t=ti, duration=0.0, angles=(0.0, 0.0), v_before=1.0, v_after=-0.8, chi=0.8,
                      energy_lost=0.0, impulse=0.0, max_penetration=0.0) for ti in (0.2, 0.5, 0.9, 1.2, 1.5, 1.9)]
    s = analysis.summarise(t, e, h, impacts)
    assert s.cycles == 2 and s.impacts == 6 and s.impacts_per_cycle == [2, 3]
    assert s.mean_period == pytest.approx(0.74, abs=1e-6)
    assert s.energy_initial == 0.13 and s.energy_final == pytest.approx(0.13 - 0.05 * 2.0, abs=1e-12)
    assert s.momentum_final == h[-1]
    assert s.as_dict()["max_energy_gain"] == s.max_energy_gain
