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
from .geometry import Chain, Geometry, GeometryError, Link, Part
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
    ENERGY = "energy"  # T + V + every stopper's elastic energy [J]
    ANGULAR_MOMENTUM = "angular_momentum"  # about the hip (the paper's upper hinge) [kg m^2/s]
    CONTACT_TORQUE = "contact_torque"  # switched torque of each stopper [N m]
    KNEE_ANGLE = "knee_angle"  # theta2 - theta1 [rad] (two-link format)
    PENETRATION = "penetration"  # each stopper's gap delta [rad], > 0 in contact
    JOINT_ANGLES = "joint_angles"  # theta_i - theta_(i-1) of every joint, theta_1 for the hip [rad]


FREE_NAMES = tuple(p.name for p in s.PARAMETERS)
#: a scene name: file, folder, C and Python identifier prefix (with '-' as '_')
NAME_MAX = 64
NAME = re.compile(rf"[A-Za-z][A-Za-z0-9_-]{{0,{NAME_MAX - 1}}}")
#: a link's or a stopper's name: part of C and Python identifiers (``<stopper>_gap``, ``delta_<stopper>``)
PART_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")
DESCRIPTION_MAX = 2000
#: the most links a chain may have: generating 10 links with the Jacobian and a stopper at every joint took 29 s
#: on this machine (8: 13 s, 6: 4.8 s, 4: 2.3 s), and the cost grows like N^3 to N^4
MAX_LINKS = 10
#: rad: a start with a stopper's gap above this is inside it (refused; the rigid mode's START_PENETRATION)
START_PENETRATION = 1e-12


def _control(ch: str) -> bool:
    """A character refused in a description: C0/C1 controls (NUL, escape, carriage return ...) and the
    Unicode line and paragraph separators, but not newline or tab."""
    return (ch not in "\n\t" and (ord(ch) < 32 or 127 <= ord(ch) < 160)) or ch in "\u2028\u2029"


def _clip(text: str, n: int = 80) -> str:
    return text if len(text) <= n else text[:n] + f"... ({len(text)} characters)"


INPUT_NAMES = {"hip": s.u1, "knee": s.u2}

_TOP = {"name", "description", "targets", "free", "inputs", "outputs", "jacobian", "geometry",
        "contact", "initial", "c_types", "step"}
_CHAIN_TOP = (_TOP - {"contact"}) | {"stoppers"}
_GEOMETRY = {"upper", "lower", "gravity", "stopper_angle"}
_CHAIN_GEOMETRY = {"links", "gravity"}
_LINK = {"mass", "length", "com", "inertia"}
_CHAIN_LINK = {"name", "mass", "length", "com", "inertia", "parts"}
_PART = {"kind", "mass", "start", "end", "at", "radius", "name"}
_STOPPER = {"name", "joint", "side", "angle", "k", "c", "chi", "r", "adhesion_cut"}
_CONTACT = {"stopper", "k", "c", "chi", "r", "adhesion_cut"}
_INITIAL = {"state", "t_end"}
#: what each stopper's functions are called after its name (derive.model.CONTACT_FUNCTIONS), and the names of the
#: scene's other functions, which a stopper's may not take
CONTACT_SUFFIXES = ("gap", "force", "torque", "elastic_energy", "direction", "inertia", "load")
RESERVED = ("ode", "dae_res", "ode_jac", "mass_matrix", "forcing", "mechanical_energy", "restitution", "contact_end",
            "effective_inertia", "damping_ratio", "damping", "joint_positions")
#: the C step's names after the scene's prefix (templates/step.h.jinja; a test reads them from the template)
STEP_NAMES = ("step", "step_damping", "step_damping_ratio", "step_effective_inertia", "step_energy", "step_event",
              "step_info", "step_params", "step_params_default", "step_restitution", "step_run", "step_run_stats",
              "step_strerror", "step_param_count", "step_param_name", "step_params_size", "step_info_size")
#: a stopper's parameters that may be free (``<stopper>.<role>``); chi makes the damping ratio xi an argument
STOPPER_FREE = ("angle", "k", "c", "chi", "r")


@dataclass(frozen=True)
class ContactSpec:
    """The two-link format's ``[contact]`` table: the knee stopper."""

    stopper: bool = True
    k: float = 1e12  # N m/rad
    c: float | None = None  # N m s/rad; exactly one of c, chi when the stopper is on
    chi: float | None = None
    r: float = 1e10  # 1/rad (and 1/(N m) in the adhesion cut)
    adhesion_cut: bool = True


