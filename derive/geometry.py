"""Geometry of a two-link pendulum hanging from a fixed hinge, with a stopper at the knee.

Angles are absolute, measured from the downward vertical; the knee angle is theta2 - theta1 and the
stopper is touched when it exceeds ``stopper_angle`` (the paper: contact when theta2 > theta1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields


class GeometryError(ValueError):
    """An invalid geometry: the message names the field, the value and the allowed range."""


def _require(name: str, value: float, ok, allowed: str) -> None:
    """Raise unless value is a finite real number with ok(value)."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise GeometryError(f"{name} = {value!r}: must be a real number ({allowed})")
    if not math.isfinite(value) or not ok(value):
        raise GeometryError(f"{name} = {value!r}: allowed range is {allowed}")


@dataclass(frozen=True)
class Link:
    """One rigid link.

    mass [kg] > 0; length [m] > 0; com [m]: distance of the centre of mass from the proximal joint,
    in [0, length]; inertia [kg m^2] >= 0 about the centre of mass.
    """

    mass: float
    length: float
    com: float
    inertia: float
    name: str = field(default="link", compare=False)

    def __post_init__(self) -> None:
        n = self.name
        _require(f"{n}.mass", self.mass, lambda v: v > 0, "mass > 0 kg")
        _require(f"{n}.length", self.length, lambda v: v > 0, "length > 0 m")
        _require(f"{n}.com", self.com, lambda v: 0 <= v <= self.length,
                 f"0 <= com <= length = {self.length} m")
        _require(f"{n}.inertia", self.inertia, lambda v: v >= 0, "inertia >= 0 kg m^2")

    @classmethod
    def uniform_rod(cls, mass: float, length: float, name: str = "link") -> Link:
        """A uniform slender rod: centre of mass at l/2, inertia m l^2 / 12 about it."""
        _require(f"{name}.mass", mass, lambda v: v > 0, "mass > 0 kg")
        _require(f"{name}.length", length, lambda v: v > 0, "length > 0 m")
        return cls(mass, length, length / 2, mass * length**2 / 12, name=name)


@dataclass(frozen=True)
class Geometry:
    """Upper and lower link, gravity [m/s^2] >= 0 and the stopper limit on theta2 - theta1 [rad]."""

    upper: Link
    lower: Link
    gravity: float = 9.81
    stopper_angle: float = 0.0

    def __post_init__(self) -> None:
        _require("gravity", self.gravity, lambda v: v >= 0, "gravity >= 0 m/s^2")
        _require("stopper_angle", self.stopper_angle, lambda v: -math.pi < v <= math.pi,
                 "-pi < stopper_angle <= pi rad")

    def values(self) -> tuple[float, ...]:
        """Numeric values in the order of ``symbols.GEOMETRY``."""
        u, lo = self.upper, self.lower
        return (u.mass, lo.mass, u.length, lo.length, u.com, lo.com, u.inertia, lo.inertia,
                self.gravity, self.stopper_angle)

    def as_dict(self) -> dict:
        return {
            "upper": {f.name: getattr(self.upper, f.name) for f in fields(Link) if f.name != "name"},
            "lower": {f.name: getattr(self.lower, f.name) for f in fields(Link) if f.name != "name"},
            "gravity": self.gravity,
            "stopper_angle": self.stopper_angle,
        }


def paper_geometry() -> Geometry:
    """The paper's scene (section 3.1): uniform rods, m1 = m2 = 0.1 kg, l1 = l2 = 0.1 m."""
    return Geometry(Link.uniform_rod(0.1, 0.1, "upper"), Link.uniform_rod(0.1, 0.1, "lower"))
