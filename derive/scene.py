"""Scene files: what to generate for one use of the model (a TOML file under ``scenes/``).

A scene names a geometry, the contact settings, which parameters stay free (inputs of the generated
functions; the rest are baked as constants), whether joint torques are inputs, which outputs are
wanted and which targets are emitted. It is validated completely before any work is done; every
error names the file, the key, the value and what is allowed.
"""

from __future__ import annotations

import math
import re
import tomllib
import warnings
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

from . import symbols as s
from .backends import CType
from .geometry import Geometry, GeometryError, Link
from .stepspec import KEYS as _STEP
from .stepspec import StepOptions
from .stepspec import parse as _step_options

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"


class SceneError(ValueError):
    """A bad scene file; the message names the file, the key, the value and what is allowed."""


class Target(Enum):
    CASADI = "casadi"
    C = "c"


class Output(Enum):
    ENERGY = "energy"  # T + V + stopper elastic energy [J]
    ANGULAR_MOMENTUM = "angular_momentum"  # about the upper hinge [kg m^2/s]
    CONTACT_TORQUE = "contact_torque"  # switched T_ct on the upper link [N m]
    KNEE_ANGLE = "knee_angle"  # theta2 - theta1 [rad]
    PENETRATION = "penetration"  # theta2 - theta1 - phi_s [rad], > 0 in contact


FREE_NAMES = tuple(p.name for p in s.PARAMETERS)
#: a scene name: file, folder, C and Python identifier prefix (with '-' as '_')
NAME_MAX = 64
NAME = re.compile(rf"[A-Za-z][A-Za-z0-9_-]{{0,{NAME_MAX - 1}}}")
DESCRIPTION_MAX = 2000


def _control(ch: str) -> bool:
    """A character refused in a description: C0/C1 controls (NUL, escape, carriage return ...) and the
    Unicode line and paragraph separators, but not newline or tab."""
    return (ch not in "\n\t" and (ord(ch) < 32 or 127 <= ord(ch) < 160)) or ch in "\u2028\u2029"


def _clip(text: str, n: int = 80) -> str:
    return text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"

INPUT_NAMES = {"hip": s.u1, "knee": s.u2}

_TOP = {"name", "description", "targets", "free", "inputs", "outputs", "jacobian", "geometry",
        "contact", "initial", "c_types", "step"}
_GEOMETRY = {"upper", "lower", "gravity", "stopper_angle"}
_LINK = {"mass", "length", "com", "inertia"}
_CONTACT = {"stopper", "k", "c", "chi", "r", "adhesion_cut"}
_INITIAL = {"state", "t_end"}


@dataclass(frozen=True)
class ContactSpec:
    stopper: bool = True
    k: float = 1e12  # N m/rad
    c: float | None = None  # N m s/rad; exactly one of c, chi when the stopper is on
    chi: float | None = None
    r: float = 1e10  # 1/rad (and 1/(N m) in the adhesion cut)
    adhesion_cut: bool = True


@dataclass(frozen=True)
class Scene:
    name: str
    description: str
    geometry: Geometry
    contact: ContactSpec
    free: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[Output, ...]
    targets: tuple[Target, ...]
    jacobian: bool
    initial_state: tuple[float, float, float, float]
    t_end: float
    c_types: tuple[CType, ...] = (CType.DOUBLE,)  # one C build per type (target c only)
    step: StepOptions = StepOptions()  # the generated rigid-impact step (derive/step.py)
    path: Path | None = field(default=None, compare=False)

    @property
    def ident(self) -> str:
        """The scene name as a C / Python identifier prefix."""
        return self.name.replace("-", "_")

    @property
    def shipped(self) -> bool:
        """A scene of the toolkit itself (``scenes/<name>.toml``), whose output is the repository's generated/."""
        return self.path is not None and self.path.resolve().parent == SCENES_DIR.resolve() \
            and self.path.stem == self.name


