"""Geometry of a planar chain of rigid links hanging from a fixed hip: the paper's two links (``Geometry``:
upper and lower link, a stopper at the knee) and any number of them (``Chain``).

Angles are absolute, measured from the downward vertical; a joint's angle is theta_link - theta_parent (the
first link's, the hip's, is theta_1). In the two-link format the knee angle is theta2 - theta1 and the stopper
is touched when it exceeds ``stopper_angle`` (the paper: contact when theta2 > theta1).

A link is given by its mass, length (joint to joint), centre of mass and inertia about it, or by ``parts``
(rods, cylinders and point masses along it) from which they are computed (parallel-axis theorem).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from selfimpact.numeric import SINGULAR, first_moment, ldl  # noqa: F401  (SINGULAR re-exported)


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

    @classmethod
    def from_parts(cls, parts: tuple[Part, ...], length: float, name: str = "link") -> Link:
        """The link made of ``parts``: mass sum m_i, centre of mass sum m_i c_i / m, inertia about it
        sum (I_i + m_i (c_i - com)^2) (parallel-axis theorem), with I_i each part's own about its centre."""
        _require(f"{name}.length", length, lambda v: v > 0, "length > 0 m")
        if not parts:
            raise GeometryError(f"{name}.parts = []: allowed at least one part")
        for i, part in enumerate(parts):
            if part.end > length:
                raise GeometryError(f"{name}.parts[{i}]: reaches {part.end!r} m from the joint, beyond the link's "
                                    f"length = {length!r} m; allowed: parts within 0 .. length")
        mass = math.fsum(p.mass for p in parts)
        com = math.fsum(p.mass * p.centre for p in parts) / mass
        inertia = math.fsum(p.own_inertia + p.mass * (p.centre - com) ** 2 for p in parts)
        return cls(mass, length, min(max(com, 0.0), length), inertia, name=name)


@dataclass(frozen=True)
class Part:
    """One part of a link, along its axis from the proximal joint.

    kind: ``rod`` (uniform slender rod from ``start`` to ``end`` [m]), ``cylinder`` (uniform solid cylinder
    of ``radius`` [m] about the axis, from ``start`` to ``end``) or ``point`` (a point mass at ``at`` =
    ``start`` = ``end``); mass [kg] > 0."""

    kind: str
    mass: float
    start: float
    end: float
    radius: float = 0.0
    name: str = field(default="part", compare=False)

    KINDS = ("rod", "cylinder", "point")

    def __post_init__(self) -> None:
        n = self.name
        if self.kind not in self.KINDS:
            raise GeometryError(f"{n}.kind = {self.kind!r}: allowed {', '.join(self.KINDS)}")
        _require(f"{n}.mass", self.mass, lambda v: v > 0, "mass > 0 kg")
        _require(f"{n}.start", self.start, lambda v: v >= 0, "start >= 0 m from the proximal joint")
        _require(f"{n}.end", self.end, lambda v: v >= self.start, f"end >= start = {self.start!r} m")
        _require(f"{n}.radius", self.radius, lambda v: v >= 0, "radius >= 0 m")
        if self.kind == "point" and self.end != self.start:
            raise GeometryError(f"{n}: a point mass sits at one place (at); start {self.start!r} != end {self.end!r}")
        if self.kind != "point" and not self.end > self.start:
            raise GeometryError(f"{n}.end = {self.end!r}: a {self.kind} needs end > start = {self.start!r} m")

    @property
    def centre(self) -> float:
        """Its centre of mass from the proximal joint [m]."""
        return (self.start + self.end) / 2

    @property
    def own_inertia(self) -> float:
        """Its inertia about its own centre of mass, for rotation in the plane of the chain [kg m^2]:
        rod m L^2 / 12, cylinder m (3 R^2 + L^2) / 12, point 0."""
        span = self.end - self.start
        if self.kind == "rod":
            return self.mass * span**2 / 12
        if self.kind == "cylinder":
            return self.mass * (3 * self.radius**2 + span**2) / 12
        return 0.0


def aligned_mass_matrix(links: tuple[Link, ...]) -> list[list[float]]:
    """M(q) of the chain with every link aligned (all cos(theta_i - theta_j) = 1), the configuration of the
    smallest eigenvalue: M_ij = A_ij cos(theta_i - theta_j) with A >= 0 elementwise off the diagonal, and
    x^T M(q) x = Re(z^H A z) for z_i = x_i exp(i theta_i), so min over q of lambda_min(M(q)) is lambda_min(A).
    A_ii = J_i + m_i d_i^2 + l_i^2 sum_{k>i} m_k, A_ij = l_i (m_j d_j + l_j sum_{k>j} m_k) for i < j."""
    n = len(links)
    below = [math.fsum(lk.mass for lk in links[i + 1:]) for i in range(n)]
    a = [[0.0] * n for _ in range(n)]
    for i, li in enumerate(links):
        a[i][i] = li.inertia + li.mass * li.com**2 + li.length**2 * below[i]
        for j in range(i + 1, n):
            lj = links[j]
            a[i][j] = a[j][i] = li.length * (lj.mass * lj.com + lj.length * below[j])
    return a


