"""Stopping a run cleanly on SIGINT or SIGTERM.

A signal only sets a flag (``request``); the simulators look at it between integrator calls (every
output chunk, ~0.5 s of simulated time, well under a second of wall time) and the impact finder between
contact windows, so a run stops within about a second, keeps what it computed and is marked
'interrupted'. Nothing is torn mid-write: saving never looks at the flag.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

#: exit codes of a run stopped by a signal (128 + the signal number, the shell's convention)
EXIT_CODES = {"SIGINT": 130, "SIGTERM": 143}

_requested: str | None = None


class Interrupted(Exception):
    """Raised by ``check`` once a stop was requested; ``args[0]`` names the signal."""


def request(name: str) -> None:
    global _requested
    _requested = name


def requested() -> str | None:
    """The name of the signal that asked to stop, or None."""
    return _requested


def check() -> None:
    if _requested is not None:
        raise Interrupted(_requested)


@contextmanager
def handle_signals() -> Iterator[None]:
    """SIGINT and SIGTERM request a stop instead of killing the process, for the duration of the block."""
    global _requested
    _requested = None
    previous = {}

    def handler(signum, _frame):
        request(signal.Signals(signum).name)

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
