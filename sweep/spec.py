"""A sweep spec (TOML) -> a frozen ``Spec`` -> the list of ``Point``s it names.

The spec is data only: it is parsed with ``tomllib`` and every key is checked against the lists below;
no value is ever evaluated. Every error is a ``SpecError`` naming the key, the value and what is allowed.

Axes (in ``[grid]`` and ``[sample.ranges]``) may name
- a free parameter of the scene (for ``paper``: chi or c, k, r; a chain's stopper: ``knee.chi``, ...), through
  ``simulate``'s settings;
- a start coordinate: theta1 .. thetaN [rad], omega1 .. omegaN [rad/s], or a joint angle phi2 .. phiN =
  theta_i - theta_(i-1) [rad] (then theta_i = theta_(i-1) + phi_i, so a map can stay clear of a stopper; knee is
  phi2);
- a solver option (rtol, atol, max_step, max_num_steps, max_order, dt_out, step); ``[solver]`` also takes solver,
  method, linear_solver and step (``solver = "cstep"`` with ``mode = "rigid"``: the generated C step).
Grid axes form a Cartesian product (first axis slowest); samples (random or Latin hypercube, seeded)
are crossed with the grid. Point ids are the position in that order, so a plan is reproducible. A linear
``{start, stop, num}`` axis is computed in decimal from the numbers as written and rounded once (0.005 .. 1 in 200
values holds 0.5 itself, not 0.49999999999999994), and every value runs and is stored as that float.

``[analysis]`` says how each run's attractor is read (``analysis.attractor``): ``transient`` (the share of the
horizon before the Poincaré section's window, default 0.5), ``section`` (the coordinate the bifurcation diagram
plots: theta<i>, omega<i>, phi<i>, knee or their rates knee_rate / phi<i>_rate; default theta1), ``tolerance``
(recurrence, relative to each coordinate's range; default 1e-3), ``max_period`` (default 12) and ``lyapunov``
(run a twin from a start 1e-8 rad away for the largest Lyapunov estimate; default false).

``scene`` is a shipped scene's name, a scene file (``*.toml``) or a generated folder, a relative path read from
the spec's own folder; the workers load it by that absolute path (a scene file is generated once per content
into the private cache), so it must be readable where they run.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import sys
import tomllib
from dataclasses import dataclass, field, replace
from decimal import Decimal, localcontext
from pathlib import Path

#: a start coordinate of a chain: theta_i, omega_i, phi_i (i = 1 .. MAX_LINKS; phi from 2), or knee (= phi2)
START = re.compile(r"^(theta|omega)([1-9][0-9]?)$|^phi([2-9]|[1-9][0-9])$|^knee$")
MAX_LINKS = 10
SOLVER_KEYS = ("rtol", "atol", "max_step", "max_num_steps", "max_order", "dt_out", "solver", "method",
               "linear_solver", "step")
SOLVER_AXES = ("rtol", "atol", "max_step", "max_num_steps", "max_order", "dt_out", "step")
INT_SOLVER = ("max_num_steps", "max_order")
MODES = ("compliant", "rigid")
METHODS = ("random", "lhs")
TOP_KEYS = ("name", "description", "scene", "mode", "t_end", "x0", "settings", "solver", "grid", "sample",
            "record", "analysis", "quick", "figures", "continuation")
CONTINUATION_KEYS = ("axis", "direction")
DIRECTIONS = ("up", "down", "both")
ANALYSIS_KEYS = ("transient", "section", "tolerance", "max_period", "lyapunov")
SECTION = re.compile(r"^(theta|omega)([1-9][0-9]?)$|^(phi([2-9]|[1-9][0-9])|knee)(_rate)?$")
RECORD_KEYS = ("trajectory", "dt", "min_impact_speed")
QUICK_KEYS = ("t_end", "points")
FIGURE_KEYS = ("bifurcation", "start_map")
MAX_POINTS = 1_000_000
MAX_T_END = 1e4            # s
ANGLE_LIMIT = 2 * math.pi  # rad, on every start angle
RATE_LIMIT = 1e3           # rad/s, on every start rate
SCENE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
NAME_LIMIT = 100           # characters of a spec's name, which names the dataset folder (sweep-<name>)


def is_start(name: str) -> bool:
    """Whether an axis or settings name is a start coordinate (theta3, omega1, phi2, knee)."""
    m = START.match(name)
    return bool(m) and (m.group(2) is None or int(m.group(2)) <= MAX_LINKS) and \
        (m.group(3) is None or int(m.group(3)) <= MAX_LINKS)


class SpecError(ValueError):
    """Bad spec: the message names the key, its value and what is allowed."""


@dataclass(frozen=True)
class Axis:
    name: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class Sampling:
    method: str                               # random | lhs
    n: int
    seed: int
    ranges: tuple[tuple[str, float, float], ...]


@dataclass(frozen=True)
class Record:
    trajectory: bool = False     # store t, x, energy, H per run in the arrays dataset
    dt: float = 0.01             # s, spacing of the stored trajectory samples
    min_impact_speed: float = 0.0   # rad/s: impacts slower than this are not counted per cycle


@dataclass(frozen=True)
class Analysis:
    """How each run's attractor is read (``analysis.attractor``): the section's window starts after
    ``transient`` of the horizon; ``section`` is the coordinate the bifurcation diagram plots; points recur
    within ``tolerance`` of each coordinate's range, periods up to ``max_period``; ``lyapunov``: run a twin from
    a start 1e-8 rad away for the largest Lyapunov estimate (twice the cost)."""

    transient: float = 0.5
    section: str = "theta1"
    tolerance: float = 1e-3
    max_period: int = 12
    lyapunov: bool = False

    def identity(self) -> dict:
        """What decides a row's content (the plotted coordinate does not)."""
        return {k: v for k, v in self.__dict__.items() if k != "section"}


