"""Loading generated scenes and turning settings into parameters: checked against the SymPy derivation."""

import math

import pytest

from selfimpact.derive import geometry, restitution
from selfimpact.runtime.model import Model, SettingError


def test_chi_to_c_matches_the_symbolic_restitution_relation(paper):
    # runtime: generated CasADi chi(xi) inverted by bisection; derive: SymPy branch formulas (session 1)
    for chi in (0.05, 0.3, 0.8, 0.999):
        p = paper.parameters({"chi": chi})
        ref = restitution.report(geometry.paper_geometry(), 1e12, chi=chi)
        assert math.isclose(p.values["c"], ref.c, rel_tol=1e-12)
        assert math.isclose(p.values["chi"], chi, rel_tol=1e-12)
        assert math.isclose(paper.impact_duration(p.values), ref.duration, rel_tol=1e-12)


def test_effective_inertia_and_elastic_limit(paper):
    p = paper.parameters({"chi": 1.0})
    assert p.values["c"] == 0.0
    inertia = paper.inertia(p.values)
    assert math.isclose(inertia, restitution.inertia_of(geometry.paper_geometry()), rel_tol=1e-14)
    assert math.isclose(inertia, 7.0e-3 / 96, rel_tol=1e-12)  # paper: 7.29167e-5 kg m^2
    # elastic impact of the reduced oscillator: pi sqrt(I/k) (paper: 2.68e-8 s)
    assert math.isclose(paper.impact_duration(p.values), math.pi * math.sqrt(inertia / 1e12), rel_tol=1e-12)


def test_nominal_values_come_from_the_scene(paper):
    p = paper.parameters()
    assert p.given == {"chi": 0.8, "k": 1e12, "r": 1e10}
    assert p.vector == (p.values["c"], 1e12, 1e10)


@pytest.mark.parametrize("settings, words", [
    ({"q": 1.0}, ["'q'", "chi, c, k, r"]),
    ({"m1": 2.0}, ["'m1'", "baked into this scene at 0.1"]),
    ({"chi": 1.5}, ["chi", "1.5", "0 < chi <= 1"]),
    ({"chi": 0.0}, ["chi", "0 < chi <= 1", "infinite damping"]),
    ({"chi": float("nan")}, ["chi", "nan"]),
    ({"k": -1.0}, ["k", "-1.0", "k > 0"]),
    ({"r": float("inf")}, ["r", "inf"]),
    ({"c": -3.0}, ["c", "c >= 0"]),
    ({"chi": 0.5, "c": 10.0}, ["chi", "c", "one of them"]),
])
def test_bad_settings_name_the_setting_and_the_allowed_range(paper, settings, words):
    with pytest.raises(SettingError) as info:
        paper.parameters(settings)
    for w in words:
        assert w in str(info.value)


def test_scene_without_free_parameters_and_unknown_scene():
    elastic = Model.load("paper-elastic")
    assert elastic.free == () and elastic.parameters().vector == ()
    with pytest.raises(SettingError, match="chi"):
        elastic.parameters({"chi": 0.5})
    with pytest.raises(SettingError, match="no generated CasADi module.*paper"):
        Model.load("no-such-scene")


LIMITS = """name = "limits"
targets = ["casadi"]
free = ["flex.angle", "ext.angle"]
[[geometry.links]]
name = "thigh"
mass = 1.0
length = 0.4
[[geometry.links]]
name = "shank"
mass = 1.0
length = 0.4
[[stoppers]]
name = "flex"
joint = "shank"
side = "upper"
angle = 0.5
chi = 0.8
[[stoppers]]
name = "ext"
joint = "shank"
side = "lower"
angle = -0.5
chi = 0.8
[initial]
state = [0.0, 0.0, 0.0, 0.0]
"""


@pytest.mark.parametrize("settings, words", [
    ({"d2": 0.0, "J2": 0.0}, ["settings d2 = 0.0, J2 = 0.0", "mass matrix is singular", "pivot 2, link 'lower'"]),
    ({"d1": 5.0}, ["settings d1 = 5.0", "link 'upper'", "d1 = 5.0 m is off the link", "l1 = 0.1 m"]),
    ({"l2": 0.01}, ["settings l2 = 0.01", "d2 = 0.05 m is off the link", "l2 = 0.01 m"]),
    ({"g": -9.81}, ["'g' = -9.81", "g >= 0 m/s^2"]),
])
def test_free_geometry_is_checked_as_the_scene_reader_checks_it(settings, words):
    """What the scene reader refuses in a file, the settings of a free geometry may not make: a link with no
    inertia about its joint (singular M: the ODE would divide by 0), a centre of mass off its link, gravity up."""
    with pytest.raises(SettingError) as info:
        Model.load("free").parameters(settings)
    for w in words:
        assert w in str(info.value)


def test_free_stopper_angles_keep_the_lower_limit_below_the_upper(tmp_path):
    from selfimpact.derive import emit, scene

    (tmp_path / "limits.toml").write_text(LIMITS)
    m = Model.load(emit.write(scene.load(tmp_path / "limits.toml"), tmp_path / "generated"))
    assert m.parameters({"flex.angle": 0.2, "ext.angle": 0.1}).values["flex.angle"] == 0.2
    with pytest.raises(SettingError, match=r"stoppers 'ext' \(lower, angle 0\.6 rad\) and 'flex' \(upper, angle "
                                           r"0\.5 rad\) on one joint: allowed the lower limit below the upper one"):
        m.parameters({"ext.angle": 0.6})
    with pytest.raises(SettingError, match=r"'flex.angle' = 4.0: allowed -pi < angle <= pi rad"):
        m.parameters({"flex.angle": 4.0})