@dataclass(frozen=True)
class Stopper:
    """One joint-limit stopper.

    joint: the index of the link at whose proximal joint it sits (0: the hip); side: ``upper`` (touched when
    the joint angle exceeds ``angle`` [rad]) or ``lower`` (when it falls below). k [N m/rad], r [1/rad], c
    [N m s/rad] or chi (one of them; None where free). damping: ``c`` (a constant c) or ``xi`` (chi given:
    c = 2 xi(chi) sqrt(k I(q)) with the effective inertia at the configuration of each impact). bare: the
    two-link format's knee, whose parameters keep the names phi_s, k, c, r (a chain's are ``<name>.k``, ...).
    """

    name: str
    joint: int
    side: str
    angle: float
    k: float
    c: float | None
    chi: float | None
    r: float
    adhesion_cut: bool = True
    damping: str = "c"
    bare: bool = False

    def parameter(self, role: str) -> str:
        """The name of one of its parameters (angle, k, c, xi, r; chi for the free list)."""
        if self.bare:
            return "phi_s" if role == "angle" else role
        return f"{self.name}.{role}"


@dataclass(frozen=True)
class Scene:
    """A validated scene: a chain of links, its stoppers, and what to generate.

    ``geometry`` and ``contact`` are the two-link format's tables (None for a scene in the chain format);
    ``chain`` and ``stoppers`` describe every scene. ``free`` holds the free parameters by their names
    (``m3``, ``knee.k``, ``knee.chi``; the two-link format's bare ``k``, ``chi``, ...); ``inputs`` the joints
    with a torque input (two-link: ``hip``, ``knee``; chain: link names, the torque at each link's proximal
    joint)."""

    name: str
    description: str
    geometry: Geometry | None
    contact: ContactSpec | None
    free: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[Output, ...]
    targets: tuple[Target, ...]
    jacobian: bool
    initial_state: tuple[float, ...]
    t_end: float
    c_types: tuple[CType, ...] = (CType.DOUBLE,)  # one C build per type (target c only)
    step: StepOptions = StepOptions()  # the generated rigid-impact step (derive/step.py)
    path: Path | None = field(default=None, compare=False)
    chain: Chain | None = None
    stoppers: tuple[Stopper, ...] = ()
    step_given: bool = False   # the scene file has a [step] table

    def __post_init__(self) -> None:
        if self.chain is None and self.geometry is not None:   # the two-link format
            object.__setattr__(self, "chain", self.geometry.chain())
            ct = self.contact
            if ct is not None and ct.stopper and not self.stoppers:
                object.__setattr__(self, "stoppers", (Stopper(
                    "knee", 1, "upper", self.geometry.stopper_angle, ct.k, ct.c, ct.chi, ct.r, ct.adhesion_cut,
                    "c", bare=True),))

    @property
    def legacy(self) -> bool:
        """In the two-link format (``[geometry] upper/lower``, ``[contact]``)."""
        return self.geometry is not None

    @property
    def n(self) -> int:
        """The number of links."""
        return self.chain.n

    @property
    def input_joints(self) -> tuple[int, ...]:
        """The joint of each input, in input order."""
        if self.legacy:
            return tuple({"hip": 0, "knee": 1}[name] for name in self.inputs)
        names = [lk.name for lk in self.chain.links]
        return tuple(names.index(name) for name in self.inputs)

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
        if k not in self.table and default is None:
            raise SceneError(f"{self.where}: {self._key(k)}: missing; allowed: a string")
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

    def tables(self, k: str, allowed: set[str], what: str) -> list[_Reader]:
        """An array of tables (``[[k]]``), each with its own reader (keys ``k[i].<key>``)."""
        v = self.table.get(k, [])
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            self.fail(k, v, f"allowed: an array of tables ([[{self._key(k)}]]), one per {what}")
        return [_Reader(self.where, x, f"{self._key(k)}[{i}].", allowed) for i, x in enumerate(v)]


def _link(r: _Reader, name: str) -> Link:
    t = r.table_of(name, _LINK)
    if name not in r.table:
        raise SceneError(f"{r.where}: missing table {r._key(name)!r} (mass and length of the link)")
    mass = t.number("mass", ok=lambda v: v > 0, allowed="mass > 0 kg")
    length = t.number("length", ok=lambda v: v > 0, allowed="length > 0 m")
    return _mass_properties(t, name, mass, length)


def _mass_properties(t: _Reader, name: str, mass: float, length: float) -> Link:
    """com (default length / 2) and inertia (default the uniform rod's m l^2 / 12) of a link table."""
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


