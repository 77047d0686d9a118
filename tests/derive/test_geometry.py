import math

import pytest

from selfimpact.derive.geometry import Geometry, GeometryError, Link, paper_geometry


def test_paper_geometry_is_uniform_rods():
    g = paper_geometry()
    assert (g.upper.mass, g.upper.length, g.upper.com) == (0.1, 0.1, 0.05)
    assert g.upper.inertia == pytest.approx(0.1 * 0.1**2 / 12, rel=1e-15)
    assert g.values()[:4] == (0.1, 0.1, 0.1, 0.1)


@pytest.mark.parametrize(
    "kwargs, field, allowed",
    [
        (dict(mass=0.0, length=1, com=0.5, inertia=0), "mass", "mass > 0"),
        (dict(mass=-1.0, length=1, com=0.5, inertia=0), "mass", "mass > 0"),
        (dict(mass=1.0, length=0.0, com=0.0, inertia=0), "length", "length > 0"),
        (dict(mass=1.0, length=1.0, com=1.5, inertia=0), "com", "0 <= com <= length"),
        (dict(mass=1.0, length=1.0, com=-0.1, inertia=0), "com", "0 <= com <= length"),
        (dict(mass=1.0, length=1.0, com=0.5, inertia=-1e-3), "inertia", "inertia >= 0"),
        (dict(mass=math.nan, length=1.0, com=0.5, inertia=0), "mass", "mass > 0"),
        (dict(mass=1.0, length=math.inf, com=0.5, inertia=0), "length", "length > 0"),
        (dict(mass="heavy", length=1.0, com=0.5, inertia=0), "mass", "real number"),
    ],
)
def test_invalid_link_names_field_value_and_range(kwargs, field, allowed):
    with pytest.raises(GeometryError) as err:
        Link(**kwargs, name="upper")
    msg = str(err.value)
    assert f"upper.{field}" in msg and allowed in msg and repr(kwargs[field]) in msg


def test_invalid_gravity_and_stopper():
    rod = Link.uniform_rod(1, 1)
    with pytest.raises(GeometryError, match="gravity"):
        Geometry(rod, rod, gravity=-9.81)
    with pytest.raises(GeometryError, match="stopper_angle"):
        Geometry(rod, rod, stopper_angle=4.0)
