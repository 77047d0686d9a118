"""The swing problem's scaled defaults, end conditions and infeasibility report (control/ocp.py), on the
shipped ``swing`` scene and on a human leg (thigh 7 kg, 0.43 m; shank 3.5 kg, 0.45 m; stopper at 0.05 rad)
generated into a temporary folder."""

import math
import re

import numpy as np
import pytest

from selfimpact.control import ocp
from selfimpact.derive import emit, scene
from selfimpact.runtime.model import Model

# slow: about 15 s of IPOPT solves on a human-leg scene
pytestmark = pytest.mark.slow

LEG = """\
name = "leg"
description = "A human leg with a hip torque."
targets = ["casadi"]
free = ["chi", "k", "r"]
inputs = ["hip"]
outputs = ["energy", "angular_momentum", "contact_torque", "knee_angle", "penetration"]

[geometry]
upper = { mass = 7.0, length = 0.43 }
lower = { mass = 3.5, length = 0.45 }
stopper_angle = 0.05

[contact]
k = 1e12
chi = 0.8
r = 1e10

[initial]
state = [-0.6, -0.55, 0.0, 0.0]
t_end = 2.0
"""


@pytest.fixture(scope="module")
def leg(tmp_path_factory):
    root = tmp_path_factory.mktemp("leg")
    (root / "leg.toml").write_text(LEG)
    return Model.load(emit.write(scene.load(root / "leg.toml"), out_root=root / "generated"))


def test_defaults_on_the_swing_scene_are_the_tuned_values():
    d = ocp.defaults(Model.load("swing"))
    assert d["T"] == pytest.approx(0.5, rel=1e-12) and d["u_max"] == pytest.approx(0.5, rel=1e-12)
    assert d["k"] == pytest.approx(10.0, rel=1e-12) and d["r"] == 1e3


def test_defaults_scale_with_the_leg(leg):
    s = ocp.scales(leg)
    assert s.torque == pytest.approx(9.81 * (7 * 0.215 + 3.5 * (0.43 + 0.225)), rel=1e-12)   # 37.25 N m
    assert s.time == pytest.approx(math.sqrt(0.88 / 9.81), rel=1e-12)
    d = ocp.defaults(leg)
    assert d["T"] == pytest.approx(0.5 * math.sqrt(0.88 / 0.2), rel=1e-12)                 # 1.049 s
    assert d["u_max"] == pytest.approx(0.5 * s.torque / ocp.REFERENCE.torque, rel=1e-12)    # 94.9 N m
    # the NLP's contact keeps omega0 T of the reference (impact resolved by as many RK4 substeps)
    ref = math.sqrt(10.0 / ocp.REFERENCE.inertia) * 0.5
    assert math.sqrt(d["k"] / s.inertia) * d["T"] == pytest.approx(ref, rel=1e-12)


def test_the_human_leg_swings_with_the_scaled_defaults(leg):
    res = ocp.swing(leg, N=25)
    # measured: Solve_Succeeded in 110 iterations, cost 91.15 N^2 m^2 s, max |u| 14.7 N m of 94.9 (the tutorial's)
    assert res.success and res.status == "Solve_Succeeded" and res.binding is None
    assert res.defect < 1e-8 and max(res.violations.values()) < 1e-8
    assert np.max(np.abs(res.u)) <= res.settings["u_max"] + 1e-8
    xT = res.x[-1]
    assert abs(xT[0] - 0.8) < 1e-8 and abs(xT[1] - xT[0] - 0.05) < 1e-8 and np.max(np.abs(xT[2:])) < 1e-8
    assert res.contact_nodes >= 1
    assert res.cost == pytest.approx(91.15, rel=0.02)


def test_a_too_small_torque_bound_is_named_as_binding(leg):
    res = ocp.swing(leg, N=25, u_max=5.0)
    # measured: Infeasible_Problem_Detected in 4.4 s (56 s before the ode's parameters were folded); |u| = 5 N m
    # on the returned point, theta1(T) 0.3 rad short; solved again without the bound (within the tuned 94.9 N m,
    # which it does not reach: the tuned problem itself), the swing's torque peaks at 14.7 N m
    assert not res.success and res.status == "Infeasible_Problem_Detected"
    assert res.binding == "torque bound"
    assert res.violations["torque bound"] < 1e-6 and res.violations["end angle"] > 0.1
    assert "binding constraint is the torque bound" in res.message and "raise u_max" in res.message
    peak = float(re.search(r"its torque peaking at ([0-9.]+) N m against the bound 5 N m", res.message).group(1))
    assert 5.0 < peak < ocp.defaults(leg)["u_max"] and peak == pytest.approx(14.7, rel=0.05)
    tuned = ocp.swing(leg, N=25)
    assert peak == pytest.approx(np.max(np.abs(tuned.u)), rel=1e-3)


def test_end_conditions_are_arguments():
    model = Model.load("swing")
    # IPOPT's path on the free-end problem is sensitive to rounding: with the accelerations by Cramer's rule
    # N = 24, 25, 26 converged; by the LDL^T factor (the same ode and derivatives to 8e-15) N = 25 ends in
    # Restoration_Failed (NaN in the RK4 rollouts of a wild iterate) while N = 24 and 26 converge
    free = ocp.swing(model, N=24, end="angle")
    assert free.success and abs(free.x[-1, 0] - 0.8) < 1e-8 and "end at rest" not in free.violations
    stopper = ocp.swing(model, N=24)
    assert free.cost < stopper.cost            # fewer demands, less effort
    assert np.max(np.abs(free.x[-1, 2:])) > 0.1   # the rates are left free and the optimum uses that


@pytest.mark.parametrize("kwargs, words", [({"end": "somewhere"}, "end = 'somewhere'"),
                                           ({"u_max": -1.0}, "u_max = -1.0"),
                                           ({"settings": {"k": 1.0}}, "as arguments")])
def test_bad_arguments_name_themselves(kwargs, words):
    with pytest.raises(ValueError, match=words):
        ocp.swing(Model.load("swing"), N=5, **kwargs)
