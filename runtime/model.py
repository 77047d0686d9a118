"""Load a generated scene and turn user settings into the parameter vector of its CasADi Functions.

The runtime reads ``generated/<scene>/<ident>_casadi.py`` by path (it never imports SymPy or
``derive``). A scene file (``*.toml``) is generated on demand, by the ``selfimpact generate`` command in a
subprocess, into a private per-user cache keyed by the file's content (``scene_cache_dir``). State order
everywhere: x = (theta1 .. thetaN [rad], omega1 .. omegaN [rad/s]), N = ``Model.nq`` links proximal to distal.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import math
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
import threading
import warnings
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from types import ModuleType

import casadi as ca
import numpy as np

from selfimpact.numeric import SINGULAR, bisect_decreasing, finite, ldl

from .contact import Contact, damping, damping_ratio, frequency
from .errors import SettingError

GENERATED = Path(__file__).resolve().parent.parent / "generated"
_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")

#: the parameters by their role (a stopper's ``<name>.<role>``, the two-link format's bare chi, k, ...) or stem
#: (``m3``, ``J2``): (test, text)
_ROLES = {
    "chi": (lambda v: 0 < v <= 1, "0 < chi <= 1 (chi = 0 needs infinite damping; use e.g. 1e-3)"),
    "xi": (lambda v: v >= 0, "xi >= 0 (the damping ratio)"), "c": (lambda v: v >= 0, "c >= 0 N m s/rad"),
    "k": (lambda v: v > 0, "k > 0 N m/rad"), "r": (lambda v: v > 0, "r > 0 (switch steepness)"),
    "angle": (lambda v: -math.pi < v <= math.pi, "-pi < angle <= pi rad"),
    "m": (lambda v: v > 0, "> 0 kg"), "l": (lambda v: v > 0, "> 0 m"), "d": (lambda v: v >= 0, ">= 0 m"),
    "J": (lambda v: v >= 0, ">= 0 kg m^2"), "g": (lambda v: v >= 0, "g >= 0 m/s^2"),
}
#: the settings that change the geometry (checked together: a centre of mass within its link, a regular mass
#: matrix, a lower limit below the upper one)
_GEOMETRIC = re.compile(r"^[mldJ][0-9]+$|^phi_s$|\.angle$")


def _allowed(name: str) -> tuple:
    """(test, text) of a setting's range, by its name: a stopper's role (``knee.k``, or the two-link format's bare
    ``k``), or a geometry stem (``m3``)."""
    if name == "phi_s":                                    # the two-link format's stopper angle
        return (lambda v: -math.pi < v <= math.pi), "-pi < phi_s <= pi rad"
    role = name.rpartition(".")[2] if "." in name else name.rstrip("0123456789")
    ok, text = _ROLES[role]
    return ok, (f"{name} {text}" if role in ("m", "l", "d", "J") else text)


_OWN_ARGUMENTS = ("restitution", "contact_end", "effective_inertia", "damping_ratio", "damping")


def _with_p(f: ca.Function) -> ca.Function:
    """Give a model Function of a scene without free parameters an empty trailing ``p``, so that every
    caller can pass (x, [xdot,] [u,] p) whatever the scene."""
    if f.name() in _OWN_ARGUMENTS or "p" in f.name_in():
        return f
    args = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
    p = ca.SX.sym("p", 0)
    return ca.Function(f.name(), [*args, p], f.call(args), [*f.name_in(), "p"], f.name_out())


class SceneFileWarning(UserWarning):
    """A scene file generated on demand whose settings are in a known trap (the generator's warning)."""


#: the folder of scenes generated on demand; None: $XDG_CACHE_HOME/selfimpact/scenes, else
#: ~/.cache/selfimpact/scenes
SCENE_CACHE: Path | None = None


def _default_scene_cache() -> Path:
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "selfimpact" / "scenes"


def scene_cache_dir() -> Path:
    """The private folder of scenes generated on demand: created with mode 0700; refused unless it is a
    real directory owned by the current user (generated code from it runs when loaded)."""
    folder = SCENE_CACHE or _default_scene_cache()
    try:
        folder.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError as exc:
        raise SettingError(f"scene cache {folder}: cannot create it ({exc}); set XDG_CACHE_HOME or "
                           "selfimpact.runtime.model.SCENE_CACHE to a folder of your own") from exc
    info = os.lstat(folder)
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
        raise SettingError(f"scene cache {folder}: not a directory (or a symbolic link); remove it")
    if info.st_uid != os.getuid():
        raise SettingError(f"scene cache {folder}: owned by uid {info.st_uid}, not by you (uid {os.getuid()}); "
                           "code generated there could be someone else's. Remove it or set XDG_CACHE_HOME to a "
                           "folder of your own")
    if stat.S_IMODE(info.st_mode) != 0o700:
        os.chmod(folder, 0o700)
    return folder


@functools.lru_cache(maxsize=1)
def _generator_digest() -> bytes:
    """sha256 over the derivation's and the templates' files, by name (read as files: the runtime never imports
    ``derive``): an editable install whose derivation changed must not serve code an older one generated."""
    root = GENERATED.parent
    h = hashlib.sha256()
    for f in sorted((root / "derive").glob("*.py")) + sorted((root / "templates").glob("*.jinja")):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.digest()


def scene_key(data: bytes) -> str:
    """The cache key of a scene file: sha256 over the selfimpact version, the generator's files
    (``_generator_digest``) and the file's bytes (32 hex digits)."""
    version = metadata.version("selfimpact")
    return hashlib.sha256(f"selfimpact {version}\0".encode() + _generator_digest() + data).hexdigest()[:32]


def _generated_in(folder: Path) -> Path | None:
    found = sorted(p.parent for p in folder.glob("*/manifest.json")) if folder.is_dir() else []
    return found[0] if len(found) == 1 else None


def generate_scene_file(path: Path) -> Path:
    """The generated folder of a scene file, from the cache when its content was generated before, else
    generated now (``selfimpact generate FILE --out ...`` in a subprocess, into a staging folder renamed
    into place, so that concurrent loads never see half a folder). Bad scene files raise SettingError with
    the generator's message (file, key, value and allowed range)."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SettingError(f"scene file {str(path)!r}: cannot read it ({exc.strerror or exc})") from None
    cache = scene_cache_dir()
    final = cache / scene_key(data)
    have = _generated_in(final)
    if have is not None:
        return have
    if final.exists():     # a broken entry of our own private cache (interrupted by hand): redo it
        shutil.rmtree(final)
    staging = Path(tempfile.mkdtemp(dir=cache, prefix=".generating-"))
    try:
        copy = staging / path.name   # generate what was hashed, even if the file changes meanwhile
        copy.write_bytes(data)
        done = subprocess.run([sys.executable, "-m", "selfimpact.cli", "generate", copy.name, "--out", "."],
                              cwd=staging, capture_output=True, text=True)
        if done.returncode != 0:
            message = done.stderr.strip().removeprefix("selfimpact generate: error: ")
            raise SettingError(message or f"scene file {str(path)!r}: generation failed (exit {done.returncode})")
        for line in done.stderr.splitlines():   # the scene's known traps (soft switch, ...), as the CLI says them
            if line.startswith("warning: "):
                warnings.warn(line.removeprefix("warning: "), SceneFileWarning, stacklevel=3)
        try:
            staging.rename(final)
        except OSError:   # another process generated it first: use theirs
            if _generated_in(final) is None:
                raise
        return _generated_in(final)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


def _is_scene_file(scene: str | Path) -> bool:
    return str(scene).endswith(".toml")


def scene_folder(scene: str | Path, root: Path = GENERATED) -> Path:
    """The generated folder of ``scene``: a bare name (a ``str`` without a path separator) always means
    ``root/<name>``, whatever the current directory holds; a ``Path``, or a text with '/' or starting with
    '.', is a folder; a path ending in ``.toml`` is a scene file, generated on demand into the private
    cache (``generate_scene_file``). A generated folder is code that runs when loaded: load only folders
    you trust."""
    text = str(scene)
    if _is_scene_file(scene):
        return generate_scene_file(Path(scene))
    if isinstance(scene, Path) or "/" in text or text.startswith("."):
        return Path(scene)
    if not _NAME.fullmatch(text):
        raise SettingError(f"scene {text[:80]!r}: a scene name has letters, digits, '-' and '_' (at most 64); "
                           "a generated folder is given by its path (e.g. ./generated/mine)")
    return root / text


#: the folder of the generated modules' Functions, serialized after their first build; None:
#: $XDG_CACHE_HOME/selfimpact/functions, else ~/.cache/selfimpact/functions
FUNCTION_CACHE: Path | None = None


def _function_cache() -> Path | None:
    """The private folder of serialized Functions (mode 0700, a real directory owned by the user), or None when
    there is none to be had (then every load builds)."""
    folder = FUNCTION_CACHE or _default_scene_cache().parent / "functions"
    try:
        folder.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        folder.mkdir(mode=0o700, exist_ok=True)
        info = os.lstat(folder)
    except OSError:
        return None
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode) or info.st_uid != os.getuid():
        return None
    if stat.S_IMODE(info.st_mode) != 0o700:
        os.chmod(folder, 0o700)
    return folder


def _built(module: ModuleType, where: Path) -> dict[str, ca.Function]:
    """``module.build()``, from the private cache when this module's source was built before with this CasADi.

    Building the Functions from their expressions took 0.15-0.2 s of every load of the paper scene (the most of
    ``selfimpact simulate paper --t-end 0.1``); CasADi's own serialization of the same Functions loads in ~7 ms
    and is exact (the same SX algorithm, evaluated bit for bit alike). Keyed by sha256 over the module's bytes
    and the CasADi version; an unreadable entry is rebuilt and replaced."""
    try:
        source = Path(where).read_bytes()
    except OSError:
        return module.build()
    key = hashlib.sha256(source + b"\0casadi " + ca.__version__.encode()).hexdigest()[:32]
    folder = _function_cache()
    entry = folder / f"{key}.casadi" if folder is not None else None
    if entry is not None and entry.is_file():
        try:
            d = ca.StringDeserializer(entry.read_text())
            names = d.unpack()
            funcs = {n: d.unpack() for n in names}
            if all(isinstance(f, ca.Function) for f in funcs.values()) and names:
                return funcs
        except (OSError, RuntimeError, ValueError, TypeError):
            pass
    funcs = module.build()
    if entry is not None:
        try:
            s = ca.StringSerializer()
            s.pack(list(funcs))
            for f in funcs.values():
                s.pack(f)
            fd, tmp = tempfile.mkstemp(dir=folder, prefix=".functions-")
            try:
                with os.fdopen(fd, "w") as out:
                    out.write(s.encode())
                os.replace(tmp, entry)     # whole or not at all, whoever writes it first
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        except (OSError, RuntimeError):
            pass
    return funcs


#: entries a Model keeps in ``memo`` before it starts afresh
MEMO_ENTRIES = 32


@dataclass(frozen=True)
class Parameters:
    """Resolved parameters of a scene (``Model.parameters``).

    Attributes
    ----------
    vector : tuple of float
        The free parameters in the order of ``Model.free``: the ``p`` argument of the generated Functions.
    values : dict
        Every model parameter by name, baked ones included, in SI units (m1, m2 [kg], l1, l2, d1, d2 [m],
        J1, J2 [kg m^2], g [m/s^2], phi_s [rad], k [N m/rad], c [N m s/rad], r [1]); with a contact also
        ``chi``, the restitution of c at k (eq 17).
    given : dict
        What was set, as named (chi or c), over the scene's nominal values.
    """

    vector: tuple[float, ...]
    values: dict[str, float]
    given: dict[str, float]


class Model:
    """A generated scene: its CasADi Functions, free parameter names, baked values and nominal settings.

    Load one with ``Model.load``. State order everywhere: x = (theta1, theta2 [rad], omega1, omega2 [rad/s]),
    angles absolute from the downward vertical. Every Function takes ``(x, [u,] p)`` (``ode``), or
    ``(x, xdot, [u,] p)`` (``dae_res``), with ``p`` the free parameters in the order of ``free`` (use
    ``parameters(...).vector``); a scene without free parameters takes an empty ``p``.

    Parameters
    ----------
    module : module
        The generated ``<scene>_casadi.py`` module.
    where : Path
        Its file.

    Attributes
    ----------
    scene : str
        The scene's name.
    free : tuple of str
        Free parameters, in the order of ``p`` (c, never chi: ``parameters`` converts chi to c).
    inputs : tuple of str
        Joint torques ``u`` the Functions take [N m]: ``hip``, ``knee`` in the two-link format; a chain's by
        link name (the torque at that link's proximal joint).
    baked : dict
        Parameters folded into the generated code, by name.
    nominal : dict
        The scene's values of its free parameters (chi where the scene gives chi).
    blocks : dict
        Which contact terms were emitted (e.g. ``adhesion_cut``).
    initial_state : numpy.ndarray
        The scene's initial state, shape (NX,).
    t_end : float
        The scene's horizon [s].
    functions : dict
        The CasADi Functions by name (``ode``, ``dae_res``, ``energy``, ``mass_matrix``, ...).
    signatures : dict
        The emitted description of every Function: arguments (name, size, entries, units) and outputs.
    contact_specs : tuple of dict
        The emitted contacts: name, law, blocks and the names of their Functions.
    outputs : tuple of str
        The scene's requested outputs.
    """

    def __init__(self, module: ModuleType, where: Path):
        self.module = module
        self.where = where
        self.scene: str = module.SCENE
        self.free: tuple[str, ...] = tuple(module.PARAMETERS)
        self.inputs: tuple[str, ...] = tuple(module.INPUTS)
        self.baked: dict[str, float] = dict(module.BAKED)
        self.nominal: dict[str, float] = dict(module.NOMINAL)
        self.initial_state = np.array(module.INITIAL_STATE, dtype=float)
        self.t_end = float(module.T_END)
        #: coordinates and state size, and the state's entry names (theta1 .. thetaN, omega1 .. omegaN)
        self.nq: int = int(module.NQ)
        self.nx: int = int(module.NX)
        self.state_names: tuple[str, ...] = tuple(module.STATE)
        #: the links, proximal to distal (a module of an older generator: the two links)
        self.links: tuple[str, ...] = tuple(getattr(module, "LINKS", ("upper", "lower")))
        self.functions: dict[str, ca.Function] = {n: _with_p(f) for n, f in _built(module, where).items()}
        #: the emitted description of every function: arguments (name, size, entries, units) and outputs
        self.signatures: dict[str, dict] = dict(module.SIGNATURES)
        #: the emitted contacts: name, law, blocks and the names of their functions
        self.contact_specs: tuple[dict, ...] = tuple(module.CONTACTS)
        self.outputs: tuple[str, ...] = tuple(module.OUTPUTS)
        #: the two-link format: one knee stopper with the bare parameter names (phi_s, k, c, r, chi)
        self.two_link: bool = "phi_s" in self.baked or "phi_s" in self.free
        #: what runs of this model reuse, keyed by what they depend on (the parameter vector, and for simulators
        #: the mode and options): Contacts, simulators, the output map, chi -> c, the bracket's Functions.
        #: Building them was a fixed cost of every run (a map ~0.5-7 ms, a simulator ~3 ms, chi -> c ~5 ms);
        #: at most MEMO_ENTRIES keys (a parameter set takes about 5). One memo per thread: a simulator carries
        #: its integrators' memory and the states it last asked about, and two threads in one crashed CVODES
        self._local = threading.local()

    @classmethod
    def load(cls, scene: str | Path, root: Path = GENERATED) -> Model:
        """By scene name (``generated/<name>/``), by the path of a generated directory, or by the path of a
        scene file (``*.toml``, generated on demand into the per-user cache, see ``generate_scene_file``).

        A bare name (no path separator, given as a ``str``) always means the generated scene of that name:
        a folder of the same name in the current directory is never loaded in its place. A generated folder
        is code that runs when loaded: load only folders you trust.

        Parameters
        ----------
        scene : str or Path
            A scene name (``"paper"``: ``root/paper/``), or a folder (a ``Path``, or a text with ``/`` or
            starting with ``.``) holding ``<name>_casadi.py``.
        root : Path
            Where scene names are looked up (default: the package's ``generated/``).

        Returns
        -------
        Model

        Raises
        ------
        SettingError
            No generated CasADi module there (the message lists the scenes that have one), or a malformed
            name.

        Examples
        --------
        >>> from selfimpact.runtime import Model
        >>> Model.load("paper").free
        ('c', 'k', 'r')
        """
        folder = scene_folder(scene, root)
        found = sorted(folder.glob("*_casadi.py")) if folder.is_dir() else []
        if not found:
            have = sorted(p.name for p in root.iterdir() if any(p.glob("*_casadi.py"))) if root.is_dir() else []
            why = ("its targets do not include casadi (a C-only scene); add \"casadi\" to the scene's targets"
                   if (folder / "manifest.json").is_file() else
                   "run `selfimpact generate SCENE` first, or give the scene file (SCENE.toml)")
            raise SettingError(f"scene {str(scene)!r}: no generated CasADi module in {folder}: {why} "
                               f"(generated scenes with a casadi target: {', '.join(have) or 'none'})")
        spec = importlib.util.spec_from_file_location(f"selfimpact_generated_{found[0].stem}", found[0])
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return cls(module, found[0])

    def has(self, name: str) -> bool:
        """Whether the scene emits the Function ``name``."""
        return name in self.functions

    def function(self, name: str) -> ca.Function:
        """The generated CasADi Function ``name``.

        Parameters
        ----------
        name : str
            E.g. ``ode``, ``dae_res``, ``energy``, ``mass_matrix``, ``forcing``, ``knee_gap``.

        Returns
        -------
        casadi.Function

        Raises
        ------
        SettingError
            The scene does not emit it (the message lists those it does).
        """
        if name not in self.functions:
            raise SettingError(f"scene {self.scene!r} has no function {name!r} "
                               f"(it has: {', '.join(self.functions)}); add it to the scene's outputs")
        return self.functions[name]

    @property
    def stopper(self) -> bool:
        """Whether the scene has any contact."""
        return bool(self.contact_specs)

    def contacts(self, params: Parameters | dict | None = None) -> list[Contact]:
        """The scene's contacts at ``params`` (a ``Parameters``, or settings by name for ``parameters``; default
        the nominal ones; see ``runtime.contact``), the same objects for the same parameter vector (their mapped
        Functions are reused by every run)."""
        if not isinstance(params, Parameters):
            params = self.parameters(params)
        key = ("contacts", tuple(params.vector), tuple(sorted(params.values.items())))
        return list(self.remember(key, lambda: [Contact(self, spec, params) for spec in self.contact_specs]))

    @property
    def memo(self) -> dict[tuple, object]:
        """This thread's reusable objects (``remember``)."""
        memo = getattr(self._local, "memo", None)
        if memo is None:
            memo = self._local.memo = {}
        return memo

    def remember(self, key: tuple, make):
        """``memo[key]``, made by ``make()`` the first time (the memo starts afresh past MEMO_ENTRIES keys, so
        that a sweep over many parameter sets keeps memory bounded)."""
        memo = self.memo
        value = memo.get(key)
        if value is None:
            value = make()
            if len(memo) >= MEMO_ENTRIES:
                memo.clear()
            memo[key] = value
        return value

    def energy_of(self, x, params: Parameters) -> float:
        """Total energy [J] (kinetic + potential + the stoppers' elastic energy) at state ``x`` (NX,), or nan
        when the scene does not emit it."""
        return float(self.function("energy")(x, list(params.vector))) if self.has("energy") else math.nan

    @property
    def settable(self) -> tuple[str, ...]:
        """Names --set accepts: the free parameters, with chi and c both offered wherever either is free (the
        two-link format); a chain stopper's damping ratio ``<name>.xi`` also as ``<name>.chi``, and with one
        stopper its parameters also by their bare names (``chi``, ``k``, ...)."""
        if self.two_link or not self.contact_specs:
            return tuple(n for f in self.free for n in (("chi", "c") if f in ("c", "chi") else (f,)))
        names = []
        for f in self.free:
            names += [f[:-3] + ".chi", f] if f.endswith(".xi") else [f]
        return tuple(names) + tuple(self._bare_aliases(names))

    def _bare_aliases(self, names) -> dict[str, str]:
        """With one stopper in a chain: its parameters' bare names -> their dotted ones (where settable)."""
        if self.two_link or len(self.contact_specs) != 1:
            return {}
        prefix = self.contact_specs[0]["name"] + "."
        return {n[len(prefix):]: n for n in names if n.startswith(prefix)}

    def _checked(self, settings) -> dict[str, float]:
        """The settings with bare aliases resolved, every name and value checked (SettingError)."""
        if settings is not None and not isinstance(settings, dict):
            raise SettingError(f"settings = {settings!r}: allowed a dict of name -> number, e.g. {{'chi': 0.8}}")
        settings = dict(settings or {})
        settable = self.settable
        aliases = self._bare_aliases(settable)
        out: dict[str, float] = {}
        for name, value in settings.items():
            if not isinstance(name, str):
                raise SettingError(f"setting name {name!r}: allowed one of {', '.join(settable) or 'none'}")
            if name not in settable:
                fixed = f"; {name} is baked into this scene at {self.baked[name]!r}" if name in self.baked else ""
                raise SettingError(f"setting {name!r} = {value!r}: scene {self.scene!r} has free parameters "
                                   f"{', '.join(settable) or 'none'}{fixed}")
            ok, allowed = _allowed(name)
            number = finite(value)
            if number is None or not ok(number):
                text = repr(value)
                shown = text if len(text) <= 40 else f"{text[:30]}... ({len(text)} characters)"
                raise SettingError(f"setting {name!r} = {shown}: allowed {allowed}")
            key = aliases.get(name, name)
            if key in out:
                raise SettingError(f"setting {key!r}: given twice (as {name!r} and by another name)")
            out[key] = number
        return out

    # -- parameters -------------------------------------------------------------------------------

    def parameters(self, settings: dict[str, float] | None = None) -> Parameters:
        """Resolve settings into the parameter vector of the generated Functions.

        The scene's nominal values, overridden by ``settings``. In the two-link format a chi is converted to
        the damping c that gives it at the stiffness k (eq 17 inverted on the scene's effective knee inertia,
        eq 20), since the generated Functions take c; a chain stopper's chi is converted to its damping ratio
        xi (eq 17 inverted), since its Functions take xi and compute c = 2 xi sqrt(k I(q)) at each impact's
        configuration.

        Parameters
        ----------
        settings : dict, optional
            Free parameters by name (from ``settable``): e.g. ``{"chi": 0.8, "k": 1e12}``; chi or c, not both;
            a chain's ``{"knee.chi": 0.5, "ankle_dorsi.k": 1e9}``.

        Returns
        -------
        Parameters

        Raises
        ------
        SettingError
            An unknown or baked name, a value out of range (the message gives the range), or both chi and c.

        Examples
        --------
        >>> p = Model.load("paper").parameters({"chi": 0.8})
        >>> round(p.values["c"], 3), p.vector == (p.values["c"], 1e12, 1e10)
        (1269.855, True)
        """
        settings = self._checked(settings)
        if any(_GEOMETRIC.search(n) for n in settings):
            self._check_geometry(settings)
        if not self.two_link and self.contact_specs:
            return self._chain_parameters(settings)
        if "chi" in settings and "c" in settings:
            raise SettingError(f"settings chi = {settings['chi']!r} and c = {settings['c']!r}: give one of them")
        damping = {"chi", "c"}
        given = {n: v for n, v in self.nominal.items()
                 if n not in settings and not (n in damping and damping & set(settings))}
        given.update({n: float(v) for n, v in settings.items()})
        # a scene without a stopper has no contact: its baked k, c, r are placeholders of the derivation, and
        # checks that see a k would ask for the effective inertia it does not emit
        values = {n: v for n, v in self.baked.items() if self.stopper or n not in ("k", "c", "r")}
        values.update({n: v for n, v in given.items() if n != "chi"})
        if "chi" in given:
            # the bisection is ~55 CasADi calls (~3 ms, a fixed cost of every run): once per chi and parameter set
            key = ("damping_for", float(given["chi"]), tuple(sorted(values.items())))
            values["c"] = self.remember(key, lambda: self.damping_for(given["chi"], values))
        if "chi" in self.free:
            # the functions take chi itself and compute c inside: pass it unconverted
            values["chi"] = given["chi"] if "chi" in given else self.restitution_of(values)
        elif self.stopper and "c" in values and "k" in values:
            values["chi"] = self.restitution_of(values)
        vector = tuple(float(values[n]) for n in self.free)
        return Parameters(vector, values, given)

    def _check_geometry(self, settings: dict[str, float]) -> None:
        """What the scene reader checks of a geometry, on the settings' values: each centre of mass on its link,
        a mass matrix regular in every configuration (the LDL^T pivots of the emitted ``mass_matrix`` with the
        links aligned, its smallest eigenvalue over q, at least SINGULAR of their diagonal, as
        ``derive.geometry.Chain.check_regular``: a link with no inertia about its joint makes the ODE divide by
        0), each joint's lower limit below its upper."""
        v = {**self.baked, **self.nominal, **settings}
        shown = ", ".join(f"{n} = {x!r}" for n, x in settings.items() if _GEOMETRIC.search(n))
        for i, name in enumerate(self.links, start=1):
            d, length = v[f"d{i}"], v[f"l{i}"]
            if not d <= length:
                raise SettingError(f"settings {shown}: link {name!r}: its centre of mass d{i} = {d!r} m is off the "
                                   f"link: allowed 0 <= d{i} <= l{i} = {length!r} m")
        # M does not depend on the stoppers' parameters: any value of theirs gives the same matrix
        p = [float(v.get(n, 0.0)) for n in self.free]
        aligned = np.array(self.function("mass_matrix")(np.zeros(self.nx), p)).reshape(self.nq, self.nq)
        _, pivots = ldl(aligned.tolist())
        for j, name in enumerate(self.links):
            diagonal = aligned[j, j]
            ratio = pivots[j] / diagonal if j < len(pivots) and math.isfinite(diagonal) and diagonal > 0 else math.nan
            if not ratio >= SINGULAR:
                raise SettingError(f"settings {shown}: the mass matrix is singular with the links aligned (pivot "
                                   f"{j + 1}, link {name!r}: {ratio:.3g} of its diagonal, allowed >= {SINGULAR:g}): "
                                   f"the link needs inertia about its own joint (J{j + 1} > 0 or d{j + 1} > 0)")
        limits: dict[int, dict[str, tuple[str, float]]] = {}
        for spec in self.contact_specs:
            name = spec.get("parameters", {}).get("angle", "phi_s")
            limits.setdefault(int(spec.get("joint", 1)), {})[spec.get("side", "upper")] = (spec["name"], v[name])
        for sides in limits.values():
            if "upper" in sides and "lower" in sides and not sides["lower"][1] < sides["upper"][1]:
                (low, a), (up, b) = sides["lower"], sides["upper"]
                raise SettingError(f"settings {shown}: stoppers {low!r} (lower, angle {a!r} rad) and {up!r} (upper, "
                                   f"angle {b!r} rad) on one joint: allowed the lower limit below the upper one")

    def _chain_parameters(self, settings: dict[str, float]) -> Parameters:
        """A chain's parameters: every stopper's chi <-> xi by eq 17 (the Functions take xi)."""
        pairs = {spec["name"]: (f"{spec['name']}.chi", f"{spec['name']}.xi") for spec in self.contact_specs
                 if spec.get("damping") == "xi"}
        for chi, xi in pairs.values():
            if chi in settings and xi in settings:
                raise SettingError(f"settings {chi} = {settings[chi]!r} and {xi} = {settings[xi]!r}: give one of them")
        overridden = {n for pair in pairs.values() if set(pair) & set(settings) for n in pair}
        given = {n: v for n, v in self.nominal.items() if n not in settings and n not in overridden}
        given.update(settings)
        values = dict(self.baked)
        values.update({n: v for n, v in given.items() if not n.endswith(".chi")})
        rest = self.function("restitution")
        for chi, xi in pairs.values():
            if chi in given:
                target = float(given[chi])
                values[xi] = self.remember(("xi_for", target), lambda t=target: self.damping_ratio_for(t))
                values[chi] = target
            else:
                values[chi] = float(rest(values[xi]))
        vector = tuple(float(values[n]) for n in self.free)
        return Parameters(vector, values, given)

    def damping_ratio_for(self, chi: float) -> float:
        """The damping ratio xi giving restitution chi (eq 17 inverted: the emitted ``damping_ratio`` where the
        scene has it, the same Newton steps its Functions would compute; 0 for chi = 1)."""
        if chi == 1.0:
            return 0.0
        if self.has("damping_ratio"):
            return float(self.function("damping_ratio")(chi))
        rest = self.function("restitution")
        return bisect_decreasing(lambda z: float(rest(z)), chi, 0.0, 1.0)

    def _two_link_only(self, what: str) -> None:
        if not self.has("effective_inertia"):
            raise SettingError(f"scene {self.scene!r}: {what} is the two-link format's knee's (eq 20 constant on the "
                               "stopper); a chain's stoppers have one per configuration: use "
                               "Model.contacts(params)[j].inertia(x), .duration(x), .restitution(x)")

    def inertia(self, values: dict[str, float]) -> float:
        """Effective knee inertia I = 1/(e^T M^-1 e) [kg m^2] (eq 20) at ``values`` (``Parameters.values``); the
        two-link format only (SettingError otherwise: a chain's stoppers answer ``Contact.inertia(x)``)."""
        self._two_link_only("the effective inertia")
        args = self.signatures["effective_inertia"]["args"]
        return float(self.function("effective_inertia").call([[values[n] for n in a["entries"]] for a in args])[0])

    def damping_for(self, chi: float, values: dict[str, float]) -> float:
        """c [N m s/rad] giving restitution chi at stiffness values['k'] (eq 17 inverted by bisection; for a
        scene with chi free, by the emitted ``damping_ratio``, the same inverse its functions compute)."""
        self._two_link_only("c for a chi")
        if chi == 1.0:
            return 0.0          # exactly elastic (the bisection would stop at xi ~ 1e-16)
        if "chi" in self.free:
            xi = float(self.function("damping_ratio")(chi))
            return damping(xi, values["k"], self.inertia(values))
        rest = self.function("restitution")
        xi = bisect_decreasing(lambda z: float(rest(z)), chi, 0.0, 1.0)
        return damping(xi, values["k"], self.inertia(values))

    def restitution_of(self, values: dict[str, float]) -> float:
        """Restitution chi of the reduced oscillator for ``values["c"]`` and ``values["k"]`` (eq 17)."""
        self._two_link_only("chi of a c")
        return float(self.function("restitution")(damping_ratio(values["c"], values["k"], self.inertia(values))))

    def impact_duration(self, values: dict[str, float]) -> float:
        """Duration [s] of one impact of the reduced oscillator, from contact to zero force (eq 18)."""
        self._two_link_only("the impact duration")
        inertia = self.inertia(values)
        xi = damping_ratio(values["c"], values["k"], inertia)
        return float(self.function("contact_end")(xi)) / frequency(values["k"], inertia)