@dataclass(frozen=True)
class Continuation:
    """Natural-parameter continuation along one grid axis (``[continuation]``): the runs of a line (the other
    axes fixed) go in order along ``axis``, each from the previous run's end state; the first from the spec's
    start. ``direction``: ``up`` (increasing values), ``down``, or ``both``: up, then back down from the top's end
    state (a hysteresis loop: where the two branches differ, two attractors coexist)."""

    axis: str
    direction: str = "both"


@dataclass(frozen=True)
class Quick:
    t_end: float = 1.0
    points: int = 6


@dataclass(frozen=True)
class Spec:
    name: str
    scene: str
    mode: str
    t_end: float
    x0: tuple[float, ...] | None
    settings: tuple[tuple[str, float], ...]
    solver: tuple[tuple[str, object], ...]
    grid: tuple[Axis, ...]
    sample: Sampling | None
    record: Record
    quick: Quick
    figures: tuple[str, ...] = ()
    description: str = ""
    source: str = field(default="", compare=False)
    analysis: Analysis = field(default_factory=Analysis)
    continuation: Continuation | None = None

    @property
    def axes(self) -> tuple[str, ...]:
        names = tuple(a.name for a in self.grid)
        return names + (tuple(r[0] for r in self.sample.ranges) if self.sample else ())

    def plan(self, scene_x0, *, quick: bool = False, stride: int = 1) -> list[Point]:
        """Every run, in order. ``scene_x0``: the scene's start, used where the spec gives no x0.
        ``quick``: the quick horizon and about ``quick.points`` points (each grid axis thinned evenly, ends
        kept; samples cut); ``stride``: every stride-th point."""
        spec = self._quick() if quick else self
        points = spec._points(tuple(float(v) for v in (self.x0 if self.x0 is not None else scene_x0)))
        return points[::stride] if stride > 1 else points

    def _quick(self) -> Spec:
        n = self.quick.points
        dims = len(self.grid) + (1 if self.sample else 0)
        per_axis = max(1, math.floor(n ** (1 / dims) + 1e-9))
        # a continued axis keeps its two ends at least: one value is no continuation
        keep = {a.name: max(per_axis, 2) if self.continuation and a.name == self.continuation.axis else per_axis
                for a in self.grid}
        grid = tuple(Axis(a.name, tuple(_evenly(list(a.values), keep[a.name]))) for a in self.grid)
        sample = replace(self.sample, n=min(self.sample.n, per_axis if self.grid else n)) if self.sample else None
        return replace(self, grid=grid, sample=sample, t_end=min(self.t_end, self.quick.t_end))

    def _points(self, x0: tuple) -> list[Point]:
        if self.continuation is not None:
            return self._branches(x0)
        grid = list(itertools.product(*[a.values for a in self.grid])) or [()]
        names = [a.name for a in self.grid]
        samples: list[dict[str, float]] = [{}]
        if self.sample:
            samples = _draw(self.sample)
        out = []
        for combo in grid:
            for extra in samples:
                out.append(self.point(len(out), dict(zip(names, combo)) | extra, x0))
        return out

    def _branches(self, x0: tuple) -> list[Point]:
        """The continuation's runs: per line (each combination of the other grid axes, in plan order), the
        continued axis up, down, or up and back down (the top run once), each knowing its predecessor."""
        cont = self.continuation
        others = [a for a in self.grid if a.name != cont.axis]
        values = sorted(next(a for a in self.grid if a.name == cont.axis).values)
        out: list[Point] = []
        for combo in itertools.product(*[a.values for a in others]) or [()]:
            fixed = dict(zip([a.name for a in others], combo))
            order = {"up": [("up", v) for v in values], "down": [("down", v) for v in reversed(values)],
                     "both": [("up", v) for v in values] + [("down", v) for v in reversed(values[:-1])]}
            previous = None
            chain: tuple[float, ...] = ()
            for branch, v in order[cont.direction]:
                chain = (*chain, v)
                p = replace(self.point(len(out), fixed | {cont.axis: v}, x0), branch=branch, chain=chain,
                            previous=previous)
                previous = p.index
                out.append(p)
        return out

    def point(self, index: int, values: dict[str, float], x0: tuple) -> Point:
        """The run at the swept ``values`` (by axis name) from the start ``x0`` (before the swept start
        coordinates are put in): the fixed settings and solver options with the swept ones over them. The
        values are used as given: a row stores the very floats that ran."""
        settings, solver, start = dict(self.settings), dict(self.solver), {}
        for key, value in values.items():
            if is_start(key):
                start[key] = float(value)
            elif key in SOLVER_AXES:
                solver[key] = int(round(value)) if key in INT_SOLVER else float(value)
            else:
                settings[key] = float(value)
        return Point(index, tuple(sorted(settings.items())), _start(tuple(x0), start), tuple(sorted(solver.items())),
                     self.t_end, tuple(sorted((k, float(v)) for k, v in values.items())))

    def with_scene(self, text: str) -> Spec:
        """This spec on another scene (``--scene``): a shipped name, a scene file or a generated folder, a
        relative path read from the current folder."""
        return replace(self, scene=_scene(_text(text, "--scene"), "<command line>", "--scene"))