class _Reader:
    """Typed access to a TOML table with errors that name the file and the dotted key."""

    def __init__(self, where: str, table: dict, prefix: str, allowed: set[str]):
        self.where, self.table, self.prefix = where, table, prefix
        unknown = sorted(set(table) - allowed)
        if unknown:
            key = self._key(unknown[0])
            raise SceneError(f"{where}: unknown key {key!r}; allowed keys here: {', '.join(sorted(allowed))}")

    def _key(self, k: str) -> str:
        return f"{self.prefix}{k}"

    def fail(self, k: str, value, allowed: str):
        raise SceneError(f"{self.where}: {self._key(k)} = {value!r}: {allowed}")

    def number(self, k: str, default=None, *, ok=lambda v: True, allowed: str = "a finite number"):
        if k not in self.table:
            if default is None:
                raise SceneError(f"{self.where}: missing key {self._key(k)!r} ({allowed})")
            return default
        v = self.table[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not ok(v):
            self.fail(k, v, f"allowed: {allowed}")
        return float(v)

    def optional_number(self, k: str, *, ok, allowed: str):
        return self.number(k, ok=ok, allowed=allowed) if k in self.table else None

    def boolean(self, k: str, default: bool) -> bool:
        v = self.table.get(k, default)
        if not isinstance(v, bool):
            self.fail(k, v, "allowed: true or false")
        return v

    def string(self, k: str, default: str | None = None) -> str:
        v = self.table.get(k, default)
        if not isinstance(v, str):
            self.fail(k, v, "allowed: a string")
        return v

    def strings(self, k: str, default: tuple, choices: tuple[str, ...]) -> tuple[str, ...]:
        v = self.table.get(k, list(default))
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            self.fail(k, v, f"allowed: a list of strings from {', '.join(choices)}")
        for x in v:
            if x not in choices:
                self.fail(k, x, f"allowed: {', '.join(choices)}")
        if len(set(v)) != len(v):
            self.fail(k, v, "allowed: each entry once")
        return tuple(v)

    def table_of(self, k: str, allowed: set[str]) -> _Reader:
        v = self.table.get(k, {})
        if not isinstance(v, dict):
            self.fail(k, v, "allowed: a table")
        return _Reader(self.where, v, f"{self._key(k)}.", allowed)


def _link(r: _Reader, name: str) -> Link:
    t = r.table_of(name, _LINK)
    if name not in r.table:
        raise SceneError(f"{r.where}: missing table {r._key(name)!r} (mass and length of the link)")
    mass = t.number("mass", ok=lambda v: v > 0, allowed="mass > 0 kg")
    length = t.number("length", ok=lambda v: v > 0, allowed="length > 0 m")
    com = t.number("com", length / 2, ok=lambda v: 0 <= v <= length, allowed=f"0 <= com <= length = {length} m")
    try:
        rod = mass * length**2 / 12
    except OverflowError:
        rod = math.inf
    if "inertia" not in t.table and not math.isfinite(rod):
        t.fail("inertia", rod, f"the uniform rod's m l^2 / 12 with mass = {mass!r} kg, length = {length!r} m "
               "overflows; allowed: a finite inertia >= 0 kg m^2")
    inertia = t.number("inertia", rod, ok=lambda v: v >= 0, allowed="inertia >= 0 kg m^2")
    return Link(mass, length, com, inertia, name=name)


def parse(text: str, where: str = "<scene>") -> Scene:
    """Validate a scene's TOML text completely; raise SceneError on the first problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: not valid TOML: {exc}") from exc
    top = _Reader(where, data, "", _TOP)
    name = top.string("name")
    if not NAME.fullmatch(name):
        top.fail("name", _clip(name), f"allowed: ASCII letters, digits, '-' and '_', starting with a letter, "
                 f"at most {NAME_MAX} characters")
    description = top.string("description", "")
    bad = next((ch for ch in description if _control(ch)), None)
    if bad is not None:
        top.fail("description", _clip(description), f"contains the control character {bad!r}; allowed: "
                 "printable text, newlines and tabs")
    if len(description) > DESCRIPTION_MAX:
        top.fail("description", _clip(description), f"{len(description)} characters; allowed: at most "
                 f"{DESCRIPTION_MAX}")

    g = top.table_of("geometry", _GEOMETRY)
    if "geometry" not in data:
        raise SceneError(f"{where}: missing table 'geometry'")
    try:
        geometry = Geometry(
            _link(g, "upper"), _link(g, "lower"),
            gravity=g.number("gravity", 9.81, ok=lambda v: v >= 0, allowed="gravity >= 0 m/s^2"),
            stopper_angle=g.number("stopper_angle", 0.0, ok=lambda v: -math.pi < v <= math.pi,
                                   allowed="-pi < stopper_angle <= pi rad"),
        )
    except GeometryError as exc:  # pragma: no cover - the reader checks the same ranges first
        raise SceneError(f"{where}: geometry: {exc}") from exc
    try:
        geometry.check_regular()
    except GeometryError as exc:
        raise SceneError(f"{where}: {exc}") from exc

    ct = top.table_of("contact", _CONTACT)
    stopper = ct.boolean("stopper", True)
    k = ct.number("k", 1e12, ok=lambda v: v > 0, allowed="k > 0 N m/rad")
    c = ct.optional_number("c", ok=lambda v: v >= 0, allowed="c >= 0 N m s/rad")
    chi = ct.optional_number("chi", ok=lambda v: 0 < v <= 1,
                             allowed="0 < chi <= 1 (chi = 0 needs infinite damping; use e.g. 1e-3)")
    if c is not None and chi is not None:
        ct.fail("chi", chi, "give either contact.c or contact.chi, not both")
    r = ct.number("r", 1e10, ok=lambda v: v > 0, allowed="r > 0 1/rad")
    contact = ContactSpec(stopper, k, c, chi, r, ct.boolean("adhesion_cut", True))

    # 'c' free: the functions take c (the runtime also accepts chi and converts it); 'chi' free: they take
    # chi and compute c = 2 xi(chi) sqrt(k I) inside, differentiably (chi as an NLP decision variable)
    free = top.strings("free", (), FREE_NAMES + ("chi",))
    if "c" in free and "chi" in free:
        top.fail("free", list(free), "allowed: 'c' or 'chi', not both")
    damping_free = bool({"c", "chi"} & set(free))
    if not stopper:
        contact_free = [f for f in free if f in ("k", "c", "chi", "r")]
        if contact_free:
            top.fail("free", contact_free[0], "allowed: no contact parameter when contact.stopper = false")
    elif c is None and chi is None and not damping_free:
        raise SceneError(f"{where}: contact needs 'c' or 'chi' (or 'c' / 'chi' in free)")
    if contact.chi == 1.0 and not damping_free:
        contact = ContactSpec(stopper, k, 0.0, None, r, contact.adhesion_cut)

    inputs = top.strings("inputs", (), tuple(INPUT_NAMES))
    outputs = tuple(Output(o) for o in top.strings("outputs", (), tuple(o.value for o in Output)))
    targets = tuple(Target(t) for t in top.strings("targets", ("casadi", "c"), tuple(t.value for t in Target)))
    if not targets:
        top.fail("targets", [], "allowed: at least one of casadi, c")
    c_types = tuple(CType(c) for c in top.strings("c_types", ("double",), tuple(c.value for c in CType)))
    if not c_types:
        top.fail("c_types", [], "allowed: at least one of double, float")
    if "c_types" in data and Target.C not in targets:
        top.fail("c_types", data["c_types"], "allowed only when 'c' is among the targets")
    if "chi" in free and Target.C in targets:
        top.fail("free", list(free), "'chi' free computes c = 2 xi(chi) sqrt(k I) through the branches of eq 17, "
                 "which only the CasADi target emits; allowed: targets = [\"casadi\"] with 'chi' free, or 'c' "
                 "free (the runtime then converts a chi setting to c) for a C target")

    ini = top.table_of("initial", _INITIAL)
    state = ini.table.get("state", [-1.0, -1.0, 0.0, 0.0])
    if (not isinstance(state, list) or len(state) != 4
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in state)):
        ini.fail("state", state, "allowed: 4 finite numbers (theta1, theta2 [rad], omega1, omega2 [rad/s])")
    t_end = ini.number("t_end", 20.0, ok=lambda v: v > 0, allowed="t_end > 0 s")
    if stopper and "k" not in free and "r" not in free:
        _check_contact(where, geometry, contact)
    step = _step_options(top.table_of("step", _STEP))
    if "step" in data and Target.C not in targets:
        top.fail("step", data["step"], "allowed only when 'c' is among the targets")
    return Scene(name, description, geometry, contact, free, inputs, outputs, targets,
                 top.boolean("jacobian", False), tuple(float(v) for v in state), t_end, c_types, step)


class SceneWarning(UserWarning):
    """A scene that will run but whose contact settings are in a known trap (the message says which)."""


def _check_contact(where: str, geometry, contact: ContactSpec) -> None:
    from selfimpact.numeric import contact_checks

    from .restitution import inertia_of

    lower = geometry.lower
    torque = lower.mass * geometry.gravity * lower.com
    for severity, message, _ in contact_checks(contact.k, contact.r, inertia_of(geometry), torque,
                                               contact.adhesion_cut):
        if severity == "refuse":
            raise SceneError(f"{where}: contact.r = {contact.r!r}: {message}")
        warnings.warn(f"{where}: {message}", SceneWarning, stacklevel=3)


def load(name_or_path: str | Path) -> Scene:
    """A scene by name (``scenes/<name>.toml``) or by path."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = SCENES_DIR / f"{name_or_path}.toml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in SCENES_DIR.glob("*.toml")))
        raise SceneError(f"{name_or_path}: no such scene (known: {known})")
    scene = parse(path.read_text(), str(path.name))
    if path.parent == SCENES_DIR and scene.name != path.stem:
        raise SceneError(f"{path.name}: name = {scene.name!r}: must equal the file name {path.stem!r}")
    return Scene(**{**scene.__dict__, "path": path})


def shipped() -> list[str]:
    return sorted(p.stem for p in SCENES_DIR.glob("*.toml"))
