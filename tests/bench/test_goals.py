"""The speed goals' building blocks: the hand-written reference integrates the scene's own equations, and every
goal row is printed with its target and whether it was met (speed itself is never asserted here)."""

from __future__ import annotations

import numpy as np
import pytest

from selfimpact.bench import goals
from selfimpact.runtime.integrate import Integrator
from selfimpact.runtime.model import Model


@pytest.mark.parametrize("scene, settings", [("paper", {"chi": 0.8}), ("leg3", {})])
def test_the_hand_written_script_integrates_the_runtimes_equations(scene, settings):
    # the same ODE and tolerances, one call against 0.5 s chunks (a restart at 0.5 s): the states at 0.6 s agree to
    # the integrators' error (measured 4.8e-8 on paper, 2.7e-8 on leg3, after their first impacts; bound 1e-6 rad,
    # rad/s), and the hand-written run's impulse quadrature is the runtime's (the contacts' switched torques; they
    # agree to 7 digits, bound 1e-3 relative)
    model = Model.load(scene)
    params = model.parameters(settings)
    hand = goals.handwritten(model, settings, 0.6, impulse=True)()
    run = Integrator(model, params).run(model.initial_state, 0.6)
    xf = np.array(hand["xf"])[:, -1]
    assert np.max(np.abs(xf - run.trajectory.x[-1])) < 1e-6
    qf = np.array(hand["qf"])[:, -1]
    assert qf.shape == (len(model.contact_specs),) and np.all(qf >= 0)
    assert np.allclose(qf, run.trajectory.impulse[-1], rtol=1e-3, atol=1e-9)
    assert np.any(qf > 1e-6)          # an impact happened in the window: the comparison means something


def test_every_goal_row_is_printed_with_its_target_and_verdict():
    rows = [{"goal": "a ratio", "value": 0.8, "target": "<= 1", "met": True},
            {"goal": "a time [s]", "value": 1.25, "target": "<= 1 s", "met": False},
            {"goal": "a bound", "value": float("nan"), "target": ">= 3", "met": None}]
    assert goals.table(rows) == ["| goal | measured | target | met |", "|---|---|---|---|",
                                 "| a ratio | 0.8 | <= 1 | yes |", "| a time [s] | 1.25 | <= 1 s | **no** |",
                                 "| a bound | - | >= 3 | n/a |"]


def test_the_cli_start_row_runs_the_command_and_judges_its_wall_time():
    (row,) = goals.cli_start(quick=True)
    assert row["goal"] == "selfimpact simulate paper --t-end 0.1, wall [s]" and row["target"] == "<= 0.5 s"
    assert 0 < row["value"] < 60 and row["met"] == (row["value"] <= 0.5)
    assert "(exit 0)" in row["detail"]


def test_the_goals_are_the_issues():
    assert goals.HAND_GOAL == 1.0 and goals.RIGID_GOAL == 2.0
    assert min(goals.CHIS) == 1e-3 and max(goals.CHIS) == 1.0 and {0.2, 0.3, 0.4, 0.5, 0.6} <= set(goals.CHIS)
