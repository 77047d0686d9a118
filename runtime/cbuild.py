"""Compile a scene's generated C and call it from Python through ctypes (the fastest right-hand side a
scipy user has, and the float32 check of ``stress``).

``CModel(scene).ode(x)`` etc.; buffers are preallocated, so a call costs the ctypes overhead (~1 us)
plus the C. Builds go to a cache folder keyed by the source's hash; ``subprocess.run([...])`` only.
"""

from __future__ import annotations

import ctypes
import hashlib
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .model import GENERATED, SettingError

FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")


def compiler() -> str:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        raise SettingError("no C compiler found (cc, gcc or clang): the compiled back end needs one")
    return cc


def build(c_file: Path, extra: tuple[str, ...] = (), source: str | None = None) -> Path:
    """Shared library from ``c_file`` (or from ``source`` text written beside a copy of its header)."""
    text = source if source is not None else c_file.read_text()
    key = hashlib.sha256((text + " ".join(FLAGS + extra)).encode()).hexdigest()[:16]
    cache = Path(tempfile.gettempdir()) / "selfimpact-cbuild"
    cache.mkdir(exist_ok=True)
    lib = cache / f"{c_file.stem}-{key}.so"
    if lib.exists():
        return lib
    src = cache / f"{c_file.stem}-{key}.c"
    src.write_text(text)
    header = c_file.with_suffix(".h")
    if header.exists():
        shutil.copy(header, cache / header.name)
    tmp = lib.with_suffix(".tmp.so")
    subprocess.run([compiler(), *FLAGS, *extra, "-I", str(cache), str(src), "-o", str(tmp), "-lm"],
                   check=True, capture_output=True, text=True)
    tmp.replace(lib)
    return lib


class CModel:
    """ctypes calls of ``<ident>_<quantity>(x, p, out)`` for one parameter vector."""

    def __init__(self, scene: str, params: tuple[float, ...], root: Path = GENERATED, lib: Path | None = None):
        folder = root / scene
        c_files = sorted(folder.glob("*.c"))
        if not c_files:
            raise SettingError(f"scene {scene!r}: no generated C in {folder} (is 'c' among its targets?)")
        self.ident = c_files[0].stem
        self.lib = ctypes.CDLL(str(lib or build(c_files[0])))
        self.p = np.ascontiguousarray(params, dtype=np.float64)
        self._x = np.zeros(4)
        self._ptr = ctypes.POINTER(ctypes.c_double)
        self._fns = {}

    def _fn(self, name: str, n_out: int):
        if name not in self._fns:
            fn = getattr(self.lib, f"{self.ident}_{name}")
            fn.restype = None
            out = np.zeros(n_out)
            self._fns[name] = (fn, out, out.ctypes.data_as(self._ptr))
        return self._fns[name]

    def call(self, name: str, n_out: int, x) -> np.ndarray:
        fn, out, out_ptr = self._fn(name, n_out)
        self._x[:] = x
        fn(self._x.ctypes.data_as(self._ptr), self.p.ctypes.data_as(self._ptr), out_ptr)
        return out.copy()

    def ode(self, x) -> np.ndarray:
        return self.call("ode", 4, x)

    def jac(self, x) -> np.ndarray:
        return self.call("ode_jac", 16, x).reshape(4, 4)

    def contact_torque(self, x) -> float:
        return float(self.call("contact_torque", 1, x)[0])

    def energy(self, x) -> float:
        return float(self.call("energy", 1, x)[0])
