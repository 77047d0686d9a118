"""The event-driven rigid-impact mode against the compliant model and against Newton's law."""

import math

import numpy as np
import pytest

from selfimpact.analysis import summarise_run
from selfimpact.derive import geometry, restitution
from selfimpact.runtime.plant import Plant

INERTIA = restitution.inertia_of(geometry.paper_geometry())


def test_rigid_and_compliant_agree_over_2_s(run_08, rigid_08):
    # k = 1e12 vs k -> infinity. Measured: impact times within 3e-7 s, energy lost per impact within
    # 3e-8 J; bounds 2e-6 s and 1e-6 J (impact time errors grow from one impact to the next)
    a, b = run_08.impacts, rigid_08.impacts
    assert len(a) == len(b) == 13
    for x, y in zip(a, b):
        assert abs(x.t - y.t) < 2e-6
        assert abs(x.energy_lost - y.energy_lost) < 1e-6
        assert y.chi == pytest.approx(0.8, abs=1e-12)
    ea, eb = run_08.series["energy"][-1], rigid_08.series["energy"][-1]
    assert abs(ea - eb) < 1e-6 * abs(ea)


def test_impact_map_follows_newton_and_keeps_angular_momentum(paper):
    params = paper.parameters({"chi": 0.8})
    mech = Plant(paper, params).mechanics
    rng = np.random.default_rng(4)
    for _ in range(20):
        th = rng.uniform(-2, 2)
        x = np.array([th, th, rng.uniform(-5, 5), 0.0])
        x[3] = x[2] + rng.uniform(0.1, 20)   # closing
        for chi in (0.0, 0.3, 0.8, 1.0):
            xp, impulses = mech.impact(x, [0], [chi])
            impulse = impulses[0]
            v, vp = x[3] - x[2], xp[3] - xp[2]
            assert vp == pytest.approx(-chi * v, abs=1e-12 * v)
            assert mech.momentum(xp) == pytest.approx(mech.momentum(x), abs=1e-15)
            lost = mech.energy(x) - mech.energy(xp)
            assert lost == pytest.approx(0.5 * INERTIA * (1 - chi**2) * v * v, rel=1e-10, abs=1e-15)
            assert impulse == pytest.approx((1 + chi) * INERTIA * v, rel=1e-12)


def test_rigid_sticking_at_low_chi_never_gains_energy(paper):
    from selfimpact.runtime.simulate import simulate

    run = simulate(paper, {"chi": 0.4}, t_end=3.0, mode="rigid")
    sticks = [p for p in run.phases if p.mode == "stick"]
    assert len(sticks) >= 3                      # one sticking phase per swing
    for p in run.phases:
        assert p.energy1 <= p.energy0 + 1e-9     # J; measured drift within a phase <= 2e-10
    for im in run.impacts:
        assert im.energy_lost >= 0
    energy = run.series["energy"]
    assert np.all(np.diff(energy) < 1e-9)
    # separation where the sticking torque changes sign: at each stick end it is ~0
    locked = Plant(paper, paper.parameters({"chi": 0.4})).mechanics.locked((0,))
    t = run.trajectory.t
    for p in sticks:
        if p.t1 < 3.0 - 1e-9:
            k = np.nonzero(np.isclose(t, p.t1, rtol=0, atol=1e-15))[0][0]
            torque = float(locked.multipliers(run.trajectory.x[k]))
            assert abs(torque) < 1e-9          # N m (the stopper carries ~1e-2 N m while sticking)
    assert math.isfinite(summarise_run(run).energy_final)