@dataclass(frozen=True)
class Point:
    """One run: its index in the plan, the settings, the start (None: the scene's), solver options."""

    index: int
    settings: tuple[tuple[str, float], ...]
    x0: tuple[float, ...]
    solver: tuple[tuple[str, object], ...]
    t_end: float
    axes: tuple[tuple[str, float], ...]   # the swept values, by axis name
    # continuation: the branch ("up" | "down"; "" without), the continued axis' values from the line's first run
    # to this one, and the index of the run whose end state this one starts from (None: the spec's start)
    branch: str = ""
    chain: tuple[float, ...] = ()
    previous: int | None = None


def _start(x0: tuple, start: dict) -> tuple[float, ...]:
    """The start state: x0 with the swept coordinates put in; then, proximal to distal, each joint angle phi_i
    (knee: phi2) sets theta_i = theta_(i-1) + phi_i. A coordinate beyond the scene's links is left out here and
    refused against the scene (``runner.prepare``)."""
    x = list(x0)
    n = len(x) // 2
    for name, value in start.items():
        m = START.match(name)
        if m and m.group(1):
            i = int(m.group(2)) - 1 + (n if m.group(1) == "omega" else 0)
            if int(m.group(2)) <= n:
                x[i] = value
    phis = {2 if name == "knee" else int(name[3:]): value for name, value in start.items()
            if name == "knee" or name.startswith("phi")}
    for i in sorted(phis):
        if i <= n:
            x[i - 1] = x[i - 2] + phis[i]
    return tuple(x)


