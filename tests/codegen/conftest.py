"""Helpers: compile generated C into a shared library and load the generated CasADi module."""

import ctypes
import importlib.util
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC", "-shared"]


def compile_scene(c_file: Path, out_dir: Path, extra: tuple[str, ...] = ()) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    lib = out_dir / (c_file.stem + ".so")
    subprocess.run([cc, *STRICT, *extra, str(c_file), "-o", str(lib), "-lm"], check=True,
                   capture_output=True, text=True)
    return lib


def load_casadi_module(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class CFunctions:
    """Call <ident>_<name>(const double*, ..., double*) from a compiled library."""

    def __init__(self, lib_path: Path, ident: str):
        self.lib = ctypes.CDLL(str(lib_path))
        self.ident = ident

    def __call__(self, name: str, n_out: int, *args: np.ndarray) -> np.ndarray:
        fn = getattr(self.lib, f"{self.ident}_{name}")
        arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in args]
        out = np.zeros(n_out)
        ptr = ctypes.POINTER(ctypes.c_double)
        fn.restype = None
        fn(*[a.ctypes.data_as(ptr) for a in arrays], out.ctypes.data_as(ptr))
        return out
