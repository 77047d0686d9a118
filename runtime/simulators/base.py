"""The simulator protocol and its registry, keyed by method and solver (scipy ``integrate._ivp`` style).

A simulator takes a ``Plant`` (a scene at one parameter set) and ``SolverOptions``; ``run(x0, t_end, t0,
progress)`` returns a ``SimResult`` or raises ``IntegrationError`` carrying the partial one; ``describe()`` says
what ran (recorded in the run's metadata). Methods: ``compliant`` (the scene's smooth contact), ``sticking``
(compliant with the rigid sticking mode), ``rigid`` (event-driven Newton impacts). ``select`` refuses a method and
solver no simulator honours: nothing is replaced silently.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import SettingError
from ..result import SimResult

METHODS = ("compliant", "sticking", "rigid")


@runtime_checkable
class Simulator(Protocol):
    """What ``simulate`` asks of a simulator."""

    mode: str

    def run(self, x0: np.ndarray, t_end: float, t0: float = 0.0, progress=None) -> SimResult: ...

    def describe(self) -> dict: ...


#: (method, solver) -> simulator class
REGISTRY: dict[tuple[str, str], type] = {}


def register(method: str, solvers: tuple[str, ...]):
    """Class decorator: the class runs ``method`` with each of ``solvers``."""
    def add(cls):
        for solver in solvers:
            REGISTRY[(method, solver)] = cls
        return cls
    return add


def select(method: str, solver: str) -> type:
    """The simulator class of ``method`` with ``solver``; SettingError naming what is allowed when there is none."""
    cls = REGISTRY.get((method, solver))
    if cls is None:
        allowed = sorted(s for m, s in REGISTRY if m == method)
        mode = "rigid" if method == "rigid" else "compliant"
        raise SettingError(f"solver option solver = {solver!r}: the {mode} mode runs with "
                           f"{' | '.join(allowed)}" + ("; solver 'cstep' is the rigid mode's (mode='rigid')"
                                                        if solver == "cstep" else ""))
    return cls
