"""An infeasible torque bound named fast (control/ocp.py ``_Problem.diagnose``): the bounded solve reports
IPOPT's status, and the diagnosis solves again without the bound, first within the tuned 0.5 N m (the tuned
problem itself, 74 iterations), so the torque it names is the tuned optimum's.

About 4 s: the tuned swing (N = 25, ~1 s) and the infeasible one (~3 s: 204 iterations to
Infeasible_Problem_Detected and the tuned solve again).
"""

import re

import numpy as np
import pytest

from selfimpact.control import ocp
from selfimpact.runtime import Model


@pytest.fixture(scope="module")
def swing_model():
    return Model.load("swing")


@pytest.fixture(scope="module")
def tuned(swing_model):
    return ocp.swing(swing_model, N=25)


@pytest.fixture(scope="module")
def weak(swing_model):
    """0.03 N m: the least peak torque that swings this leg to the target in 0.5 s is 0.0645 N m (measured by
    minimising the peak), so no solution exists."""
    return ocp.swing(swing_model, N=25, u_max=0.03)


def test_an_infeasible_torque_bound_is_named(weak):
    assert not weak.success and weak.status == "Infeasible_Problem_Detected" and weak.binding == "torque bound"
    assert weak.message.startswith("Infeasible_Problem_Detected: infeasible; the binding constraint is the torque "
                                   "bound: without it the problem solves, its torque peaking at ")
    assert "against the bound 0.03 N m: raise u_max or lengthen T" in weak.message
    # the last iterate breaks something (here the bound itself and the dynamics), and says so
    assert "violated at the returned point: " in weak.message and max(weak.violations.values()) > 1e-3
    assert weak.nonfinite_evaluations >= 0 and weak.settings["u_max"] == 0.03


def test_the_named_torque_is_the_tuned_problems_optimum(weak, tuned):
    # the relaxed solve ran within the tuned 0.5 N m, which its optimum does not reach: the same NLP as the tuned
    # swing, so the same optimum to the last digit printed (without any bound IPOPT took 690 iterations, 8 s,
    # to another optimum)
    peak = float(re.search(r"its torque peaking at ([0-9.]+) N m", weak.message).group(1))
    assert tuned.success and np.max(np.abs(tuned.u)) < 0.5
    assert peak == pytest.approx(np.max(np.abs(tuned.u)), rel=1e-3) and peak > 0.03


def test_a_feasible_bound_below_the_tuned_one_still_solves(swing_model, tuned):
    # 0.1 N m is above the least peak (0.0645) and below the tuned optimum's (0.107): the bound binds and holds
    res = ocp.swing(swing_model, N=25, u_max=0.1)
    assert res.success and res.binding is None and res.violations["torque bound"] < 1e-8
    assert np.max(np.abs(res.u)) == pytest.approx(0.1, abs=1e-7) and res.cost > tuned.cost
