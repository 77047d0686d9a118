"""paper/study.py on hand-made runs with known answers: the fitting windows start at the cycle they name, the
energy scan takes exactly the plain chi runs at the scan horizon, the cuts of a run keep what lies before the
cut, the plastic run's first and second losses are those of each cycle.

Every expectation is an exact index, count or time (a window moved by one cycle starts 0.74 s off), or a value
of a linear function sampled exactly, so the bounds are at rounding (1e-12)."""

from types import SimpleNamespace

import numpy as np
import pytest

from selfimpact.analysis import cycles
from selfimpact.paper import study
from selfimpact.runtime.result import Impact

PERIOD = 0.74


def _impact(t, energy_lost=0.0, theta1=0.0):
    return Impact(t=t, duration=2.7e-8, angles=(theta1, 0.0), v_before=1.0, v_after=-0.8, chi=0.8,
                  energy_lost=energy_lost, impulse=0.0, max_penetration=0.0)


def _run(horizon=8.0, impacts=(), energy=None, dt=1e-3):
    """H = sin(2 pi (t - 0.1) / 0.74): cycles start at 0.1 + 0.74 n; E = 1 - t / 100 unless given."""
    t = np.arange(0.0, horizon + dt / 2, dt)
    h = np.sin(2 * np.pi * (t - 0.1) / PERIOD)
    e = 1.0 - t / 100 if energy is None else energy(t)
    return SimpleNamespace(trajectory=SimpleNamespace(t=t, x=np.zeros((len(t), 4))),
                           series={"angular_momentum": h, "energy": e}, impacts=list(impacts))


def _cycles(n_impacts_per_cycle=(1, 2, 3, 4, 5, 6, 7, 8, 9, 10)):
    starts = 0.1 + PERIOD * np.arange(11)
    impacts = [_impact(a + 0.01 * (j + 1)) for a, n in zip(starts[:-1], n_impacts_per_cycle) for j in range(n)]
    run = _run(horizon=starts[-1] + 0.2, impacts=impacts)
    return cycles(run.trajectory.t, run.series["angular_momentum"], run.impacts)


def test_the_default_window_holds_every_complete_cycle():
    c = _cycles()
    assert c.count == 10
    w = study.window(c, "all cycles")
    assert np.array_equal(w.starts, c.starts) and np.array_equal(w.impacts, c.impacts)
    assert np.array_equal(w.peak_t, c.peak_t) and np.array_equal(w.periods, np.diff(c.starts))


@pytest.mark.parametrize("name, first", [("all cycles", 0), ("skip cycle 1", 1), ("2nd half", 5)])
def test_each_window_starts_at_the_cycle_it_names(name, first):
    c = _cycles()
    w = study.window(c, name)
    assert w.starts[0] == pytest.approx(0.1 + PERIOD * first, abs=1e-6)
    assert np.array_equal(w.starts, c.starts[first:]) and w.count == 10 - first
    # impacts per cycle: cycle k holds k + 1, so the window's first count says which cycle it starts at
    assert w.impacts.tolist() == list(range(first + 1, 11))
    # the envelope points are those of the window's cycles: one per cycle, inside it
    assert len(w.peak_t) == w.count and np.all(w.peak_t >= w.starts[0]) and np.all(w.peak_t < w.starts[-1])
    assert np.array_equal(w.peak_h, c.peak_h[first:])


def test_the_second_half_of_an_odd_count_starts_at_its_middle_cycle():
    c = _cycles((1, 2, 3, 4, 5, 6, 7, 8, 9, 10))
    odd = study.window(c, "skip cycle 1")       # 9 cycles
    assert study.window(odd, "2nd half").impacts.tolist() == [6, 7, 8, 9, 10]   # 9 // 2 = 4 cycles skipped


