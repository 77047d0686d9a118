"""The Poincaré section and the attractor classification (analysis.attractor): on constructed runs whose answer
is known (a period-k section, an invariant circle, a random cloud, a drift, rest, sticking, a whirling joint) at
both sides of the tolerances, and on short real runs of the paper's scene."""

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from selfimpact.analysis import attractor as at

GOLDEN = (math.sqrt(5) - 1) / 2
DT = 1e-3


def fake(theta, omega, *, cycles=40, phases=(), gap=None, t_end=None):
    """A run whose H = sin(2 pi t) crosses zero upwards at t = 1, 2, ... (the section's times) and whose state is
    theta(t), omega(t) for the upper link and half / a third of them for the lower one."""
    t = np.arange(0.0, cycles + DT / 2, DT)
    h = np.sin(2 * np.pi * t - 1e-9)
    th, om = theta(t), omega(t)
    x = np.stack([th, 0.5 * th, om, 0.3 * om], axis=1)
    series = {"angular_momentum": h, "energy": -0.1 + 0 * t}
    if gap is not None:
        series["gap"] = gap(t)
    return NS(trajectory=NS(t=t, x=x), series=series, phases=list(phases), t_end=t[-1] if t_end is None else t_end)


def swing(t):
    return 0.3 * np.sin(2 * np.pi * t)


def period(k, jitter=0.0, seed=0):
    """theta and omega whose values at the integers repeat every k crossings (+ a relative jitter)."""
    rng = np.random.default_rng(seed)
    levels = rng.uniform(-1, 1, size=(2, k))
    noise = jitter * rng.uniform(-1, 1, size=(2, 200))

    def at_int(row):
        return lambda t: np.interp(t, np.arange(200), levels[row][np.arange(200) % k] + noise[row])

    return (lambda t: swing(t) + 0.2 * at_int(0)(t)), (lambda t: 2 * np.cos(2 * np.pi * t) + at_int(1)(t))


def test_the_section_is_the_state_at_each_upward_crossing_of_h():
    run = fake(lambda t: 0.1 * t, lambda t: 1 + 0 * t, cycles=10)
    s = at.section_of(run, 0.5)
    np.testing.assert_allclose(s.t, np.arange(5, 10), atol=1e-9)   # t = 5 .. 9 s (the one at 10 s is past the samples)
    np.testing.assert_allclose(s.coordinate("theta1"), 0.1 * s.t, atol=1e-12)  # linear: interpolated exactly
    np.testing.assert_allclose(s.coordinate("knee"), -0.05 * s.t, atol=1e-12)
    np.testing.assert_allclose(s.coordinate("knee_rate"), -0.7, atol=1e-12)
    assert s.t_from == pytest.approx(5.0) and s.t_to == pytest.approx(10.0)
    with pytest.raises(KeyError, match="allowed theta1..theta2"):
        s.coordinate("theta3")


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_a_period_k_section_is_period_k_not_a_divisor_or_a_multiple(k):
    a = at.classify(fake(*period(k), cycles=60))
    assert (a.kind, a.period) == ("period", k) and a.mismatch < 1e-9 and a.points == 30


def test_the_recurrence_tolerance_is_relative_to_the_range_and_decides_at_both_sides():
    run = fake(*period(2, jitter=3e-4), cycles=60)
    assert at.classify(run, tolerance=3e-3).period == 2
    loose = at.classify(run, tolerance=1e-4)
    assert loose.kind != "period" and loose.period is None and 1e-4 < loose.mismatch < 3e-3


def test_a_period_longer_than_max_period_is_not_called_periodic():
    run = fake(*period(7), cycles=60)
    assert at.classify(run, max_period=6).kind != "period"
    assert at.classify(run, max_period=7).period == 7


def test_an_invariant_circle_is_quasi_periodic_and_a_random_cloud_is_chaotic():
    circle = fake(lambda t: swing(t) + 0.2 * np.cos(2 * np.pi * GOLDEN * t),
                  lambda t: 2 * np.cos(2 * np.pi * t) + np.sin(2 * np.pi * GOLDEN * t), cycles=60)
    q = at.classify(circle)
    assert q.kind == "quasi-periodic" and q.rotation >= 0.9 and q.period is None
    rng = np.random.default_rng(3)
    cloud = rng.standard_normal((2, 100))
    noise = fake(lambda t: swing(t) + 0.2 * np.interp(t, np.arange(100), cloud[0]),
                 lambda t: 2 * np.cos(2 * np.pi * t) + np.interp(t, np.arange(100), cloud[1]), cycles=60)
    c = at.classify(noise)
    assert c.kind == "chaotic" and c.rotation < 0.5 and c.lyapunov is None and "no Lyapunov" in c.note