def _header(top: _Reader) -> tuple[str, str]:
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
    return name, description


def _is_chain(data: dict) -> bool:
    geometry = data.get("geometry")
    return "stoppers" in data or (isinstance(geometry, dict) and "links" in geometry)


def parse(text: str, where: str = "<scene>") -> Scene:
    """Validate a scene's TOML text completely; raise SceneError on the first problem.

    Two formats: the two-link one (``[geometry] upper``, ``lower``, ``stopper_angle``; ``[contact]``) and
    the chain (``[[geometry.links]]`` proximal to distal, ``[[stoppers]]``); a file is read as a chain when it
    has ``stoppers`` or ``geometry.links``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: not valid TOML: {exc}") from exc
    if _is_chain(data):
        return _parse_chain(data, where)
    return _parse_two_links(data, where)


def _common(top: _Reader, data: dict, n: int) -> dict:
    """What both formats read alike: outputs, targets, C types, the initial state and horizon, the step."""
    outputs = tuple(Output(o) for o in top.strings("outputs", (), tuple(o.value for o in Output)))
    targets = tuple(Target(t) for t in top.strings("targets", ("casadi", "c"), tuple(t.value for t in Target)))
    if not targets:
        top.fail("targets", [], "allowed: at least one of casadi, c")
    c_types = tuple(CType(c) for c in top.strings("c_types", ("double",), tuple(c.value for c in CType)))
    if not c_types:
        top.fail("c_types", [], "allowed: at least one of double, float")
    if "c_types" in data and Target.C not in targets:
        top.fail("c_types", data["c_types"], "allowed only when 'c' is among the targets")
    ini = top.table_of("initial", _INITIAL)
    state = ini.table.get("state", [-1.0] * n + [0.0] * n)
    names = ", ".join([f"theta1..theta{n} [rad]" if n > 2 else "theta1, theta2 [rad]",
                       f"omega1..omega{n} [rad/s]" if n > 2 else "omega1, omega2 [rad/s]"])
    if (not isinstance(state, list) or len(state) != 2 * n
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in state)):
        ini.fail("state", state, f"allowed: {2 * n} finite numbers ({names})")
    t_end = ini.number("t_end", 20.0, ok=lambda v: v > 0, allowed="t_end > 0 s")
    step = _step_options(top.table_of("step", _STEP))
    if "step" in data and Target.C not in targets:
        top.fail("step", data["step"], "allowed only when 'c' is among the targets")
    return {"outputs": outputs, "targets": targets, "c_types": c_types,
            "initial_state": tuple(float(v) for v in state), "t_end": t_end, "step": step,
            "jacobian": top.boolean("jacobian", False), "step_given": "step" in data}


def _parse_two_links(data: dict, where: str) -> Scene:
    top = _Reader(where, data, "", _TOP)
    name, description = _header(top)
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
    common = _common(top, data, 2)
    if "chi" in free and Target.C in common["targets"]:
        top.fail("free", list(free), "'chi' free computes c = 2 xi(chi) sqrt(k I) through the branches of eq 17, "
                 "which only the CasADi target emits; allowed: targets = [\"casadi\"] with 'chi' free, or 'c' "
                 "free (the runtime then converts a chi setting to c) for a C target")
    scene = Scene(name, description, geometry, contact, free, inputs, **common)
    if stopper and "phi_s" not in free:
        _check_start(where, scene)
    if stopper and "k" not in free and "r" not in free:
        _check_contact(where, geometry, contact)
    return scene


def _chain_link(t: _Reader, i: int) -> Link:
    name = t.string("name", f"link{i + 1}")
    if not PART_NAME.fullmatch(name):
        t.fail("name", _clip(name), "allowed: ASCII letters, digits and '_', starting with a letter, at most 32 "
               "characters")
    length = t.number("length", ok=lambda v: v > 0, allowed="length > 0 m (joint to joint, or to the tip)")
    if "parts" not in t.table:
        mass = t.number("mass", ok=lambda v: v > 0, allowed="mass > 0 kg (or give the link's parts)")
        return _mass_properties(t, name, mass, length)
    given = sorted({"mass", "com", "inertia"} & set(t.table))
    if given:
        t.fail(given[0], t.table[given[0]], "allowed: either parts or mass/com/inertia, not both (the parts give "
               "the link's mass, centre of mass and inertia)")
    parts = []
    if t.table["parts"] == []:
        t.fail("parts", [], "allowed: at least one part (an array of tables [[geometry.links.parts]])")
    for j, pt in enumerate(t.tables("parts", _PART, "part")):
        kind = pt.string("kind")
        if kind not in Part.KINDS:
            pt.fail("kind", kind, f"allowed: {', '.join(Part.KINDS)}")
        mass = pt.number("mass", ok=lambda v: v > 0, allowed="mass > 0 kg")
        if kind == "point":
            for key in ("start", "end", "radius"):
                if key in pt.table:
                    pt.fail(key, pt.table[key], "a point mass takes 'at' (m from the proximal joint) only")
            at = pt.number("at", ok=lambda v: 0 <= v <= length, allowed=f"0 <= at <= length = {length} m")
            start = end = at
            radius = 0.0
        else:
            if "at" in pt.table:
                pt.fail("at", pt.table["at"], f"a {kind} takes 'start' and 'end' (m from the proximal joint)")
            start = pt.number("start", 0.0, ok=lambda v: 0 <= v <= length, allowed=f"0 <= start <= length = {length} m")
            end = pt.number("end", length, ok=lambda v, lo=start: lo < v <= length,
                            allowed=f"start = {start} < end <= length = {length} m")
            radius = pt.number("radius", 0.0, ok=lambda v: v >= 0, allowed="radius >= 0 m") if kind == "cylinder" \
                else 0.0
            if kind == "rod" and "radius" in pt.table:
                pt.fail("radius", pt.table["radius"], "a rod is slender; allowed: kind = \"cylinder\" for a radius")
        parts.append(Part(kind, mass, start, end, radius, name=pt.string("name", f"{name}.parts[{j}]")))
    try:
        return Link.from_parts(tuple(parts), length, name)
    except GeometryError as exc:
        raise SceneError(f"{t.where}: {exc}") from exc


def _stopper_name(t: _Reader) -> str:
    name = t.string("name")
    if not PART_NAME.fullmatch(name):
        t.fail("name", _clip(name), "allowed: ASCII letters, digits and '_', starting with a letter, at most 32 "
               "characters (it names C functions: <name>_gap, ...)")
    return name


def _chain_stopper(t: _Reader, links: tuple[Link, ...], free: set[str]) -> Stopper:
    names = [lk.name for lk in links]
    name = _stopper_name(t)
    joint = t.string("joint")
    if joint not in names:
        t.fail("joint", joint, f"allowed: a link's name ({', '.join(names)}): the stopper sits at the joint at that "
               f"link's proximal end ({names[0]}: the hip)")
    side = t.string("side")
    if side not in ("upper", "lower"):
        t.fail("side", side, "allowed: upper (touched when the joint angle exceeds angle) or lower (when it falls "
               "below angle)")
    angle = t.number("angle", 0.0, ok=lambda v: -math.pi < v <= math.pi, allowed="-pi < angle <= pi rad")
    k = t.number("k", 1e12, ok=lambda v: v > 0, allowed="k > 0 N m/rad")
    c = t.optional_number("c", ok=lambda v: v >= 0, allowed="c >= 0 N m s/rad")
    chi = t.optional_number("chi", ok=lambda v: 0 < v <= 1,
                            allowed="0 < chi <= 1 (chi = 0 needs infinite damping; use e.g. 1e-3)")
    if c is not None and chi is not None:
        t.fail("chi", chi, f"give either {t._key('c')} or {t._key('chi')}, not both")
    r = t.number("r", 1e10, ok=lambda v: v > 0, allowed="r > 0 1/rad")
    c_free, chi_free = f"{name}.c" in free, f"{name}.chi" in free
    if c_free and chi_free:
        raise SceneError(f"{t.where}: free = {sorted(free)}: allowed {name}.c or {name}.chi, not both")
    if (c_free and chi is not None) or (chi_free and c is not None):
        given, wanted = ("chi", "c") if c_free else ("c", "chi")
        raise SceneError(f"{t.where}: free has {name}.{wanted} but the stopper gives {t._key(given)}: allowed: "
                         f"the free damping parameter is the one the stopper gives ({t._key('chi')} sets the damping "
                         "ratio, c = 2 xi(chi) sqrt(k I(q)) at each impact's configuration; c a constant damping)")
    if c is None and chi is None and not (c_free or chi_free):
        raise SceneError(f"{t.where}: stopper {name!r} needs 'c' or 'chi' (or {name}.c / {name}.chi in free)")
    damping = "xi" if (chi is not None or chi_free) else "c"
    return Stopper(name, names.index(joint), side, angle, k, c, chi, r, t.boolean("adhesion_cut", True), damping)


def _chain_free(top: _Reader, n: int, snames: list[str]) -> tuple[tuple[str, ...], set[str]]:
    """The free list with a single stopper's bare names (k, chi, ...) given their stopper's prefix."""
    geometry = tuple(f"{stem}{i}" for stem in ("m", "l", "d", "J") for i in range(1, n + 1)) + ("g",)
    dotted = tuple(f"{sn}.{role}" for sn in snames for role in STOPPER_FREE)
    bare = STOPPER_FREE if len(snames) == 1 else ()
    raw = top.strings("free", (), geometry + dotted + bare)
    canonical = tuple(f"{snames[0]}.{f}" if f in bare else f for f in raw)
    if len(set(canonical)) != len(canonical):
        top.fail("free", list(raw), "allowed: each parameter once (a bare name is its stopper's)")
    return canonical, set(canonical)


def _parse_chain(data: dict, where: str) -> Scene:
    if "contact" in data:
        raise SceneError(f"{where}: contact = {data['contact']!r}: a chain's stoppers are [[stoppers]] tables (the "
                         "[contact] table belongs to the two-link format with [geometry] upper and lower)")
    top = _Reader(where, data, "", _CHAIN_TOP)
    name, description = _header(top)
    g = top.table_of("geometry", _CHAIN_GEOMETRY)
    link_tables = g.tables("links", _CHAIN_LINK, "link")
    if not link_tables:
        raise SceneError(f"{where}: missing [[geometry.links]] (one table per link, proximal to distal)")
    if len(link_tables) > MAX_LINKS:
        g.fail("links", f"{len(link_tables)} links", f"allowed: at most {MAX_LINKS} links (deriving and emitting "
               f"the equations grows like N^3 to N^4: {MAX_LINKS} links take 30 to 50 s to generate, more would take "
               "minutes)")
    links = tuple(_chain_link(t, i) for i, t in enumerate(link_tables))
    names = [lk.name for lk in links]
    dup = next((nm for i, nm in enumerate(names) if nm in names[:i]), None)
    if dup is not None:
        g.fail("links", names, f"two links are named {dup!r}; allowed: each link its own name")
    gravity = g.number("gravity", 9.81, ok=lambda v: v >= 0, allowed="gravity >= 0 m/s^2")
    chain = Chain(links, gravity)
    try:
        chain.check_regular()
    except GeometryError as exc:
        raise SceneError(f"{where}: {exc}") from exc
    n = len(links)
    readers = top.tables("stoppers", _STOPPER, "stopper")   # the stoppers' names first: the free list uses them
    free, free_set = _chain_free(top, n, [_stopper_name(t) for t in readers])
    stoppers = tuple(_chain_stopper(t, links, free_set) for t in readers)
    _check_stoppers(where, stoppers, names)
    inputs = top.strings("inputs", (), tuple(names))
    common = _common(top, data, n)
    if Output.KNEE_ANGLE in common["outputs"]:
        top.fail("outputs", "knee_angle", "a chain has joint_angles (every joint's angle, the hip's first) in place "
                 "of the two-link format's knee_angle")
    if common["step_given"] and common["step"].enabled and Target.C in common["targets"] and len(stoppers) > 6:
        # derive/step.py's MAX_STOPPERS: the step's LCPs enumerate the 2^m index sets
        top.fail("step", data["step"], f"the generated rigid-impact step handles a scene with at most 6 stoppers; "
                 f"this one has {len(stoppers)} ({', '.join(sp_.name for sp_ in stoppers)}); allowed: [step] enabled "
                 "= false, or no [step] table (the C model is emitted either way)")
    scene = Scene(name, description, None, None, free, inputs, chain=chain, stoppers=stoppers, **common)
    _check_start(where, scene)
    _check_chain_contacts(where, scene)
    return scene


def _check_stoppers(where: str, stoppers: tuple[Stopper, ...], names: list[str]) -> None:
    """Unique names, one stopper per joint and side, and a lower limit below the upper one on a joint."""
    seen: dict = {}
    for i, sp_ in enumerate(stoppers):
        key = f"stoppers[{i}]"
        if sp_.name in seen.get("names", {}):
            raise SceneError(f"{where}: {key}.name = {sp_.name!r}: stoppers[{seen['names'][sp_.name]}] has that name; "
                             "allowed: each stopper its own name")
        seen.setdefault("names", {})[sp_.name] = i
        place = (sp_.joint, sp_.side)
        if place in seen.get("places", {}):
            other = seen["places"][place]
            raise SceneError(f"{where}: {key} ({sp_.name!r}): joint = {names[sp_.joint]!r}, side = {sp_.side!r} is "
                             f"stoppers[{other}]'s ({stoppers[other].name!r}); allowed: one stopper per joint and side")
        seen.setdefault("places", {})[place] = i
    for sp_ in stoppers:
        if sp_.side != "upper":
            continue
        low = next((o for o in stoppers if o.joint == sp_.joint and o.side == "lower"), None)
        if low is not None and not low.angle < sp_.angle:
            raise SceneError(f"{where}: stoppers {low.name!r} (lower, angle {low.angle!r} rad) and {sp_.name!r} "
                             f"(upper, angle {sp_.angle!r} rad) on joint {names[sp_.joint]!r}: allowed: the lower "
                             "limit below the upper one (else the joint is always in contact)")
    # every C name after the scene's prefix: the functions, the C step's, and the float32 build's (prefix_f32_...)
    funcs = [f"{sp_.name}_{q}" for sp_ in stoppers for q in CONTACT_SUFFIXES]
    taken = RESERVED + tuple(o.value for o in Output) + STEP_NAMES
    taken += tuple(f"f32_{name}" for name in taken + tuple(funcs))
    dup = next((f for i, f in enumerate(funcs) if f in funcs[:i] or f in taken), None)
    if dup is not None:
        raise SceneError(f"{where}: stopper names {[sp_.name for sp_ in stoppers]}: one would emit the function "
                         f"{dup!r}, which is another function's name (or the C step's, or the float32 build's); "
                         "allowed: another stopper name")


def joint_angle(state: tuple[float, ...], joint: int) -> float:
    """theta_joint - theta_parent (theta_1 for the hip) of a state (theta_1..theta_N, omega_1..)."""
    return state[joint] - state[joint - 1] if joint > 0 else state[0]


def stopper_gap(stopper: Stopper, state: tuple[float, ...]) -> float:
    """The stopper's gap at a state [rad], > 0 inside (``contact.joint_gap`` in numbers)."""
    phi = joint_angle(state, stopper.joint)
    return phi - stopper.angle if stopper.side == "upper" else stopper.angle - phi


