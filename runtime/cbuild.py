"""Compile a scene's generated C and call it from Python through ctypes (the fastest right-hand side a
scipy user has, and the float32 check of ``stress``).

Every call is built from the signatures the generator wrote into ``generated/<scene>/manifest.json``
(``"signatures"`` -> ``"c"``, ``"c_builds"``): argument names, sizes and order come from there, never
from an assumption such as "every function takes (x, p, out)". ``CModel(scene, params)`` binds the
free parameters p; ``model.ode(x)``, ``model.knee_gap(x)`` or ``model.function(name)(x, ...)`` call
one function with preallocated buffers (a call costs the ctypes overhead, ~1 us, plus the C).

Builds go to a private per-user cache (mode 0700, owned by the user, else refused). A library is
loaded only when the record beside it holds the sha256 of its source, header, compiler and flags and
the library's own sha256 still matches. ``subprocess.run([...], check=True)`` only.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import stat
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .model import GENERATED, SettingError, scene_folder

FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")

#: the cache folder; None: $XDG_CACHE_HOME/selfimpact/cbuild, else ~/.cache/selfimpact/cbuild
CACHE: Path | None = None

_SCALARS = {"double": (ctypes.c_double, np.float64), "float": (ctypes.c_float, np.float32)}


def compiler() -> str:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        raise SettingError("no C compiler found (cc, gcc or clang): the compiled back end needs one")
    return cc


def _default_cache() -> Path:
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "selfimpact" / "cbuild"


def cache_dir() -> Path:
    """The private build folder: created with mode 0700; refused unless it is a real directory owned
    by the current user (a looser mode on one's own folder is tightened to 0700)."""
    folder = CACHE or _default_cache()
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError as exc:
        raise SettingError(f"C build cache {folder}: cannot create it ({exc}); set "
                           "selfimpact.runtime.cbuild.CACHE to a folder of your own") from exc
    info = os.lstat(folder)
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
        raise SettingError(f"C build cache {folder}: not a directory (or a symbolic link); remove it")
    if info.st_uid != os.getuid():
        raise SettingError(f"C build cache {folder}: owned by uid {info.st_uid}, not by you (uid {os.getuid()}); "
                           "a library from it could run someone else's code. Remove it or set "
                           "selfimpact.runtime.cbuild.CACHE to a folder of your own")
    if stat.S_IMODE(info.st_mode) != 0o700:
        os.chmod(folder, 0o700)
    return folder


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def source_hash(text: str, header: str, extra: tuple[str, ...] = ()) -> str:
    """sha256 of what a build depends on: the source, its header, the compiler and the flags."""
    parts = (text, header, compiler(), " ".join(FLAGS + tuple(extra)))
    return _sha256("\0".join(parts).encode())


def _record(lib: Path) -> Path:
    return lib.with_suffix(".json")


def verified(lib: Path, key: str) -> bool:
    """True when the record beside ``lib`` names ``key`` as its source hash and the library's bytes
    still have the recorded sha256."""
    try:
        record = json.loads(_record(lib).read_text())
        return record.get("source_sha256") == key and record.get("library_sha256") == _sha256(lib.read_bytes())
    except (OSError, ValueError):
        return False


def build(c_file: Path, extra: tuple[str, ...] = (), source: str | None = None) -> Path:
    """Shared library from ``c_file`` (or from ``source`` text compiled beside a copy of its header),
    in the private cache; rebuilt unless the recorded hashes match."""
    text = source if source is not None else c_file.read_text()
    header = c_file.with_suffix(".h")
    header_text = header.read_text() if header.exists() else ""
    key = source_hash(text, header_text, extra)
    cache = cache_dir()
    lib = cache / f"{c_file.stem}-{key[:16]}.so"
    if lib.exists() and verified(lib, key):
        return lib
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        work = Path(tmp)
        src = work / c_file.name
        src.write_text(text)
        if header_text:
            (work / header.name).write_text(header_text)
        out = work / "lib.so"
        done = subprocess.run([compiler(), *FLAGS, *extra, "-I", str(work), str(src), "-o", str(out), "-lm"],
                              capture_output=True, text=True)
        if done.returncode != 0:
            raise SettingError(f"compiling {c_file.name} failed ({' '.join(FLAGS + tuple(extra))}):\n{done.stderr}")
        record = work / "record.json"
        record.write_text(json.dumps({"source": c_file.name, "source_sha256": key,
                                      "flags": list(FLAGS + tuple(extra)),
                                      "library_sha256": _sha256(out.read_bytes())}, indent=2) + "\n")
        os.replace(out, lib)
        os.replace(record, _record(lib))
    return lib


def load(lib: Path, key: str) -> ctypes.CDLL:
    """Load ``lib`` only if its record matches ``key`` (see ``verified``)."""
    if not verified(lib, key):
        raise SettingError(f"{lib}: its record does not match the source and flags (or the library changed "
                           "since it was built); not loading it. Build it with cbuild.build()")
    return ctypes.CDLL(str(lib))


class CFunction:
    """One generated C function, called with the arguments its signature lists.

    ``raw(*arrays)`` takes every argument in signature order; calling the object takes them all but
    ``p``, which the model binds. Arguments are copied into preallocated buffers of the build's scalar
    type; the result is a new float64 array of the output's size."""

    def __init__(self, lib: ctypes.CDLL, symbol: str, name: str, signature: dict, scalar: str, params: np.ndarray):
        self.name, self.symbol, self.signature = name, symbol, signature
        self.doc = signature["doc"]
        self.args = tuple(signature["args"])
        (self.output,) = signature["outputs"]
        c_type, self._dtype = _SCALARS[scalar]
        pointer = ctypes.POINTER(c_type)
        self._fn = getattr(lib, symbol)
        self._fn.restype = None
        self._fn.argtypes = [pointer] * (len(self.args) + 1)
        self._buffers = [np.zeros(a["size"], dtype=self._dtype) for a in self.args]
        self._out = np.zeros(self.output["size"], dtype=self._dtype)
        self._pointers = [b.ctypes.data_as(pointer) for b in (*self._buffers, self._out)]
        self.bound = tuple(a["name"] for a in self.args if a["name"] != "p")
        self._p_index = next((i for i, a in enumerate(self.args) if a["name"] == "p"), None)
        self._slots = [i for i in range(len(self.args)) if i != self._p_index]
        self._params = params
        if self._p_index is not None:
            self._set(self._p_index, params)

    def _set(self, i: int, value) -> None:
        arg = self.args[i]
        flat = np.asarray(value, dtype=np.float64).ravel()
        if flat.size != arg["size"]:
            raise SettingError(f"{self.symbol}: argument {arg['name']} has {flat.size} entries, expected "
                               f"{arg['size']} ({', '.join(arg['entries']) or 'none'})")
        self._buffers[i][:] = flat

    def raw(self, *values) -> np.ndarray:
        """Call with every argument, p included, in signature order."""
        if len(values) != len(self.args):
            raise SettingError(f"{self.symbol} takes {len(self.args)} arguments "
                               f"({', '.join(a['name'] for a in self.args)}), got {len(values)}")
        for i, value in enumerate(values):
            self._set(i, value)
        return self._invoke()

    def __call__(self, *values) -> np.ndarray:
        """Call with every argument but p (bound by the model), in signature order."""
        if len(values) != len(self.bound):
            raise SettingError(f"{self.symbol} takes {len(self.bound)} arguments besides p "
                               f"({', '.join(self.bound)}), got {len(values)}")
        for i, value in zip(self._slots, values, strict=True):
            self._set(i, value)
        if self._p_index is not None:  # raw() may have passed another p
            self._buffers[self._p_index][:] = self._params
        return self._invoke()

    def _invoke(self) -> np.ndarray:
        self._fn(*self._pointers)
        return self._out.astype(np.float64)


class CModel:
    """The compiled C of one scene and one scalar type, with the free parameters bound.

    ``CModel(scene_or_folder, params=(), c_type="double")``: ``scene`` is a name under ``root`` or a
    generated folder; ``params`` the free parameters in the scene's order (empty when none are free);
    ``c_type`` one of the scene's ``c_types`` (manifest.json). ``lib`` reuses a library made by
    ``build`` with the default flags; ``extra`` adds compiler flags. State order everywhere:
    x = (theta1, theta2 [rad], omega1, omega2 [rad/s])."""

    def __init__(self, scene: str | Path, params=(), c_type: str = "double", root: Path = GENERATED,
                 lib: Path | None = None, extra: tuple[str, ...] = ()):
        folder = scene_folder(scene, root)
        try:
            manifest = json.loads((folder / "manifest.json").read_text())
        except OSError:
            raise SettingError(f"scene {str(scene)!r}: no generated manifest.json in {folder} "
                               "(run `selfimpact generate SCENE` first)") from None
        builds = manifest.get("c_builds", {})
        if not builds:
            raise SettingError(f"scene {str(scene)!r}: no generated C in {folder} (is 'c' among its targets?)")
        if c_type not in builds:
            raise SettingError(f"scene {str(scene)!r}: c_type {c_type!r} is not built; it has "
                               f"{', '.join(builds)} (add it to the scene's c_types and regenerate)")
        spec = builds[c_type]
        self.scene, self.c_type, self.prefix = manifest["scene"], c_type, spec["prefix"]
        self.free: tuple[str, ...] = tuple(manifest["free"])
        self.params = np.asarray(params, dtype=np.float64).ravel()
        if self.params.size != len(self.free):
            raise SettingError(f"scene {self.scene!r}: {self.params.size} parameters given, expected "
                               f"{len(self.free)} ({', '.join(self.free) or 'none: every parameter is baked'})")
        c_file = folder / spec["source"]
        header = folder / spec["header"]
        key = source_hash(c_file.read_text(), header.read_text() if header.exists() else "", extra)
        self.path = lib or build(c_file, extra)
        self.lib = load(self.path, key)
        self.signatures: dict[str, dict] = manifest["signatures"]["c"]
        self.functions = {name: CFunction(self.lib, f"{self.prefix}_{name}", name, sig, spec["scalar"], self.params)
                          for name, sig in self.signatures.items()}

    @property
    def ident(self) -> str:
        return self.prefix

    def function(self, name: str) -> CFunction:
        if name not in self.functions:
            raise SettingError(f"scene {self.scene!r} has no C function {name!r} (it has: {', '.join(self.functions)})")
        return self.functions[name]

    def __getattr__(self, name: str) -> CFunction:
        functions = self.__dict__.get("functions", {})
        if name in functions:
            return functions[name]
        raise AttributeError(f"CModel of {self.__dict__.get('scene')!r} has no attribute or C function {name!r}")

    def call(self, name: str, *values) -> np.ndarray:
        """``name`` with every argument but p, in signature order."""
        return self.function(name)(*values)

    def _with_inputs(self, name: str, x, u) -> np.ndarray:
        f = self.function(name)
        if "u" not in f.bound:
            if u is not None:
                raise SettingError(f"scene {self.scene!r}: {f.symbol} takes no inputs u")
            return f(x)
        size = next(a["size"] for a in f.args if a["name"] == "u")
        return f(x, np.zeros(size) if u is None else u)

    def ode(self, x, u=None) -> np.ndarray:
        """xdot [rad/s, rad/s^2] at x; u: joint torques [N m] where the scene has inputs (default 0)."""
        return self._with_inputs("ode", x, u)

    def jac(self, x, u=None) -> np.ndarray:
        """d xdot / dx as an NX x NX array (the scene needs ``jacobian = true``)."""
        n = int(np.sqrt(self.function("ode_jac").output["size"]))
        return self._with_inputs("ode_jac", x, u).reshape(n, n)

    def contact_torque(self, x) -> float:
        """Switched contact torque on the upper link [N m]."""
        return float(self.call("contact_torque", x)[0])

    def energy(self, x) -> float:
        """Total energy [J]."""
        return float(self.call("energy", x)[0])