def test_an_irregular_section_that_still_loses_energy_is_a_transient_not_chaos():
    rng = np.random.default_rng(3)
    cloud = rng.standard_normal((2, 100))
    run = fake(lambda t: swing(t) + 0.2 * np.interp(t, np.arange(100), cloud[0]),
               lambda t: 2 * np.cos(2 * np.pi * t) + np.interp(t, np.arange(100), cloud[1]), cycles=60)
    t = run.trajectory.t
    run.series["energy"] = -0.1 - 0.01 * t / 60                 # half of the losses in the window (30 .. 60 s)
    a = at.classify(run)
    assert a.kind == "transient" and "50% of the run's losses" in a.note and a.energy_change == pytest.approx(-0.005)
    assert at.classify(run, energy_tolerance=0.6).kind == "chaotic"
    run.series["energy"] = -0.1 - 1e-9 * t / 60                 # below the integration's floor (1e-6 of 0.1 J)
    assert at.classify(run).kind == "chaotic"


def test_a_drifting_section_is_a_transient_not_chaos_or_a_circle():
    run = fake(lambda t: 0.3 * np.exp(-t / 20) * np.sin(2 * np.pi * t) + 0.2 * np.exp(-t / 30),
               lambda t: 2 * np.exp(-t / 20) * np.cos(2 * np.pi * t) + np.exp(-t / 25), cycles=60)
    a = at.classify(run)
    assert a.kind == "transient" and a.drift > 0.95


def test_rest_sticking_escaped_and_too_short():
    assert at.classify(fake(lambda t: 0 * t, lambda t: 1e-4 * np.sin(t))).kind == "rest"
    assert at.classify(fake(lambda t: 0 * t, lambda t: 1e-4 * np.sin(t)), rest_rate=1e-5).kind != "rest"
    locked = [NS(mode="stick", t0=15.0, t1=40.0)]
    s = at.classify(fake(*period(1), phases=locked))
    assert (s.kind, s.period) == ("sticking", 1) and s.stick_fraction == pytest.approx(1.0)   # window 20 .. 40 s
    half = [NS(mode="rigid-stick", t0=30.0, t1=40.0)]
    assert at.classify(fake(*period(1), phases=half)).kind == "period"
    assert at.classify(fake(*period(1), phases=half), stick_fraction=0.5).kind == "sticking"
    wrapped = at.classify(fake(*period(1), gap=lambda t: -0.7 * t))    # -28 rad by the end: turned open
    assert wrapped.kind == "escaped"
    assert at.classify(fake(*period(1), gap=lambda t: -0.1 * t)).kind == "period"   # -4 rad: not a full turn
    few = at.classify(fake(*period(7), cycles=12))
    assert few.kind == "unclassified" and "too few" in few.note and few.points == 6
    stopped = at.classify(fake(*period(1), t_end=80.0))
    assert stopped.kind == "unclassified" and "before its horizon" in stopped.note
    with pytest.raises(ValueError, match="transient = 1"):
        at.classify(fake(*period(1)), transient=1.0)


def test_the_largest_lyapunov_estimate_reads_an_exponential_separation():
    t = np.arange(1.0, 30.0)
    x = np.zeros((len(t), 4))
    for lam in (0.5, 2.0):
        d = 1e-8 * np.exp(lam * t)
        b = at.Section(t, x + d[:, None] / 2, 0, 30)
        est, growth = at.largest_lyapunov(at.Section(t, x, 0, 30), b, np.ones(4))
        assert est == pytest.approx(lam, rel=1e-9)   # fitted up to the first separation above 1e-2
        assert 1e-2 / 1e-8 / math.exp(lam) < growth <= 1e-2 / 1e-8 * math.exp(lam)


def test_the_twin_start_keeps_every_joint_angle():
    x = at.twin_start([-1.0, -1.0, 0.0, 0.0])
    assert x[1] - x[0] == 0.0 and x[0] == -1.0 + at.TWIN_OFFSET and x[2:] == [0.0, 0.0]


# -- real runs of the paper's scene ----------------------------------------------------------------------------

SETTINGS = {"chi": 0.8, "k": 1e12, "r": 1e10}


def test_real_runs_at_rest_and_whirling():
    from selfimpact.runtime import simulate

    rest = at.classify(simulate("paper", SETTINGS, t_end=1.0, x0=[0, 0, 0, 0]))
    assert rest.kind == "rest" and rest.points == 0
    whirl = at.classify(simulate("paper", SETTINGS, t_end=2.0, x0=[0, -1, 30, -60]))
    assert whirl.kind == "escaped"


def test_a_real_dissipative_run_is_a_transient_and_the_elastic_one_chaotic_by_its_twin():
    from selfimpact.runtime import simulate

    x0 = [-1.0, -1.0, 0.0, 0.0]
    decaying = at.classify(simulate("paper", SETTINGS, t_end=20.0, x0=x0))
    assert decaying.kind == "transient" and decaying.energy_change < 0 and decaying.points >= 12
    elastic = {**SETTINGS, "chi": 1.0}
    run = simulate("paper", elastic, t_end=20.0, x0=x0)
    twin = simulate("paper", elastic, t_end=20.0, x0=at.twin_start(x0))
    a = at.classify(run, twin=twin)
    assert a.kind == "chaotic" and a.lyapunov > 0.3 and "Lyapunov" in a.note   # 0.75 1/s measured