def _check_start(where: str, scene: Scene) -> None:
    """Refuse a start inside a stopper (the gap above START_PENETRATION), naming it and the penetration."""
    for sp_ in scene.stoppers:
        if sp_.parameter("angle") in scene.free:
            continue
        gap = stopper_gap(sp_, scene.initial_state)
        if gap > START_PENETRATION:
            bound = "at most" if sp_.side == "upper" else "at least"
            raise SceneError(f"{where}: initial.state = {list(scene.initial_state)}: {gap:.6g} rad inside the "
                             f"{sp_.name} stopper (its joint angle must stay {bound} {sp_.angle!r} rad); allowed: a "
                             f"start with every gap <= {START_PENETRATION:g} rad")


def stopper_direction(stopper: Stopper, n: int) -> tuple[float, ...]:
    """e = d(gap)/dq of a joint stopper in numbers: +-1 at its joint, -+1 at the parent (``contact.joint_gap``)."""
    e = [0.0] * n
    sign = 1.0 if stopper.side == "upper" else -1.0
    e[stopper.joint] = sign
    if stopper.joint > 0:
        e[stopper.joint - 1] = -sign
    return tuple(e)


def _check_chain_contacts(where: str, scene: Scene) -> None:
    """The contact traps of ``numeric.contact_checks`` per stopper with baked k and r, at the effective inertia
    of the start configuration and the largest gravity torque about its joint."""
    from selfimpact.numeric import contact_checks

    n = scene.n
    q = scene.initial_state[:n]
    for i, sp_ in enumerate(scene.stoppers):
        if {sp_.parameter("k"), sp_.parameter("r")} & set(scene.free):
            continue
        inertia = scene.chain.effective_inertia(stopper_direction(sp_, n), q)
        torque = scene.chain.gravity * scene.chain.first_moment(sp_.joint)
        for severity, message, _ in contact_checks(sp_.k, sp_.r, inertia, torque, sp_.adhesion_cut):
            if severity == "refuse":
                raise SceneError(f"{where}: stoppers[{i}].r = {sp_.r!r} ({sp_.name}): {message}")
            warnings.warn(f"{where}: stopper {sp_.name}: {message}", SceneWarning, stacklevel=4)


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
