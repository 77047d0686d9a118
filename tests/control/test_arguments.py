"""The control API's argument checks at their boundaries (control/arguments.py), and the NLP's dynamics with
the other inputs held at zero (ocp._with_hip): exact values, no solve."""

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from selfimpact.control import arguments, ocp
from selfimpact.runtime import SettingError


def test_each_range_includes_its_ends_and_nothing_beyond():
    assert arguments.nonnegative("noise", 0.0, "rad") == 0.0 and arguments.nonnegative("noise", 0, "rad") == 0.0
    assert arguments.restitution("chi", 1) == 1.0 and arguments.restitution("chi", 1e-300) == 1e-300
    assert arguments.count("N", 1, 1, 10) == 1 and arguments.count("N", 10, 1, 10) == 10
    assert arguments.count("N", np.int64(5), 1, 10) == 5 and type(arguments.count("N", np.int64(5), 1, 10)) is int
    assert arguments.positive("T", 5e-324, "s") == 5e-324 and arguments.finite("target", -1e308, "rad") == -1e308
    assert arguments.optional_positive("k", None, "N m/rad") is None
    for call in (lambda: arguments.positive("T", 0, "s"), lambda: arguments.nonnegative("noise", -5e-324, "rad"),
                 lambda: arguments.restitution("chi", 0), lambda: arguments.restitution("chi", 1 + 1e-15),
                 lambda: arguments.count("N", 0, 1, 10), lambda: arguments.count("N", 11, 1, 10),
                 lambda: arguments.positive("T", -(10**400), "s"), lambda: arguments.finite("target", 10**400, "rad")):
        with pytest.raises(SettingError):
            call()


def test_values_are_shown_whole_up_to_40_characters():
    assert arguments.shown("x" * 38) == repr("x" * 38)                       # 40 characters with the quotes
    assert arguments.shown("x" * 39) == repr("x" * 39)[:30] + "... (41 characters)"
    assert arguments.as_float(10**400) == np.inf and arguments.as_float(-(10**400)) == -np.inf


def test_the_state_check_returns_floats_of_the_scenes_size():
    scene = SimpleNamespace(nx=4, nq=2, state_names=("theta1", "theta2", "omega1", "omega2"))
    x = arguments.state("x0", (1, 2, 3, 4), scene)
    assert x.dtype == float and x.tolist() == [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(SettingError, match=r"x0 = \[10000000000.*: allowed 4 finite numbers \(theta1, theta2 \[rad\], "
                                           r"omega1, omega2 \[rad/s\]\)"):
        arguments.state("x0", [10**400, 0, 0, 0], scene)


def test_the_nlp_holds_every_other_input_at_zero():
    # a scene with two inputs: ode(x, u, p) = (u0 + p, u1 - 2 u0); the NLP drives input 1 only
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 2), ca.SX.sym("p", 1)
    ode = ca.Function("ode", [x, u, p], [ca.vertcat(u[0] + p, u[1] - 2 * u[0])])
    scene = SimpleNamespace(function=lambda name: ode, inputs=("thigh", "shank"), nx=2)
    f = ocp._with_hip(scene, 1)
    assert np.array(f([0.0, 0.0], 3.0, 0.5)).ravel().tolist() == [0.5, 3.0]
    f = ocp._with_hip(scene, 0)
    assert np.array(f([0.0, 0.0], 3.0, 0.5)).ravel().tolist() == [3.5, -6.0]
    one = SimpleNamespace(function=lambda name: ode, inputs=("hip",), nx=2)
    assert ocp._with_hip(one, 0) is ode