def test_a_window_with_fewer_than_two_starts_is_empty_and_an_unknown_one_refused():
    c = _cycles()
    short = study.window(study.window(c, "2nd half"), "2nd half")
    assert short.count == 3
    tiny = type(c)(c.starts[:1], np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, dtype=int))
    empty = study.window(tiny, "all cycles")
    assert empty.count == 0 and len(empty.peak_t) == 0 and len(empty.impacts) == 0
    with pytest.raises(ValueError, match="window 'first half': allowed all cycles, skip cycle 1, 2nd half"):
        study.window(c, "first half")


def test_cycles_upto_keeps_the_samples_and_impacts_before_the_cut():
    starts = 0.1 + PERIOD * np.arange(11)
    impacts = [_impact(a + 0.3) for a in starts[:-1]]
    run = _run(horizon=8.0, impacts=impacts)
    whole = study.cycles_upto(run)
    assert whole.count == 10 and np.array_equal(study.cycles_upto(run, 8.0).starts, whole.starts)
    assert np.array_equal(study.cycles_upto(run, 9.0).starts, whole.starts)     # beyond the run: all of it
    # cut at 3.85 s: the sixth start (0.1 + 0.74 * 5 = 3.8 s) is in, so 5 complete cycles; at 3.79 s it is not
    cut = study.cycles_upto(run, 3.85)
    assert cut.count == 5 and cut.starts[-1] == pytest.approx(3.8, abs=1e-6)
    assert cut.impacts.tolist() == [1] * 5
    cut = study.cycles_upto(run, 3.79)
    assert cut.count == 4
    # one more impact at 3.7 s belongs to the cycle [3.06, 3.8): counted once that cycle is complete
    run.impacts.append(_impact(3.7))
    assert study.cycles_upto(run, 3.75).impacts.tolist() == [1, 1, 1, 1]
    assert study.cycles_upto(run, 3.85).impacts.tolist() == [1, 1, 1, 1, 2]


def test_energy_at_interpolates_and_stops_at_the_runs_end():
    run = _run(horizon=8.0)
    assert study.energy_at(run, 2.5) == pytest.approx(1 - 0.025, abs=1e-12)
    assert study.energy_at(run, 2.5005) == pytest.approx(1 - 0.025005, abs=1e-12)
    assert study.energy_at(run, 50.0) == pytest.approx(1 - 0.08, abs=1e-12)
    assert study.horizon_of(run) == pytest.approx(8.0, abs=1e-12)


def _outcome(name, chi, t_end, *, mode="compliant", settings=None, x0=None, options=None, energy_end=None):
    energy = (lambda t: 1.0 - t / 100) if energy_end is None else (lambda t: 1.0 + (energy_end - 1.0) * t / t_end)
    job = SimpleNamespace(name=name, settings={"chi": chi} if settings is None else settings, t_end=t_end, mode=mode,
                          x0=x0, options=options or {})
    return name, SimpleNamespace(job=job, run=_run(horizon=t_end, energy=energy))


def test_the_energy_scan_takes_the_plain_chi_runs_at_the_grid_horizon():
    outcomes = dict([
        _outcome("grid chi=0.2", 0.2, 4.0, energy_end=0.5), _outcome("grid chi=0.5", 0.5, 4.0, energy_end=0.4),
        _outcome("chi=0.8", 0.8, 4.0, energy_end=0.3), _outcome("chi=0.9", 0.9, 20.0, energy_end=0.1),
        # left out: another mode, another setting, another start, options, a name outside the scan, too short
        _outcome("rigid chi=0.8", 0.7, 4.0, mode="rigid"), _outcome("r=1e8", 0.6, 4.0, settings={"chi": 0.6, "r": 1e8}),
        _outcome("fig10 second start", 0.65, 4.0, x0="same-energy"),
        _outcome("rtol=1e-8", 0.55, 4.0, options={"rtol": 1e-8}), _outcome("long chi=0.45", 0.45, 4.0),
        _outcome("chi=0.3", 0.3, 3.0),
    ])
    scan, horizon = study.energy_scan(outcomes)
    assert horizon == 4.0 and list(scan) == [0.2, 0.5, 0.8, 0.9]
    assert [v[0] for v in scan.values()] == pytest.approx([0.5, 0.4, 0.3, 1 - 0.9 * 4 / 20], abs=1e-12)
    assert scan[0.9][1] is outcomes["chi=0.9"].run
    # the horizon is the shortest grid run's
    outcomes.update(dict([_outcome("grid chi=0.1", 0.1, 2.0, energy_end=0.6)]))
    scan, horizon = study.energy_scan(outcomes)
    assert horizon == 2.0 and 0.3 in scan and scan[0.1][0] == pytest.approx(0.6, abs=1e-12)


