"""Geometry of a two-link pendulum hanging from a fixed hinge, with a stopper at the knee.

Angles are absolute, measured from the downward vertical; the knee angle is theta2 - theta1 and the
stopper is touched when it exceeds ``stopper_angle`` (the paper: contact when theta2 > theta1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

#: det M / (M11 M22) with the links aligned below this is a singular mass matrix (``check_regular``)
SINGULAR = 1e-12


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

    def check_regular(self) -> None:
        """Refuse a geometry whose mass matrix is singular for some knee angle (then the effective knee
        inertia I of eq 20 can be 0, c = 2 xi sqrt(k I) is 0 and the generated functions divide by 0).

        M = [[M11, M12 cos(theta1 - theta2)], [M12 cos(theta1 - theta2), M22]] (eqs 5-6) with
        M11 = J1 + m1 d1^2 + m2 l1^2, M22 = J2 + m2 d2^2, M12 = m2 l1 d2; det M is smallest with the
        links aligned: M11 M22 - M12^2. Refused: M22 = 0 (no inertia about the knee: J2 = 0 and d2 = 0),
        and det M / (M11 M22) < ``SINGULAR`` there (J1 = d1 = 0 with J2 = 0: one point mass on two
        links), or any of them not a finite positive number (under- or overflow)."""
        u, lo = self.upper, self.lower
        m22 = lo.inertia + lo.mass * lo.com**2
        if not (math.isfinite(m22) and m22 > 0):
            raise GeometryError(
                f"geometry.lower.inertia = {lo.inertia!r} with geometry.lower.com = {lo.com!r} (mass "
                f"{lo.mass!r} kg): the lower link has no inertia about the knee (J2 + m2 d2^2 = {m22!r} kg m^2), "
                "so the mass matrix is singular and the effective knee inertia (eq 20) is 0; allowed: "
                "lower.inertia > 0 kg m^2 or lower.com > 0 m, with J2 + m2 d2^2 a finite positive number")
        m11 = u.inertia + u.mass * u.com**2 + lo.mass * u.length**2
        m12 = lo.mass * u.length * lo.com
        ratio = 1.0 - m12**2 / (m11 * m22) if math.isfinite(m11 * m22) and m11 * m22 > 0 else math.nan
        if not ratio >= SINGULAR:
            raise GeometryError(
                f"geometry.upper.inertia = {u.inertia!r}, geometry.upper.com = {u.com!r}, geometry.lower.inertia"
                f" = {lo.inertia!r}: the mass matrix is singular with the links aligned (det M / (M11 M22) = "
                f"{ratio:.3g}, allowed >= {SINGULAR:g}): with J2 = 0 the upper link needs inertia about the "
                "hip of its own (upper.inertia > 0 or upper.com > 0), and every product of masses and lengths "
                "must stay a finite positive number")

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
