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
