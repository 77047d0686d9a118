"""The scene's ``[step]`` table: options of the generated bounded-time rigid-impact step (derive/step.py).

Kept apart from ``scene.py`` so that the scene parser only calls ``parse`` with its own reader (which
names the file, the key, the value and what is allowed in every error).
"""

from __future__ import annotations

from dataclasses import dataclass

KEYS = {"enabled", "substeps", "max_events", "resting_speed"}


@dataclass(frozen=True)
class StepOptions:
    """enabled: emit ``<prefix>_step.c/.h`` (scenes with the C target and a stopper; default true).
    substeps: RK4 steps of free flight per call (fixed; the call's cost grows linearly with it).
    max_events: impacts plus separations handled per call; at the cap the impact is made plastic and the
    rest of the call is locked (pressing) or free without events, and the info struct says so.
    resting_speed: rad/s; an impact leaving less opening speed, with the knee pressed in, is made plastic
    and the links stick (the Python rigid mode's RESTING_SPEED)."""

    enabled: bool = True
    substeps: int = 1
    max_events: int = 8
    resting_speed: float = 1e-5


def _integer(reader, key: str, default: int, lo: int, hi: int) -> int:
    if key not in reader.table:
        return default
    v = reader.table[key]
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        reader.fail(key, v, f"allowed: an integer {lo} <= {key} <= {hi}")
    return int(v)


def parse(reader) -> StepOptions:
    """The options from a scene reader over the ``[step]`` table (unknown keys already refused)."""
    return StepOptions(
        enabled=reader.boolean("enabled", True),
        substeps=_integer(reader, "substeps", 1, 1, 1000),
        max_events=_integer(reader, "max_events", 8, 1, 64),
        resting_speed=reader.number("resting_speed", 1e-5, ok=lambda v: 0 < v < 1,
                                    allowed="0 < resting_speed < 1 rad/s"),
    )
