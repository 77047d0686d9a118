"""Adaptive refinement along one axis: bisect the intervals where neighbouring runs differ.

Neighbours are the rows of one line (every other axis at the same value), in order along the axis; failed runs
(verdict ``error`` or ``fail``) are passed over. Two neighbours differ when their attractor differs (its kind, and
the period of a period-k orbit) or when their median impacts per cycle over the section's window differ by at
least ``jump`` (or one of them has cycles there and the other none). Each round puts one run at the middle of
every differing interval wider than ``resolution`` times the axis' span (its extent in the plan), at the shortest
decimal within 1 % of the middle (0.6625, not 0.66249999999999998: a row stores the float that ran either way);
the rounds stop after ``rounds`` or when no such interval is left. A jump between two grid values h apart is
located to a width w in log2(h / w) rounds, one run each.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from . import dataset
from .spec import INT_SOLVER, Point, Spec, SpecError, is_start

FAILED = ("error", "fail")
COLUMNS = ["index", "key", "axes", "verdict", "attractor", "period", "impacts_per_cycle_window", "refine_round"]
MAX_ROUNDS = 60          # a float's 52 bits are bisected in fewer
DEFAULT_RESOLUTION = 1e-4
DEFAULT_JUMP = 3.0


@dataclass(frozen=True)
class Refine:
    """What ``--refine`` asks: up to ``rounds`` rounds along ``axis``, down to ``resolution`` x ``span`` (the
    axis' extent in the plan), a change in the median impacts per cycle of at least ``jump``."""

    rounds: int
    axis: str
    resolution: float = DEFAULT_RESOLUTION
    jump: float = DEFAULT_JUMP
    span: float = math.nan

    @property
    def width(self) -> float:
        """The narrowest interval that is still bisected, in the axis' unit."""
        return self.resolution * self.span


@dataclass(frozen=True)
class Change:
    """Two neighbours that differ: the line (the other axes' values), the interval and each side's signature."""

    line: tuple[tuple[str, float], ...]
    lo: float
    hi: float
    before: str
    after: str

    @property
    def width(self) -> float:
        return self.hi - self.lo

    def describe(self, axis: str) -> str:
        where = "".join(f", {k} = {v:g}" for k, v in self.line)
        return f"{axis} in [{self.lo!r}, {self.hi!r}] (width {self.width:.3g}{where}): {self.before} -> {self.after}"


def default_axis(spec: Spec) -> str:
    """chi when swept, else the first swept parameter, else the first axis."""
    params = [a for a in spec.axes if not is_start(a)]
    return "chi" if "chi" in spec.axes else (params[0] if params else spec.axes[0])


def check(spec: Spec, points: list[Point], rounds: int, axis: str | None, resolution: float,
          jump: float) -> Refine | None:
    """The refinement ``--refine ROUNDS`` asks for (None for 0 rounds); SpecError naming the option otherwise."""
    if isinstance(rounds, bool) or not isinstance(rounds, int) or not 0 <= rounds <= MAX_ROUNDS:
        raise SpecError(f"--refine {rounds!r}: allowed a number of rounds 0..{MAX_ROUNDS}")
    if not (isinstance(resolution, float) and math.isfinite(resolution) and 0 < resolution < 1):
        raise SpecError(f"--refine-resolution {resolution!r}: allowed 0 < R < 1 (a share of the axis' span; "
                        f"default {DEFAULT_RESOLUTION:g})")
    if not (isinstance(jump, float) and math.isfinite(jump) and jump > 0):
        raise SpecError(f"--refine-jump {jump!r}: allowed a change in impacts per cycle > 0 (default "
                        f"{DEFAULT_JUMP:g})")
    if axis is not None and axis not in spec.axes:
        raise SpecError(f"--refine-axis {axis!r}: not an axis of the spec; allowed {', '.join(spec.axes)}")
    if rounds == 0:
        return None
    axis = axis or default_axis(spec)
    if axis in INT_SOLVER:
        raise SpecError(f"--refine-axis {axis!r}: an integer solver option cannot be bisected; allowed "
                        + ", ".join(a for a in spec.axes if a not in INT_SOLVER))
    values = sorted({dict(p.axes)[axis] for p in points if axis in dict(p.axes)})
    if len(values) < 2:
        raise SpecError(f"--refine {rounds}: the axis {axis} has {len(values)} value in this plan; allowed an axis "
                        "with at least two values (--refine-axis NAME, or no --quick / --stride that thins it)")
    return Refine(rounds, axis, resolution, jump, values[-1] - values[0])


def rows(out: str | Path) -> list[dict]:
    """The rows refinement reads, from every runs part of the dataset."""
    return dataset.read_runs(out, columns=COLUMNS).to_pylist()


def signature(row: dict) -> tuple[str, float]:
    """(the attractor's label, the median impacts per cycle in the window; nan without cycles)."""
    kind = row.get("attractor") or "none"
    label = f"{kind}-{row['period']}" if kind == "period" and row.get("period") else kind
    ipc = row.get("impacts_per_cycle_window")
    return label, math.nan if ipc is None else float(ipc)


def differ(a: tuple[str, float], b: tuple[str, float], jump: float) -> bool:
    if a[0] != b[0]:
        return True
    na, nb = math.isnan(a[1]), math.isnan(b[1])
    return na != nb if na or nb else abs(a[1] - b[1]) >= jump


def _text(sig: tuple[str, float]) -> str:
    return f"{sig[0]}, {'no cycles' if math.isnan(sig[1]) else f'{sig[1]:g} impacts per cycle'}"


def _lines(table: list[dict], axis: str) -> dict[tuple, list[tuple[float, dict]]]:
    lines: dict[tuple, list[tuple[float, dict]]] = defaultdict(list)
    for row in table:
        values = {a["name"]: a["value"] for a in row.get("axes") or []}
        if axis in values:
            lines[tuple(sorted((k, v) for k, v in values.items() if k != axis))].append((values[axis], row))
    for line in lines.values():
        line.sort(key=lambda item: item[0])
    return lines


def changes(table: list[dict], options: Refine) -> list[Change]:
    """Every pair of neighbours (failed runs passed over) that differ, line by line, in order along the axis."""
    out = []
    for line, items in sorted(_lines(table, options.axis).items()):
        ok = [(v, signature(r)) for v, r in items if r.get("verdict") not in FAILED]
        for (a, sa), (b, sb) in zip(ok, ok[1:]):
            if differ(sa, sb, options.jump):
                out.append(Change(line, a, b, _text(sa), _text(sb)))
    return out


def midpoint(a: float, b: float) -> float:
    """The shortest decimal strictly between a < b within 1 % of (b - a) of the middle (the middle itself if
    none)."""
    m = a + (b - a) / 2
    for digits in range(1, 18):
        c = float(f"{m:.{digits}g}")
        if a < c < b and abs(c - m) <= 0.01 * (b - a):
            return c
    return m


def midpoints(spec: Spec, options: Refine, table: list[dict], start: int, x0: tuple) -> list[Point]:
    """The next round's runs: the middle of every differing interval wider than ``options.width``, numbered from
    ``start`` (none where a run, failed or not, already sits)."""
    taken = {(line, v) for line, items in _lines(table, options.axis).items() for v, _ in items}
    out = []
    for c in changes(table, options):
        if c.width <= options.width:
            continue
        m = midpoint(c.lo, c.hi)
        if (c.line, m) in taken or not c.lo < m < c.hi:
            continue
        taken.add((c.line, m))
        out.append(spec.point(start + len(out), dict(c.line) | {options.axis: m}, x0))
    return out