def start_coordinates(names) -> list[str]:
    """The start coordinates among axis names."""
    return [n for n in names if is_start(n)]


def _evenly(points: list, n: int) -> list:
    if len(points) <= n:
        return points
    idx = sorted({round(i * (len(points) - 1) / (n - 1)) for i in range(n)}) if n > 1 else [0]
    return [points[i] for i in idx]


def _draw(s: Sampling) -> list[dict[str, float]]:
    import numpy as np  # here: every command line imports this module (for its parser), and numpy takes ~0.1 s

    rng = np.random.default_rng(s.seed)
    d = len(s.ranges)
    if s.method == "random":
        u = rng.random((s.n, d))
    else:   # Latin hypercube: one sample in each of n strata per axis, strata permuted independently
        u = (np.argsort(rng.random((d, s.n)), axis=1).T + rng.random((s.n, d))) / s.n
    return [{name: float(lo + (hi - lo) * u[i, j]) for j, (name, lo, hi) in enumerate(s.ranges)}
            for i in range(s.n)]


def point_key(spec: Spec, p: Point) -> str:
    """Identity of a run, from everything that decides its result (not its position in the plan), so that
    ``--resume`` recognises a run whatever spec, stride or order produced it."""
    body = [spec.scene, spec.mode, spec.record.__dict__, spec.analysis.identity(), p.settings, p.x0, p.solver,
            p.t_end]
    if p.branch:   # a continued run starts where its line's earlier runs left it: their values decide its start
        body += ["continuation", p.branch, list(p.chain)]
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------- parsing


def load(path: str | Path) -> Spec:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"spec {str(path)!r}: cannot be read ({exc.__class__.__name__}: {exc}); "
                        "allowed: a readable UTF-8 TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"spec {str(path)!r}: not valid TOML ({exc})") from None
    return parse(data, source=str(path))


def parse(data: dict, source: str = "<spec>") -> Spec:
    _known(data, TOP_KEYS, "")
    if "name" in data:
        name = _folder_name(_text(data["name"], "name"), "name")
    else:
        name = _folder_name(_text(Path(source).stem, "name (the spec's file name)"), "name (the spec's file name)")
    scene = _scene(_text(data.get("scene"), "scene"), source)
    mode = data.get("mode", "compliant")
    if mode not in MODES:
        raise SpecError(f"mode = {_show(mode)}: allowed {' | '.join(MODES)}")
    t_end = _number(data.get("t_end"), "t_end", lambda v: 0 < v <= MAX_T_END, f"0 < t_end <= {MAX_T_END:g} s")
    x0 = data.get("x0")
    if x0 is not None:
        x0 = _state(x0, "x0")
    settings = _table(data.get("settings", {}), "settings")
    for key, value in settings.items():
        _check_axis_name(key, "settings")
        if is_start(key) or key in SOLVER_AXES:
            raise SpecError(f"settings.{key} = {_show(value)}: {key} is not a scene parameter; put start coordinates "
                            "in x0 and solver options in [solver]")
        _number(value, f"settings.{key}", math.isfinite, "a finite number")
    solver = _solver(_table(data.get("solver", {}), "solver"))
    grid = tuple(_axis(k, v) for k, v in _table(data.get("grid", {}), "grid").items())
    sample = _sampling(data["sample"]) if "sample" in data else None
    names = [a.name for a in grid] + ([r[0] for r in sample.ranges] if sample else [])
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SpecError(f"axis {dup[0]!r} appears in both [grid] and [sample.ranges]: allowed once")
    if "knee" in names and "theta2" in names:
        raise SpecError("axes knee and theta2 both set theta2: allowed one of them")
    for axis in names:
        if axis.startswith("phi") and f"theta{axis[3:]}" in names:
            raise SpecError(f"axes {axis} and theta{axis[3:]} both set theta{axis[3:]}: allowed one of them")
    if "knee" in names and "phi2" in names:
        raise SpecError("axes knee and phi2 are the same joint angle: allowed one of them")
    if not names:
        raise SpecError("[grid] and [sample]: none given; allowed at least one axis, e.g. [grid] chi = [0.5, 0.8]")
    both = [n for n in names if n in settings]
    if both:
        raise SpecError(f"{both[0]} is both fixed in [settings] and swept: allowed one of them")
    n_points = math.prod(len(a.values) for a in grid) * (sample.n if sample else 1)
    if n_points > MAX_POINTS:
        raise SpecError(f"the spec names {n_points} runs: allowed at most {MAX_POINTS}")
    record = _record(_table(data.get("record", {}), "record"))
    quick = _quick(_table(data.get("quick", {}), "quick"), t_end)
    analysis = _analysis(_table(data.get("analysis", {}), "analysis"))
    figures = data.get("figures", [])
    if not (isinstance(figures, list) and all(f in FIGURE_KEYS for f in figures)):
        raise SpecError(f"figures = {_show(figures)}: allowed a list of {', '.join(FIGURE_KEYS)}")
    continuation = _continuation(data["continuation"], grid, sample) if "continuation" in data else None
    return Spec(name, scene, mode, t_end, x0, tuple(sorted(settings.items())), tuple(sorted(solver.items())),
                grid, sample, record, quick, tuple(figures), str(data.get("description", "")), source, analysis,
                continuation)