def test_long_run_prefers_the_papers_horizon():
    runs = {"chi=0.8": "short", "long chi=0.8": "long", "chi=0": "plastic", "chi=0.7": "short 0.7"}
    assert study.long_run(runs, 0.8) == "long" and study.long_run(runs, 0.7) == "short 0.7"
    assert study.long_run(runs, 0) == "plastic"


def test_plastic_cycles_give_each_cycles_first_and_second_losses():
    starts = 0.1 + PERIOD * np.arange(6)
    impacts = []
    for k, a in enumerate(starts[:-1]):
        n = (2, 1, 3, 0, 2)[k]
        impacts += [_impact(a + 0.05 + 0.1 * j, energy_lost=10.0 * (k + 1) + j) for j in range(n)]
    run = _run(horizon=starts[-1] + 0.2, impacts=impacts)
    c, first, second = study.plastic_cycles(run)
    assert c.count == 5
    assert np.array_equal(first, [10.0, 20.0, 30.0, np.nan, 50.0], equal_nan=True)
    assert np.array_equal(second, [11.0, np.nan, 31.0, np.nan, 51.0], equal_nan=True)


def test_the_scan_leaves_out_runs_named_like_it_but_not_plain():
    # named like scan runs, but another mode, another setting, another start or solver options: not in the scan
    outcomes = dict([
        _outcome("grid chi=0.2", 0.2, 4.0, energy_end=0.5),
        _outcome("grid chi=0.3", 0.3, 4.0, mode="rigid"),
        _outcome("chi=0.4", 0.4, 4.0, settings={"chi": 0.4, "r": 1e8}),
        _outcome("grid chi=0.6", 0.6, 4.0, x0=(0.0, 0.0, 0.0, 0.0)),
        _outcome("chi=0.7", 0.7, 4.0, options={"rtol": 1e-8}),
    ])
    scan, horizon = study.energy_scan(outcomes)
    assert horizon == 4.0 and list(scan) == [0.2]


def test_an_impact_on_a_cycle_start_belongs_to_the_cycle_it_starts():
    run = _run(horizon=4.0)
    c = cycles(run.trajectory.t, run.series["angular_momentum"])
    # cycle 0 holds one impact; the next impact sits exactly on cycle 1's start
    run.impacts = [_impact(c.starts[0] + 0.1, energy_lost=1.0), _impact(c.starts[1], energy_lost=2.0),
                   _impact(c.starts[1] + 0.1, energy_lost=3.0)]
    _, first, second = study.plastic_cycles(run)
    assert np.array_equal(first[:2], [1.0, 2.0]) and np.isnan(second[0]) and second[1] == 3.0


def test_a_cut_between_the_last_two_samples_leaves_out_the_last():
    # the last up-crossing lies between the last two samples: a cut just before the last sample has one cycle less
    dt = 1e-3
    t = np.arange(0, 2322) * dt                          # up through zero at 0.1005 + 0.74 n: the last at 2.3205 s
    h = np.sin(2 * np.pi * (t - 0.1005) / PERIOD)
    assert h[-2] < 0 <= h[-1]
    run = SimpleNamespace(trajectory=SimpleNamespace(t=t), series={"angular_momentum": h, "energy": 0 * t}, impacts=[])
    assert study.cycles_upto(run).count == 3
    assert study.cycles_upto(run, t[-2] + dt / 2).count == 2
    assert study.cycles_upto(run, t[-1]).count == 3