@dataclass(frozen=True)
class Chain:
    """Links proximal to distal (the first hangs from a fixed hip) and gravity [m/s^2] >= 0."""

    links: tuple[Link, ...]
    gravity: float = 9.81

    def __post_init__(self) -> None:
        _require("geometry.gravity", self.gravity, lambda v: v >= 0, "gravity >= 0 m/s^2")
        if not self.links:
            raise GeometryError("geometry.links = []: allowed at least one link")

    @property
    def n(self) -> int:
        return len(self.links)

    def check_regular(self) -> None:
        """Refuse a chain whose mass matrix is singular in some configuration: the pivots D_i of the LDL^T
        factorisation of the aligned mass matrix (``aligned_mass_matrix``, the worst configuration) relative
        to its diagonal must be at least ``SINGULAR`` and finite (a link with no inertia about its joint, J = 0
        and com = 0 on the last link, or a point mass shared by two links, makes one 0)."""
        a = aligned_mass_matrix(self.links)
        _, pivots = ldl(a)
        for j in range(self.n):
            dj = pivots[j] if j < len(pivots) else math.nan
            ratio = dj / a[j][j] if math.isfinite(a[j][j]) and a[j][j] > 0 else math.nan
            if not ratio >= SINGULAR:
                link = self.links[j]
                raise GeometryError(
                    f"geometry.links[{j}] ({link.name!r}): inertia = {link.inertia!r}, com = {link.com!r}: the mass "
                    f"matrix is singular with the links aligned (pivot {j + 1} / its diagonal = {ratio:.3g}, allowed "
                    f">= {SINGULAR:g}): the link needs inertia about its own joint that the links beyond it do not "
                    "give it (inertia > 0 or com > 0), and every product of masses and lengths must stay a finite "
                    "positive number")

    def mass_matrix(self, q) -> list[list[float]]:
        """M(q) [kg m^2] in numbers: the aligned matrix times cos(theta_i - theta_j) (``aligned_mass_matrix``;
        tests/derive/test_chain.py compares it with the derived M)."""
        a = aligned_mass_matrix(self.links)
        return [[a[i][j] * math.cos(q[i] - q[j]) for j in range(self.n)] for i in range(self.n)]

    def effective_inertia(self, e, q) -> float:
        """I = 1 / (e^T M(q)^-1 e) [kg m^2] of a contact direction e at q (eq 20 per configuration), by an LDL^T
        of M(q) in numbers."""
        lower, pivots = ldl(self.mass_matrix(q))
        if len(pivots) < self.n:
            raise GeometryError(f"the mass matrix at q = {list(q)} is singular (pivot {len(pivots) + 1} <= 0)")
        y: list[float] = []
        for i in range(self.n):
            y.append(e[i] - math.fsum(lower[i][k] * y[k] for k in range(i)))
        return 1.0 / math.fsum(yi * yi / di for yi, di in zip(y, pivots))

    def first_moment(self, joint: int) -> float:
        """The largest gravity torque about a joint per unit g: the first moment of mass of the links distal to
        it, aligned [kg m] (for the two-link knee m2 d2)."""
        ls = self.links
        return first_moment([lk.mass for lk in ls], [lk.length for lk in ls], [lk.com for lk in ls], joint)

    def values(self) -> tuple[float, ...]:
        """Numeric values in the order of ``symbols.ChainSymbols.geometry``: masses, lengths, centres of mass,
        inertias, gravity."""
        ls = self.links
        return (*(lk.mass for lk in ls), *(lk.length for lk in ls), *(lk.com for lk in ls),
                *(lk.inertia for lk in ls), self.gravity)

    def as_dict(self) -> dict:
        return {"links": [{"name": lk.name, **{f.name: getattr(lk, f.name) for f in fields(Link) if f.name != "name"}}
                          for lk in self.links], "gravity": self.gravity}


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

    def chain(self) -> Chain:
        """The same two links as a ``Chain`` (the stopper is a scene's, see ``derive.scene``)."""
        return Chain((self.upper, self.lower), self.gravity)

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