def _show(value, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters: a message stays one readable line whatever the spec holds."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 3]}... ({len(text)} characters)"


def _key(name: str) -> str:
    """A key as the spec wrote it, quoted (and cut) when it is not a plain short name."""
    return name if re.match(r"^[A-Za-z0-9_.]{1,40}$", name) else _show(name, 40)


def _known(table: dict, allowed: tuple[str, ...], where: str) -> None:
    for key in table:
        if key not in allowed:
            raise SpecError(f"{where}{_key(key)} = {_show(table[key])}: unknown key; allowed {', '.join(allowed)}")


def _text(value, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise SpecError(f"{key} = {_show(value)}: allowed a non-empty string")
    return value.strip()


def _folder_name(value: str, key: str) -> str:
    """A name that becomes one path component (the default dataset folder ``sweep-<name>``): refused when it
    could name another place (a separator, '..'), cannot be a file name (NUL, over the length) or would garble
    a terminal (control characters)."""
    problem = ("holds a path separator" if "/" in value or "\\" in value else
               "holds '..'" if ".." in value else
               "holds a NUL character" if "\x00" in value else
               "holds a control character" if not value.isprintable() else
               f"has {len(value)} characters" if len(value) > NAME_LIMIT else
               f"has {len(value.encode())} bytes in UTF-8" if len(value.encode()) > 2 * NAME_LIMIT else None)
    if problem:
        raise SpecError(f"{key} = {_show(value)}: {problem}; allowed 1 to {NAME_LIMIT} printable characters "
                        "without / \\ or '..' (the name is the dataset folder sweep-<name>)")
    return value


def _table(value, key: str) -> dict:
    if not isinstance(value, dict):
        raise SpecError(f"{key} = {_show(value)}: allowed a table ([{key}])")
    return value


def _number(value, key: str, ok, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or abs(value) > sys.float_info.max or \
            not math.isfinite(value) or not ok(float(value)):   # TOML integers are unbounded: 10**400 is one
        raise SpecError(f"{key} = {_show(value)}: allowed {allowed}")
    return float(value)


def _integer(value, key: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise SpecError(f"{key} = {_show(value)}: allowed an integer {lo}..{hi}")
    return value


def _state(value, key: str) -> tuple[float, ...]:
    if not (isinstance(value, list) and len(value) % 2 == 0 and 2 <= len(value) <= 2 * MAX_LINKS):
        raise SpecError(f"{key} = {_show(value)}: allowed the scene's state: an angle, then a rate, per link "
                        "[theta1, theta2, omega1, omega2] for two links")
    n = len(value) // 2
    names = [f"theta{i + 1}" for i in range(n)] + [f"omega{i + 1}" for i in range(n)]
    for i, name in enumerate(names):
        _start_value(value[i], f"{key}[{i}] ({name})", name)
    return tuple(float(v) for v in value)


def _scene(text: str, source: str, key: str = "scene") -> str:
    """A shipped scene's name as it is; a scene file or a generated folder as an absolute path (relative ones from
    the spec's folder; from the current folder for ``--scene``)."""
    shown = f"{key} = {_show(text)}" if key == "scene" else f"{key} {_show(text)}"
    base_text = "the current folder" if source == "<command line>" else "the spec's folder"
    if "/" not in text and not text.endswith(".toml") and not text.startswith("."):
        if not SCENE_NAME.match(text):
            raise SpecError(f"{shown}: allowed the name of a generated scene (letters, digits, - and _), "
                            "a scene file (path ending in .toml) or a generated folder (a path with /)")
        return text
    if "\x00" in text or len(text) > 4096:
        raise SpecError(f"{key} = {text[:80]!r}: not a usable path (NUL or over 4096 characters)")
    path = Path(text).expanduser()
    if not path.is_absolute():
        base = Path(source).parent if source and source not in ("<spec>", "<command line>") else Path(".")
        path = base / path
    try:
        path = path.resolve()
        is_file, is_dir = path.is_file(), path.is_dir()
    except (OSError, RuntimeError) as exc:   # a loop of links, a name too long
        raise SpecError(f"{shown}: cannot be looked at ({exc.__class__.__name__}); allowed a readable scene file "
                        "or a generated folder") from None
    if text.endswith(".toml") and not is_file:
        raise SpecError(f"{shown}: no scene file at {path}; allowed a readable scene file (relative paths "
                        f"are read from {base_text})")
    if not text.endswith(".toml") and not is_dir:
        raise SpecError(f"{shown}: no generated folder at {path}; allowed a folder `selfimpact generate` "
                        f"wrote (relative paths are read from {base_text})")
    return str(path)


def _start_value(value, key: str, name: str) -> float:
    if name.startswith("omega"):
        return _number(value, key, lambda v: abs(v) <= RATE_LIMIT, f"|{name}| <= {RATE_LIMIT:g} rad/s")
    return _number(value, key, lambda v: abs(v) <= ANGLE_LIMIT, f"|{name}| <= 2 pi rad")


def _check_axis_name(name: str, where: str) -> None:
    if not re.match(r"^[A-Za-z_][A-Za-z0-9_]{0,31}(\.[A-Za-z_][A-Za-z0-9_]{0,31})?$", name):
        raise SpecError(f"{where}.{_key(name)}: not a parameter name; allowed letters, digits and _ (a stopper's "
                        "parameter: <stopper>.<name>, e.g. knee.chi)")
    if re.match(r"^(theta|omega|phi)[0-9]+$", name) and not is_start(name):
        raise SpecError(f"{where}.{name}: not a start coordinate; allowed theta1 .. theta{MAX_LINKS}, omega1 .. "
                        f"omega{MAX_LINKS}, phi2 .. phi{MAX_LINKS} (phi_i = theta_i - theta_(i-1))")


def _axis_value(name: str, value, key: str):
    if is_start(name):
        return _start_value(value, key, name if name.startswith("omega") else "theta")
    if name in INT_SOLVER:
        lo, hi = (1, 5) if name == "max_order" else (1, 10**9)
        return float(_integer(value, key, lo, hi))
    if name in ("rtol", "atol"):
        return _number(value, key, lambda v: 0 < v < 1, "0 < value < 1")
    if name in ("max_step", "dt_out", "step"):
        return _number(value, key, lambda v: v > 0, f"{name} > 0 s")
    return _number(value, key, math.isfinite, "a finite number")   # a scene parameter: the model checks its range


def _axis(name: str, value) -> Axis:
    _check_axis_name(name, "grid")
    key = f"grid.{name}"
    if isinstance(value, list):
        if not value:
            raise SpecError(f"{key} = []: allowed a non-empty list or {{start, stop, num[, scale]}}")
        return Axis(name, tuple(_axis_value(name, v, f"{key}[{i}]") for i, v in enumerate(value)))
    if isinstance(value, dict):
        _known(value, ("start", "stop", "num", "scale"), f"{key}.")
        for k in ("start", "stop", "num"):
            if k not in value:
                raise SpecError(f"{key}: missing {k}; allowed {{start = A, stop = B, num = N[, scale = "
                                "\"linear\" | \"log\"]}}")
        a = _axis_value(name, value["start"], f"{key}.start")
        b = _axis_value(name, value["stop"], f"{key}.stop")
        n = _integer(value["num"], f"{key}.num", 1, MAX_POINTS)
        scale = value.get("scale", "linear")
        if scale not in ("linear", "log"):
            raise SpecError(f"{key}.scale = {_show(scale)}: allowed linear | log")
        import numpy as np  # here, see _draw

        if scale == "log":
            if not (a > 0 and b > 0):
                raise SpecError(f"{key}: scale = \"log\" with start = {a!r}, stop = {b!r}: allowed start, stop > 0")
            vals = [float(f"{v:.14g}") for v in np.geomspace(a, b, n)]   # 0.01, not 0.010000000000000002
            vals[0], vals[-1] = a, b
        else:
            vals = _linear(a, b, n)
        if name in INT_SOLVER:
            vals = [float(round(v)) for v in vals]
        return Axis(name, tuple(vals))
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return Axis(name, (_axis_value(name, value, key),))
    raise SpecError(f"{key} = {_show(value)}: allowed a number, a list of numbers or {{start, stop, num[, scale]}}")


def _linear(a: float, b: float, n: int) -> list[float]:
    """n values from a to b, evenly, in decimal: start + i (stop - start) / (n - 1) computed from the numbers as
    written (their shortest repr) and rounded once to a float, so that 0.005 .. 1 in 200 steps gives 0.5, not
    0.49999999999999994, and the ends are the spec's own floats."""
    if n == 1:
        return [a]
    da, db = Decimal(repr(a)), Decimal(repr(b))
    with localcontext() as ctx:
        ctx.prec = 40
        step = (db - da) / (n - 1)
        return [a] + [float(da + i * step) for i in range(1, n - 1)] + [b]


def _continuation(value, grid: tuple[Axis, ...], sample: Sampling | None) -> Continuation:
    table = _table(value, "continuation")
    _known(table, CONTINUATION_KEYS, "continuation.")
    params = [a.name for a in grid if not is_start(a.name) and a.name not in SOLVER_AXES]
    if sample is not None:
        raise SpecError("[continuation] with [sample]: a continuation follows a grid axis in order; allowed "
                        "[grid] axes only")
    default = params[0] if len(params) == 1 else None
    axis = table.get("axis", default)
    if axis is None:
        raise SpecError(f"continuation.axis: not given; allowed one of the swept scene parameters "
                        f"{', '.join(params) or '(none: [grid] sweeps no scene parameter)'}")
    if axis not in params:
        why = " (a start coordinate is set by the previous run's end state)" if isinstance(axis, str) and \
            is_start(axis) else ""
        raise SpecError(f"continuation.axis = {_show(axis)}{why}: allowed a scene parameter swept in [grid]: "
                        f"{', '.join(params) or '(none)'}")
    values = next(a.values for a in grid if a.name == axis)
    if len(values) < 2:
        raise SpecError(f"continuation.axis = {axis!r}: the grid gives it {len(values)} value; allowed at least 2")
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise SpecError(f"continuation.axis = {axis!r}: the grid gives {axis} = {repeated[0]!r} more than once; "
                        "allowed distinct values (a continuation visits each value once per direction)")
    direction = table.get("direction", "both")
    if direction not in DIRECTIONS:
        raise SpecError(f"continuation.direction = {_show(direction)}: allowed {' | '.join(DIRECTIONS)}")
    return Continuation(axis, direction)


def _analysis(table: dict) -> Analysis:
    _known(table, ANALYSIS_KEYS, "analysis.")
    transient = _number(table.get("transient", 0.5), "analysis.transient", lambda v: 0 <= v < 1,
                        "0 <= transient < 1 (the share of the horizon before the section's window)")
    section = table.get("section", "theta1")
    if not isinstance(section, str) or not SECTION.match(section):
        raise SpecError(f"analysis.section = {_show(section)}: allowed a start coordinate theta<i> or omega<i>, a "
                        "joint angle phi<i> (knee = phi2) or its rate phi<i>_rate (knee_rate)")
    tolerance = _number(table.get("tolerance", 1e-3), "analysis.tolerance", lambda v: 0 < v < 1,
                        "0 < tolerance < 1 (a share of each coordinate's range)")
    max_period = _integer(table.get("max_period", 12), "analysis.max_period", 1, 100)
    lyapunov = table.get("lyapunov", False)
    if not isinstance(lyapunov, bool):
        raise SpecError(f"analysis.lyapunov = {_show(lyapunov)}: allowed true | false")
    return Analysis(transient, section, tolerance, max_period, lyapunov)


def _sampling(value) -> Sampling:
    s = _table(value, "sample")
    _known(s, ("method", "n", "seed", "ranges"), "sample.")
    method = s.get("method", "lhs")
    if method not in METHODS:
        raise SpecError(f"sample.method = {_show(method)}: allowed {' | '.join(METHODS)}")
    n = _integer(s.get("n"), "sample.n", 1, MAX_POINTS)
    seed = _integer(s.get("seed", 0), "sample.seed", 0, 2**63 - 1)
    ranges = []
    for name, bounds in _table(s.get("ranges", {}), "sample.ranges").items():
        _check_axis_name(name, "sample.ranges")
        key = f"sample.ranges.{name}"
        if not (isinstance(bounds, list) and len(bounds) == 2):
            raise SpecError(f"{key} = {_show(bounds)}: allowed [low, high]")
        lo, hi = (_axis_value(name, b, f"{key}[{i}]") for i, b in enumerate(bounds))
        if not lo < hi:
            raise SpecError(f"{key} = {_show(bounds)}: allowed low < high")
        if name in INT_SOLVER:
            raise SpecError(f"{key}: {name} is an integer option; allowed in [grid] only")
        ranges.append((name, lo, hi))
    if not ranges:
        raise SpecError("sample.ranges: empty; allowed at least one NAME = [low, high]")
    return Sampling(method, n, seed, tuple(ranges))


def _solver(table: dict) -> dict:
    _known(table, SOLVER_KEYS, "solver.")
    out = {}
    for key, value in table.items():
        if key in ("solver", "method", "linear_solver"):
            out[key] = _text(value, f"solver.{key}")   # range checked by SolverOptions.check()
        else:
            out[key] = int(_axis_value(key, value, f"solver.{key}")) if key in INT_SOLVER else \
                _axis_value(key, value, f"solver.{key}")
    return out


def _record(table: dict) -> Record:
    _known(table, RECORD_KEYS, "record.")
    trajectory = table.get("trajectory", False)
    if not isinstance(trajectory, bool):
        raise SpecError(f"record.trajectory = {trajectory!r}: allowed true | false")
    dt = _number(table.get("dt", 0.01), "record.dt", lambda v: 1e-6 <= v <= 10, "1e-6 <= dt <= 10 s")
    speed = _number(table.get("min_impact_speed", 0.0), "record.min_impact_speed", lambda v: v >= 0,
                    "min_impact_speed >= 0 rad/s")
    return Record(trajectory, dt, speed)


def _quick(table: dict, t_end: float) -> Quick:
    _known(table, QUICK_KEYS, "quick.")
    q_t = _number(table.get("t_end", min(1.0, t_end)), "quick.t_end", lambda v: 0 < v <= MAX_T_END,
                  f"0 < t_end <= {MAX_T_END:g} s")
    points = _integer(table.get("points", 6), "quick.points", 1, 10_000)
    return Quick(q_t, points)
