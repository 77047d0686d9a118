"""CVODES and IDAS on the paper's scene: energy conservation, agreement, failures that say where."""

import numpy as np
import pytest

from selfimpact.analysis import summarise_run
from selfimpact.runtime.integrate import Integrator, SolverOptions
from selfimpact.runtime.result import IntegrationError
from selfimpact.runtime.simulate import SimulationError, simulate

OFF_STOPPER = (-1.0, -1.2, 0.0, 0.0)  # IDAS cannot start resting on the stopper with c = 0 (test below)


@pytest.mark.parametrize("solver, rtol, bound", [
    # measured max |E - E0| / |E0| over 20 s: idas 3.2e-7 at rtol 1e-10 (idas does not improve at 1e-12: 3.1e-7,
    # and takes 4x longer); cvodes at rtol 1e-12 1.9e-8 .. 7.2e-8 over starts 1e-15 .. 3e-15 rad apart (the
    # value follows the trajectory's impacts, not the formulation: the same spread with the accelerations by
    # Cramer's rule and by the LDL^T factor). Bounds: 2x (cvodes) and 3x (idas) the largest measurement.
    ("cvodes", 1e-12, 1.5e-7),
    ("idas", 1e-10, 1e-6),
])
def test_elastic_energy_drift_over_20_s(paper, solver, rtol, bound):
    run = simulate(paper, {"chi": 1.0}, t_end=20.0, x0=OFF_STOPPER, impacts=False,
                   options=SolverOptions(solver=solver, rtol=rtol, atol=rtol * 1e-2))
    energy = run.series["energy"]
    assert summarise_run(run).cycles >= 20 and run.trajectory.stats["nsteps"] > 0
    drift = np.max(np.abs(energy - energy[0])) / abs(energy[0])
    assert drift < bound


def test_elastic_from_the_paper_start_with_cvodes(paper):
    # the paper's own initial condition lies on the stopper; cvodes leaves it (measured drift 2.6e-8)
    run = simulate(paper, {"chi": 1.0}, t_end=20.0, impacts=False,
                   options=SolverOptions(rtol=1e-12, atol=1e-14))
    energy = run.series["energy"]
    assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) < 1e-7


def test_cvodes_and_idas_agree_at_2_s(run_08, run_08_idas):
    # both at rtol 1e-10 through 13 impacts; measured difference 2e-7 (rates), 1e-8 (angles)
    a, b = run_08.trajectory, run_08_idas.trajectory
    assert np.allclose(a.t, b.t)
    assert np.max(np.abs(a.x[-1] - b.x[-1])) < 1e-5
    assert abs(run_08.series["energy"][-1] - run_08_idas.series["energy"][-1]) < 1e-8  # J (E ~ 0.13 J)


def test_a_failed_integration_says_where_and_keeps_the_partial_run(paper):
    # 50 steps per 1 ms output interval are not enough to cross the first impact (t = 0.1876 s)
    params = paper.parameters({"chi": 0.8})
    integ = Integrator(paper, params, SolverOptions(max_num_steps=50))
    with pytest.raises(IntegrationError) as info:
        integ.run(paper.initial_state, 1.0)
    f, part = info.value.failure, info.value.partial
    assert 0.18 < f.t < 0.1877 <= f.t_next + 1e-3
    assert "CV_TOO_MUCH_WORK" in f.reason and "stopped at t = 0.187" in f.reason
    assert part.t[-1] == pytest.approx(f.t) and np.array_equal(part.x[-1], f.x)
    assert len(part.t) == round(f.t / 1e-3) + 1 and np.all(np.isfinite(part.x))
    assert "between t = " in str(info.value) and "last good state" in str(info.value)
    with pytest.raises(SimulationError) as info:
        simulate(paper, {"chi": 0.8}, t_end=1.0, options=SolverOptions(max_num_steps=50))
    assert summarise_run(info.value.run) is not None and info.value.run.trajectory.t[-1] == pytest.approx(f.t)


def test_idas_resting_on_the_stopper_with_c_0_fails_with_the_reason(paper):
    integ = Integrator(paper, paper.parameters({"chi": 1.0}), SolverOptions(solver="idas", max_num_steps=2000))
    with pytest.raises(IntegrationError, match="IDA_TOO_MUCH_WORK.*ping-pongs.*--solver cvodes"):
        integ.run(paper.initial_state, 0.01)


@pytest.mark.parametrize("change, key", [
    ({"solver": "rk4"}, "solver"), ({"rtol": 0.0}, "rtol"), ({"atol": float("nan")}, "atol"),
    ({"max_order": 7}, "max_order"), ({"linear_solver": "magic"}, "linear_solver"),
    ({"method": "adams", "solver": "idas"}, "method"), ({"dt_out": -1.0}, "dt_out"),
    ({"max_num_steps": 0}, "max_num_steps"), ({"max_step": 0.0}, "max_step"),
])
def test_bad_solver_options_are_named(change, key):
    from selfimpact.runtime.model import SettingError

    with pytest.raises(SettingError, match=f"solver option {key} = "):
        SolverOptions(**change).check()


def test_the_bdf_order_cap_reaches_the_solver(paper):
    # 0.2 s through the first impact (t = 0.1876 s) at k = 1e12, chi = 0.8: measured 656 steps at order 5,
    # 19,569 at order 2 (30x; the 2 s stress case: 7,400 vs 237,407). An order cap that is not passed to
    # CVODES gives equal counts; bound: 5x.
    params = paper.parameters({"chi": 0.8})
    steps = {order: Integrator(paper, params, SolverOptions(max_order=order)).run(paper.initial_state, 0.2)
             .trajectory.stats["nsteps"] for order in (5, 2)}
    assert steps[2] > 5 * steps[5] > 0, steps


def test_the_step_bound_reaches_the_solver(paper):
    # 0.1 s of free fall (no impact before 0.1876 s): measured 193 steps unbounded at rtol 1e-10; a bound of
    # 1e-4 s needs at least 1000
    params = paper.parameters({"chi": 0.8})
    free = Integrator(paper, params).run(paper.initial_state, 0.1).trajectory.stats["nsteps"]
    bounded = Integrator(paper, params, SolverOptions(max_step=1e-4)).run(paper.initial_state, 0.1)
    assert free < 500 and bounded.trajectory.stats["nsteps"] >= 1000


def test_the_tolerances_reach_the_solver(paper):
    # rtol 1e-6 against the default 1e-10 over the same 0.1 s of free fall: measured 84 and 194 steps; bound 1.5x
    params = paper.parameters({"chi": 0.8})
    tight = Integrator(paper, params).run(paper.initial_state, 0.1).trajectory.stats["nsteps"]
    loose = Integrator(paper, params, SolverOptions(rtol=1e-6, atol=1e-8)).run(paper.initial_state, 0.1)
    assert loose.trajectory.stats["nsteps"] * 1.5 < tight
