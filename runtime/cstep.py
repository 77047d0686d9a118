"""The generated rigid-impact step (``generated/<scene>/<prefix>_step.c``) from Python through ctypes: a fast
rigid mode with a fixed step h, built and loaded by ``cbuild`` (private cache, hash-checked).

The structs are laid out from the manifest's ``step`` entry (parameter fields in order, the event cap), never
assumed. State order x = (theta1, theta2 [rad], omega1, omega2 [rad/s]); times in s; energies in J.
"""

from __future__ import annotations

import ctypes
import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import cbuild
from .model import GENERATED, SettingError, scene_folder

_SCALARS = {"double": ctypes.c_double, "float": ctypes.c_float}


@dataclass(frozen=True)
class StepImpact:
    t: float            # s
    v_before: float     # closing gap rate [rad/s]
    v_after: float      # gap rate after [rad/s]
    energy_after: float  # T + V [J]


class CStep:
    """``CStep(scene, c_type="double")``: ``params`` holds the struct with the scene's defaults (set fields by
    name: ``cs.set(chi=0.3)``); ``step(x, h, u)`` advances one call; ``run(x0, t_end, h)`` a whole horizon."""

    def __init__(self, scene: str | Path, c_type: str = "double", root: Path = GENERATED,
                 extra: tuple[str, ...] = ()):
        folder = scene_folder(scene, root)
        try:
            manifest = json.loads((folder / "manifest.json").read_text())
        except OSError:
            raise SettingError(f"scene {str(scene)!r}: no generated manifest.json in {folder}") from None
        spec = manifest.get("step")
        if not spec:
            raise SettingError(f"scene {str(scene)!r}: no generated step (it needs the C target and a stopper)")
        if c_type not in spec["builds"]:
            raise SettingError(f"scene {str(scene)!r}: no {c_type} step; it has {', '.join(spec['builds'])}")
        build = spec["builds"][c_type]
        self.scene, self.c_type, self.max_events = manifest["scene"], c_type, int(spec["max_events"])
        self.inputs = tuple(spec["inputs"])
        scalar = _SCALARS[c_type]
        self._scalar, self._dtype = scalar, np.float64 if c_type == "double" else np.float32
        self.Params = type("Params", (ctypes.Structure,), {"_fields_": [(n, scalar) for n in spec["params"]]})
        n = self.max_events
        self.Info = type("Info", (ctypes.Structure,), {"_fields_": [
            ("impacts", ctypes.c_int), ("separations", ctypes.c_int), ("sticking", ctypes.c_int),
            ("capped", ctypes.c_int), ("projected", ctypes.c_int), ("t_impact", scalar * n),
            ("v_before", scalar * n), ("v_after", scalar * n), ("energy_after", scalar * n)]})
        c_file = folder / build["source"]
        header = folder / build["header"]
        key = cbuild.source_hash(c_file.read_text(), header.read_text(), extra)
        self.lib = cbuild.load(cbuild.build(c_file, extra), key)
        prefix = build["prefix"]
        arr = ctypes.POINTER(scalar)
        self._step = getattr(self.lib, prefix)
        self._step.restype = ctypes.c_int
        self._step.argtypes = ([ctypes.POINTER(self.Params), arr] + ([arr] if self.inputs else [])
                               + [scalar, arr, ctypes.POINTER(self.Info)])
        self._energy = getattr(self.lib, f"{prefix}_energy")
        self._energy.restype = scalar
        self._energy.argtypes = [ctypes.POINTER(self.Params), arr]
        default = getattr(self.lib, f"{prefix}_params_default")
        default.argtypes = [ctypes.POINTER(self.Params)]
        self.params = self.Params()
        default(ctypes.byref(self.params))
        self.info = self.Info()
        self._x = (scalar * 4)()
        self._u = (scalar * max(1, len(self.inputs)))()

    def set(self, **values: float) -> None:
        """Set parameter fields by name (chi, resting_speed, contact_tolerance and the scene's free ones)."""
        names = [f for f, _ in self.Params._fields_]
        for name, value in values.items():
            if name not in names:
                raise SettingError(f"step of {self.scene!r} has no parameter {name!r} (it has: {', '.join(names)})")
            setattr(self.params, name, float(value))

    def energy(self, x) -> float:
        self._x[:] = [float(v) for v in x]
        return float(self._energy(ctypes.byref(self.params), self._x))

    def step(self, x, h: float, u=None) -> tuple[np.ndarray, int]:
        """One call: (x_next, return code: 0, 1 at the event cap, -1 bad input); details in ``self.info``."""
        self._x[:] = [float(v) for v in x]
        if self.inputs:
            self._u[:] = [0.0] * len(self.inputs) if u is None else [float(v) for v in u]
            rc = self._step(ctypes.byref(self.params), self._x, self._u, h, self._x, ctypes.byref(self.info))
        else:
            rc = self._step(ctypes.byref(self.params), self._x, h, self._x, ctypes.byref(self.info))
        return np.array(self._x[:], dtype=np.float64), int(rc)

    def run(self, x0, t_end: float, h: float, u=None) -> tuple[np.ndarray, np.ndarray, list[StepImpact]]:
        """Fixed steps of h from t = 0 to t_end: sample times (n,), states (n, 4) and every impact."""
        steps = int(round(t_end / h))
        xs = np.empty((steps + 1, 4))
        xs[0] = x0
        impacts: list[StepImpact] = []
        # the same calls as ``step`` in a loop, without its per-call conversions: the state stays in one ctypes
        # array (x_next aliases x, which the C allows) and is copied out through a numpy view (measured: ~8 us
        # per call through ``step``, ~1.5 us here)
        x = self._scalar * 4
        x = x(*[float(v) for v in x0])
        view = np.frombuffer(x, dtype=self._dtype)
        p, info, hs = ctypes.byref(self.params), ctypes.byref(self.info), self._scalar(h)
        if self.inputs:
            self._u[:] = [0.0] * len(self.inputs) if u is None else [float(v) for v in u]
            call = functools.partial(self._step, p, x, self._u, hs, x, info)
        else:
            call = functools.partial(self._step, p, x, hs, x, info)
        rec = self.info
        for k in range(steps):
            call()
            xs[k + 1] = view
            if rec.impacts:
                for i in range(min(rec.impacts, self.max_events)):
                    impacts.append(StepImpact(k * h + rec.t_impact[i], rec.v_before[i], rec.v_after[i],
                                              rec.energy_after[i]))
        return np.arange(steps + 1) * h, xs, impacts
