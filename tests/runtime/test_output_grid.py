"""The output grid never changes what a run measures: a coarse dt_out is taken from the measuring grid.

At dt_out = 0.25 s the paper's chi = 0.4 over 3 s measured 16 of its 56 impacts and passed: the sticking switch
looks at samples, the step budget is per sample interval and each compliant impact is bracketed between samples.
The simulators now run on whole parts of dt_out of at most 1e-3 s (``simulate.MEASURE_DT``).
"""

from __future__ import annotations

import numpy as np
import pytest

from selfimpact.runtime import Model, SolverOptions, simulate


@pytest.fixture(scope="module")
def paper():
    return Model.load("paper")


@pytest.mark.parametrize("mode", ["compliant", "rigid"])
def test_a_coarse_output_grid_measures_what_the_default_one_does(paper, mode):
    fine = simulate(paper, {"chi": 0.4}, t_end=3.0, mode=mode)
    coarse = simulate(paper, {"chi": 0.4}, t_end=3.0, mode=mode, options=SolverOptions(dt_out=0.25))
    assert coarse.dt_measure == fine.dt_measure == 1e-3
    # the same measuring grid: the same impacts, to the bit
    assert len(fine.impacts) > 40       # measured: 44 (the rigid mode's cascades end at the lock speed)
    assert [im.as_dict() for im in coarse.impacts] == [im.as_dict() for im in fine.impacts]
    assert coarse.verdict.as_dict() == fine.verdict.as_dict()
    # every output time of the coarse run, exactly t0 + i dt_out, holds the fine run's state there
    grid = np.arange(13) * 0.25
    assert set(grid) <= set(coarse.t)
    for t in grid[1:]:
        a, b = coarse.x[coarse.t == t], fine.x[np.isclose(fine.t, t, rtol=0, atol=1e-12)]
        assert a.shape == b.shape and np.array_equal(a, b)
    # off the output grid only the two sides of events and jumps remain
    off = coarse.t[~np.isin(coarse.t, grid)]
    assert len(off) == len(coarse.t) - len(grid) and set(off) <= set(fine.t)


def test_an_output_interval_not_a_multiple_of_the_measuring_one(paper):
    run = simulate(paper, {"chi": 0.8}, t_end=1.0, options=SolverOptions(dt_out=0.0025))
    assert run.dt_measure == pytest.approx(0.0025 / 3, rel=1e-15)
    on = np.isin(run.t, np.arange(401) * 0.0025)
    assert on.sum() == 401 and run.t[-1] == 1.0
    assert len(run.impacts) == 6 and run.verdict.status == "pass"
    assert run.metadata()["dt_measure_s"] == run.dt_measure


def test_the_default_grid_is_the_measuring_grid(paper):
    run = simulate(paper, {"chi": 0.8}, t_end=0.2)
    assert run.dt_measure == run.options.dt_out == 1e-3 and len(run.t) == 201
