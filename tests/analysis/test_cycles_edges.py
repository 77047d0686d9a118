"""Edges of analysis/cycles.py: the coarsest sampling that still gives an envelope point, a peak at the ends of
the samples, envelope points before t = 1 s, and a run without the series the summary needs. Each expectation is
a count or an exact sample value."""

import importlib
from types import SimpleNamespace

import numpy as np
import pytest

from selfimpact import analysis

cy = importlib.import_module("selfimpact.analysis.cycles")   # the module (the package exports its function cycles)


def test_a_cycle_of_three_samples_still_has_its_envelope_point():
    # 0.74 s cycles sampled every 0.2 s: three or four samples inside each cycle
    t = np.arange(0.0, 8.0, 0.2) + 0.01
    h = np.sin(2 * np.pi * (t - 0.1) / 0.74)
    c = analysis.cycles(t, h)
    inside = [int(np.sum((t >= a) & (t < b))) for a, b in zip(c.starts[:-1], c.starts[1:])]
    assert 3 in inside and min(inside) >= 3
    assert len(c.peak_t) == c.count          # every cycle, the three-sample ones included


def test_two_samples_in_a_cycle_give_no_envelope_point():
    t = np.arange(0.0, 8.0, 0.3) + 0.01
    h = np.sin(2 * np.pi * (t - 0.1) / 0.74)
    c = analysis.cycles(t, h)
    inside = [int(np.sum((t >= a) & (t < b))) for a, b in zip(c.starts[:-1], c.starts[1:])]
    assert len(c.peak_t) == sum(n >= 3 for n in inside) < c.count


def test_a_peak_on_the_first_or_last_sample_is_that_sample():
    t = np.array([0.0, 0.1, 0.2, 0.3])
    y = np.array([5.0, 1.0, 2.0, 7.0])
    assert cy._parabola_peak(t, y, 0) == (0.0, 5.0)
    assert cy._parabola_peak(t, y, 3) == (0.3, 7.0)
    # inside, the parabola through three samples: y = 1 - (t - 0.1)^2 sampled at 0, 0.1, 0.2 peaks at (0.1, 1)
    t = np.array([0.0, 0.05, 0.2, 0.3])
    y = 1 - (t - 0.1) ** 2
    tp, yp = cy._parabola_peak(t, y, 1)
    assert tp == pytest.approx(0.1, abs=1e-12) and yp == pytest.approx(1.0, abs=1e-12)


def test_the_envelope_fit_takes_the_peaks_before_one_second():
    t = np.arange(0.0, 6.0, 1e-3)
    h = 0.02 * np.exp(-t / 10) * np.sin(2 * np.pi * (t - 0.05) / 0.74)
    c = analysis.cycles(t, h)
    assert np.sum(c.peak_t < 1.0) == 2
    f = analysis.envelope_fit(c)
    assert f.points == len(c.peak_t) == c.count == 8


def _run(names=("energy", "angular_momentum"), n=2000):
    t = np.arange(n) * 1e-3
    series = {"energy": 0.1 - 0.01 * t, "angular_momentum": np.sin(2 * np.pi * (t - 0.1) / 0.74)}
    return SimpleNamespace(trajectory=SimpleNamespace(t=t), series={k: series[k] for k in names}, impacts=[])


@pytest.mark.parametrize("names, n, none", [(("energy", "angular_momentum"), 2000, False),
                                            (("energy",), 2000, True), (("angular_momentum",), 2000, True),
                                            ((), 2000, True), (("energy", "angular_momentum"), 1, True),
                                            (("energy", "angular_momentum"), 2, False)])
def test_a_run_without_the_series_or_samples_has_no_summary(names, n, none):
    s = analysis.summarise_run(_run(names, n))
    assert (s is None) is none
    if s is not None and n > 1000:
        assert s.cycles == 2 and s.energy_initial == 0.1
