"""Checks of the control API's arguments, before anything is built or solved.

Each check returns the value as the NLP uses it (a float, an int, a state array) or raises the engine's
``SettingError`` naming the argument, the value given and the allowed range, e.g.
``T = -1.0: allowed a finite number > 0 [s]``. Without them a NaN start reached IPOPT as NaN constraints and a
3-entry start failed inside CasADi's graph construction.
"""

from __future__ import annotations

import math

import numpy as np

from selfimpact.numeric import is_real
from selfimpact.runtime import SettingError
from selfimpact.runtime.model import Model

#: the largest iteration limit the control API's solvers take
MAX_ITER = 1_000_000


def shown(value) -> str:
    """``repr(value)``, cut to 40 characters (a 400-digit int is named, not printed)."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:30]}... ({len(text)} characters)"


def as_float(value) -> float:
    """float(value) of a real number; +-inf for one beyond the floats (an int of 400 digits)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def model(value) -> Model:
    """A generated scene (``Model.load(scene)``)."""
    if not isinstance(value, Model):
        raise SettingError(f"model = {shown(value)}: allowed a selfimpact.runtime.Model (e.g. Model.load('swing'))")
    return value


def finite(name: str, value, unit: str) -> float:
    """A finite real number (not a bool, a string or a complex)."""
    if not is_real(value) or not math.isfinite(as_float(value)):
        raise SettingError(f"{name} = {shown(value)}: allowed a finite real number [{unit}]")
    return float(value)


def positive(name: str, value, unit: str) -> float:
    """A finite real number > 0."""
    if not is_real(value) or not (math.isfinite(as_float(value)) and value > 0):
        raise SettingError(f"{name} = {shown(value)}: allowed a finite number > 0 [{unit}]")
    return float(value)


def nonnegative(name: str, value, unit: str) -> float:
    """A finite real number >= 0."""
    if not is_real(value) or not (math.isfinite(as_float(value)) and value >= 0):
        raise SettingError(f"{name} = {shown(value)}: allowed a finite number >= 0 [{unit}]")
    return float(value)


def optional_positive(name: str, value, unit: str) -> float | None:
    """None, or a finite real number > 0."""
    return None if value is None else positive(name, value, unit)


def restitution(name: str, value) -> float:
    """A restitution 0 < chi <= 1 (chi = 0 needs infinite damping)."""
    if not is_real(value) or not (0 < as_float(value) <= 1):
        raise SettingError(f"{name} = {shown(value)}: allowed 0 < {name} <= 1 (chi = 0 needs infinite damping; "
                           "use e.g. 1e-3)")
    return float(value)


def count(name: str, value, lo: int, hi: int) -> int:
    """An integer in [lo, hi] (a Python or numpy integer; not a bool, not a float such as 25.0)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= int(value) <= hi:
        raise SettingError(f"{name} = {shown(value)}: allowed an integer {lo} <= {name} <= {hi}")
    return int(value)


def flag(name: str, value) -> bool:
    """A bool (or a numpy bool): not 0, 1 or a string such as "no", which would read as true."""
    if not isinstance(value, (bool, np.bool_)):
        raise SettingError(f"{name} = {shown(value)}: allowed True or False")
    return bool(value)


def state(name: str, value, scene: Model) -> np.ndarray:
    """A state of the scene: ``scene.nx`` finite real numbers in its state order."""
    n = scene.nq
    names = f"{', '.join(scene.state_names[:n])} [rad], {', '.join(scene.state_names[n:])} [rad/s]"
    refused = f"{name} = {shown(value)}: allowed {scene.nx} finite numbers ({names})"
    if isinstance(value, (str, bytes, dict)):
        raise SettingError(refused)
    try:
        x = np.asarray(value)
        good = x.shape == (scene.nx,) and x.dtype.kind in "iuf" and bool(np.all(np.isfinite(x.astype(float))))
    except (TypeError, ValueError, OverflowError):
        good = False
    if not good:
        raise SettingError(refused)
    return x.astype(float)


def settings(value) -> dict:
    """None or a dict of free parameters by name (the engine checks the names and values)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise SettingError(f"settings = {shown(value)}: allowed a dict of name -> number, e.g. {{'m1': 7.0}}")
    return dict(value)
