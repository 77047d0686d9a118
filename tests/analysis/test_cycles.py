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
