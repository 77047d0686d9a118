"""The generated rigid-impact step (``generated/<scene>/<prefix>_step.c``) from Python through ctypes: a fast
rigid mode with a fixed step h, built and loaded by ``cbuild`` (private cache, hash-checked).

The structs are laid out from the manifest's ``step`` entry (parameter fields in order, the event cap), never
assumed. State order x = (theta_1..theta_n [rad], omega_1..omega_n [rad/s]); times in s; energies in J. Stoppers are
indexed in the manifest's order (``CStep.stoppers``).
"""

from __future__ import annotations

import ctypes
import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import cbuild, interrupt
from .integrate import CSTEP_RIGID_ONLY
from .model import GENERATED, SettingError, scene_folder

_SCALARS = {"double": ctypes.c_double, "float": ctypes.c_float}


@dataclass(frozen=True)
class StepImpact:
    t: float            # s
    v_before: float     # closing gap rate [rad/s]
    v_after: float      # gap rate after [rad/s]
    energy_after: float  # T + V [J]
    stopper: int = 0    # the stopper's index in ``CStep.stoppers``


#: the event kinds of the host build's log (``<PREFIX>_STEP_EVENT_*``)
IMPACT, IMPACT_STICK, STICK, SEPARATION = 1, 2, 3, 4
#: the step's return codes (``<PREFIX>_STEP_*`` in the header): OK, the warning bits, the errors
OK, CAPPED, PROJECTED = 0, 1, 2
ERR_NULL, ERR_H, ERR_STATE, ERR_INPUT, ERR_PARAMS, ERR_PENETRATION, ERR_RESULT, ERR_ENERGY = range(-1, -9, -1)


class RunStats(ctypes.Structure):
    """``<prefix>_step_run_stats``: counts carried across the calls of one run."""

    _fields_ = [("events", ctypes.c_long), ("capped", ctypes.c_long), ("projected", ctypes.c_long),
                ("sticking", ctypes.c_int), ("status", ctypes.c_int)]


@dataclass
class Trace:
    """A horizon run by ``CStep.trace``: samples every ``every`` steps, the last state, and the event log.

    ``t`` (n,) [s] and ``x`` (n, NX) start with t0 and x0 and end with the last state reached (t0 + t_end unless
    the run stopped early); ``events`` is a structured array with the fields of ``<prefix>_step_event`` (kind,
    t [s], x_before, x_after, v_before, v_after [rad/s], energy_before, energy_after [J], stopper (index),
    impulse [N m s]); ``steps`` were taken;
    ``capped`` and ``projected`` count the steps that hit the event cap or removed a penetration. ``failed``:
    the step from ``t[-1]`` returned an error (``status``, its ``<PREFIX>_STEP_ERR_*`` code; ``x[-1]`` is the
    last good state); ``interrupted``:
    the signal's name when ``interrupt`` stopped the run between blocks, else None."""

    t: np.ndarray
    x: np.ndarray
    events: np.ndarray
    steps: int
    capped: int
    projected: int
    failed: bool
    interrupted: str | None = None
    status: int = 0


class CStep:
    """``CStep(scene, c_type="double")``: ``params`` holds the struct with the scene's defaults (set fields by
    name: ``cs.set(chi=0.3)``; a scene with several stoppers has one restitution each, ``cs.set(knee_chi=0.3)``);
    ``step(x, h, u)`` advances one call; ``run(x0, t_end, h)`` a whole horizon, a call per step;
    ``CStep(scene, trace=True).trace(x0, t_end, h, every)`` a whole horizon in one C call with every event logged
    (event times in the build's scalar type: ~1e-7 relative in a float build)."""

    def __init__(self, scene: str | Path, c_type: str = "double", root: Path = GENERATED,
                 extra: tuple[str, ...] = (), trace: bool = False):
        """``trace``: build with the host-only event log and its loop (``-D<PREFIX>_TRACE`` for the manifest's
        step prefix, e.g. ``-DPAPER_STEP_TRACE``, giving ``paper_step_run``), for ``trace``; the plain build is
        the embedded one."""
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
        #: the state's size (2 x the links) and whether the effective inertia depends on the configuration
        self.nx = int(spec["nx"])
        #: the stoppers in the step's order (impacts and events name them by index), and the restitution fields
        self.stoppers = tuple(spec.get("stoppers", ()))
        self.nc = int(spec.get("nc", 1))
        #: events one call may log at most (an impact logs one per stopper that took an impulse)
        self.log_per_call = self.max_events * self.nc + 1
        #: the header's valid ranges and bounds of this build (h_max [s], theta_max [rad], omega_max [rad/s], u_max
        #: [N m], projection_limit [rad], energy_rel, energy_abs [J]); empty for a manifest from before them
        self.ranges = dict(spec.get("ranges", {}).get(c_type, {}))
        self.state_inertia = bool(spec.get("state_inertia", False))
        scalar = _SCALARS[c_type]
        self._scalar, self._dtype = scalar, np.float64 if c_type == "double" else np.float32
        self.Params = type("Params", (ctypes.Structure,), {"_fields_": [(n, scalar) for n in spec["params"]]})
        n = self.max_events
        self.Info = type("Info", (ctypes.Structure,), {"_fields_": [
            ("impacts", ctypes.c_int), ("separations", ctypes.c_int), ("sticking", ctypes.c_int),
            ("capped", ctypes.c_int), ("projected", ctypes.c_int), ("t_impact", scalar * n),
            ("v_before", scalar * n), ("v_after", scalar * n), ("energy_after", scalar * n),
            ("stopper", ctypes.c_int * n), ("evaluations", ctypes.c_int), ("grazes", ctypes.c_int)]})
        c_file = folder / build["source"]
        header = folder / build["header"]
        prefix = build["prefix"]
        if trace:
            extra = tuple(extra) + (f"-D{prefix.upper()}_TRACE",)
        key = cbuild.source_hash(c_file.read_text(), header.read_text(), extra)
        self.lib = cbuild.load(cbuild.build(c_file, extra), key)
        self.prefix = prefix
        self._bind(prefix, scalar, trace)

    def _bind(self, prefix: str, scalar, trace: bool) -> None:
        """The library's entry points with their C prototypes, and the buffers the calls reuse."""
        arr = ctypes.POINTER(scalar)
        self._step = getattr(self.lib, prefix)
        self._step.restype = ctypes.c_int
        self._step.argtypes = ([ctypes.POINTER(self.Params), arr] + ([arr] if self.inputs else [])
                               + [scalar, arr, ctypes.POINTER(self.Info)])
        self._energy = getattr(self.lib, f"{prefix}_energy")
        self._energy.restype = scalar
        self._energy.argtypes = [ctypes.POINTER(self.Params), arr]
        self._default = getattr(self.lib, f"{prefix}_params_default")
        self._default.argtypes = [ctypes.POINTER(self.Params)]
        self._strerror = getattr(self.lib, f"{prefix}_strerror")
        self._strerror.restype = ctypes.c_char_p
        self._strerror.argtypes = [ctypes.c_int]
        # the struct layouts as the library has them: a manifest out of step with the build is refused here
        for what, struct in (("params", self.Params), ("info", self.Info)):
            size = getattr(self.lib, f"{prefix}_{what}_size")
            size.restype = ctypes.c_ulong
            if size() != ctypes.sizeof(struct):
                raise SettingError(f"scene {self.scene!r}: the step's {what} struct has {size()} bytes, the "
                                   f"manifest's fields {ctypes.sizeof(struct)}: regenerate (selfimpact generate)")
        self.reset()
        self.info = self.Info()
        self._x = (scalar * self.nx)()
        self._u = (scalar * max(1, len(self.inputs)))()
        inertia = getattr(self.lib, f"{prefix}_effective_inertia")
        inertia.restype = scalar
        inertia.argtypes = ([ctypes.POINTER(self.Params)] + ([arr] if self.state_inertia else [])
                            + ([ctypes.c_int] if self.nc > 1 else []))
        self._inertia = inertia
        self._run = None
        if trace:
            self.Event = type("Event", (ctypes.Structure,), {"_fields_": [
                ("kind", ctypes.c_int), ("t", scalar), ("x_before", scalar * self.nx), ("x_after", scalar * self.nx),
                ("v_before", scalar), ("v_after", scalar), ("energy_before", scalar), ("energy_after", scalar),
                ("stopper", ctypes.c_int), ("impulse", scalar)]})
            self._event_dtype = _dtype_of(self.Event)
            self._run = getattr(self.lib, f"{prefix}_run")
            self._run.restype = ctypes.c_long
            self._run.argtypes = ([ctypes.POINTER(self.Params), arr] + ([arr] if self.inputs else [])
                                  + [scalar, ctypes.c_long, ctypes.c_long, ctypes.c_long, arr,
                                     ctypes.POINTER(self.Event), ctypes.c_long, ctypes.POINTER(RunStats)])

    def reset(self) -> None:
        """Every parameter field back to the scene's default."""
        self.params = self.Params()
        self._default(ctypes.byref(self.params))

    def set(self, **values: float) -> None:
        """Set parameter fields by name (chi, resting_speed, contact_tolerance and the scene's free ones)."""
        names = [f for f, _ in self.Params._fields_]
        for name, value in values.items():
            if name not in names:
                raise SettingError(f"step of {self.scene!r} has no parameter {name!r} (it has: {', '.join(names)})")
            setattr(self.params, name, float(value))

    def strerror(self, rc: int) -> str:
        """The step's name of a return code (``<prefix>_strerror``, with the build's ranges in numbers)."""
        return self._strerror(int(rc)).decode()

    def energy(self, x) -> float:
        """T + V [J] of the rigid model at x (a buffer of its own: safe beside a run in another thread)."""
        return float(self._energy(ctypes.byref(self.params), (self._scalar * self.nx)(*[float(v) for v in x])))

    def step(self, x, h: float, u=None) -> tuple[np.ndarray, int]:
        """One call: (x_next, return code: OK 0, an OR of the warning bits CAPPED 1 and PROJECTED 2, or a negative
        ERR_* with x_next = x; ``strerror`` names it); details in ``self.info``."""
        self._x[:] = [float(v) for v in x]
        if self.inputs:
            self._u[:] = [0.0] * len(self.inputs) if u is None else [float(v) for v in u]
            rc = self._step(ctypes.byref(self.params), self._x, self._u, h, self._x, ctypes.byref(self.info))
        else:
            rc = self._step(ctypes.byref(self.params), self._x, h, self._x, ctypes.byref(self.info))
        return np.array(self._x[:], dtype=np.float64), int(rc)

    def run(self, x0, t_end: float, h: float, u=None) -> tuple[np.ndarray, np.ndarray, list[StepImpact]]:
        """Fixed steps of h from t = 0 to t_end: sample times (n,), states (n, NX) and every impact. A call
        returning an error raises SettingError naming it and the step."""
        steps = int(round(t_end / h))
        xs = np.empty((steps + 1, self.nx))
        xs[0] = x0
        impacts: list[StepImpact] = []
        # the same calls as ``step`` in a loop, without its per-call conversions: the state stays in one ctypes
        # array (x_next aliases x, which the C allows) and is copied out through a numpy view (measured: ~8 us
        # per call through ``step``, ~1.5 us here)
        x = self._scalar * self.nx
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
            rc = call()
            if rc < 0:
                raise SettingError(f"CStep.run: the step from t = {k * h:.9g} s failed: {self.strerror(rc)} "
                                   f"(return code {rc}; state {', '.join(f'{v:.10g}' for v in view)})")
            xs[k + 1] = view
            if rec.impacts:
                for i in range(min(rec.impacts, self.max_events)):
                    impacts.append(StepImpact(k * h + rec.t_impact[i], rec.v_before[i], rec.v_after[i],
                                              rec.energy_after[i], int(rec.stopper[i])))
        return np.arange(steps + 1) * h, xs, impacts

    def trace(self, x0, t_end: float, h: float, every: int, t0: float = 0.0, progress=None,
              block: int = 1 << 16, capacity: int = 1024) -> Trace:
        """Fixed steps of h from t0 to t0 + t_end in C (``<prefix>_run``, ``trace=True`` builds only), the state
        kept every ``every`` steps and at the end, every event logged; a last shorter step ends the run at
        t0 + t_end when t_end is not a whole number of steps. ``progress(t)`` and ``interrupt.check()`` run
        between blocks of ``block`` steps: an interrupt ends the run there (``Trace.interrupted``), keeping
        everything so far. The log starts with room for ``capacity`` events and doubles whenever a step might
        not fit."""
        self._check_trace(h, t_end, every)
        steps = int(math.floor(t_end / h + 1e-9))
        tail = t_end - steps * h
        tail = tail if tail > 1e-9 * h else 0.0
        nx = self.nx
        xs = np.empty((steps // every, nx), dtype=self._dtype)
        cap = max(int(capacity), self.log_per_call)
        ev = (self.Event * cap)()
        x = (self._scalar * nx)(*[float(v) for v in x0])
        st = RunStats()
        p = ctypes.byref(self.params)
        u = [self._u] if self.inputs else []
        if self.inputs:
            self._u[:] = [0.0] * len(self.inputs)
        ptr = ctypes.POINTER(self._scalar)
        size = ctypes.sizeof(self._scalar)
        base = ctypes.addressof(xs.ctypes.data_as(ptr).contents) if len(xs) else 0
        scratch = (self._scalar * nx)()
        k, interrupted = 0, None

        def call(start, stop, length, every_, out):
            nonlocal ev, cap
            while True:
                done = int(self._run(p, x, *u, self._scalar(length), start, stop, every_, out, ev, cap,
                                     ctypes.byref(st)))
                if done < 0:
                    raise SettingError(f"CStep.trace: bad arguments (h = {length!r}, every = {every_!r})")
                if done == stop or st.status < 0 or st.events + self.log_per_call <= cap:
                    return done
                bigger = (self.Event * (2 * cap))()     # the log is full: grow it and go on from step done
                ctypes.memmove(bigger, ev, ctypes.sizeof(ev))
                ev, cap = bigger, 2 * cap
                start = done
                if base and out is not scratch:
                    out = ctypes.cast(base + nx * (start // every_) * size, ptr)

        while k < steps and st.status >= 0:
            k1 = min(steps, k + block)
            out = ctypes.cast(base + nx * (k // every) * size, ptr) if len(xs) else scratch
            k = call(k, k1, h, every, out)
            if progress is not None:
                progress(t0 + k * h)
            try:
                interrupt.check()
            except interrupt.Interrupted as exc:
                interrupted = exc.args[0]
                break
        return self._finish(x0, x, xs, lambda: ev, st, k, steps, every, h, t0, t_end, tail, interrupted,
                            lambda: call(0, 1, tail, 1, scratch))

    def _finish(self, x0, x, xs, log, st, k, steps, every, h, t0, t_end, tail, interrupted, last_step) -> Trace:
        """The samples kept, the last (shorter) step when t_end is not a whole number of steps (``last_step``
        runs it), and the event log (``log()``: the buffer, which a step may have grown) with times from the
        run's start."""
        nx = self.nx
        kept = k // every
        t = [t0 + h * every * np.arange(kept + 1, dtype=float)]
        states = [np.asarray(x0, dtype=float).reshape(1, nx), xs[:kept].astype(float)]
        logged = st.events
        last = t0 + k * h
        if tail and k == steps and st.status >= 0 and interrupted is None:
            x_before = np.array([x[:]], dtype=float)
            last_step()                        # the last, shorter step: from t0 + steps h to t0 + t_end
            if st.status >= 0:
                k, last = k + 1, t0 + t_end
            elif steps % every:                # it failed: the run ends at its start
                t.append([t0 + steps * h])
                states.append(x_before)
        if last > t[-1][-1]:
            t.append([last])
            states.append(np.array([x[:]], dtype=float))
        events = np.frombuffer(log(), dtype=self._event_dtype, count=st.events).copy()
        events["t"][logged:] += steps * h      # the tail step's events, logged from its own start
        events["t"] += t0
        return Trace(np.concatenate(t), np.concatenate(states), events, k, int(st.capped), int(st.projected),
                     st.status < 0, interrupted, int(st.status))

    def _check_trace(self, h, t_end, every) -> None:
        if self._run is None:
            raise SettingError("CStep.trace needs the host build: CStep(scene, trace=True)")
        for name, v, ok in (("h", h, "h > 0 s"), ("t_end", t_end, "t_end > 0 s")):
            if not (isinstance(v, (int, float, np.integer, np.floating)) and math.isfinite(v) and v > 0):
                raise SettingError(f"CStep.trace: {name} = {v!r}: allowed {ok}")
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise SettingError(f"CStep.trace: every = {every!r}: allowed an integer >= 1")

    def effective_inertia(self, x=None, stopper: int = 0) -> float:
        """I = 1/(e^T M^-1 e) of a stopper (index in ``stoppers``) [kg m^2] with the current parameters (a chain's
        stopper: at the configuration of the state x)."""
        args = [ctypes.byref(self.params)]
        if self.state_inertia:
            args.append((self._scalar * self.nx)(*[float(v) for v in x]))
        if self.nc > 1:
            if not 0 <= int(stopper) < self.nc:
                raise SettingError(f"step of {self.scene!r}: stopper {stopper!r}; allowed 0 .. {self.nc - 1}")
            args.append(int(stopper))
        return float(self._inertia(*args))


def _dtype_of(struct: type[ctypes.Structure]) -> np.dtype:
    """The numpy dtype laid out as a ctypes Structure of ints and (arrays of) one float type."""
    names, formats, offsets = [], [], []
    for name, ctype in struct._fields_:
        names.append(name)
        offsets.append(getattr(struct, name).offset)
        if issubclass(ctype, ctypes.Array):
            formats.append((np.dtype(ctype._type_), ctype._length_))
        else:
            formats.append(np.dtype(ctype))
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": ctypes.sizeof(struct)})


def check_engine(model, mode: str, options) -> None:
    """Refuse a mode and solver the scene cannot run (SettingError), before anything is built or run;
    ``simulate`` and the sweeps (every point) call it.

    Parameters
    ----------
    model : Model
    mode : {"compliant", "rigid"}
    options : SolverOptions
        Checked already (``SolverOptions.check``).

    Raises
    ------
    SettingError
        The rigid mode of a scene without a stopper; solver ``cstep`` outside the rigid mode, for a scene without
        a generated C step, or with more steps per output interval than ``max_num_steps``.
    """
    if mode == "rigid" and not model.stopper:
        raise SettingError(f"scene {model.scene!r} has no stopper: the rigid-impact mode needs one")
    if options.solver != "cstep":
        return
    if mode != "rigid":
        raise SettingError(CSTEP_RIGID_ONLY)
    if not has_step(model.where.parent):
        raise SettingError(f"scene {model.scene!r}: solver option solver = 'cstep' needs the scene's generated C "
                           "step (a stopper, and \"c\" among its targets); use solver cvodes for its rigid mode")
    every = round(options.dt_out / options.step)
    if every > options.max_num_steps:
        raise SettingError(f"solver option step = {options.step!r}: {every:.3g} steps per output interval "
                           f"dt_out = {options.dt_out!r} s; allowed at most max_num_steps = "
                           f"{options.max_num_steps} (raise the step or max_num_steps)")


def has_step(folder: Path) -> bool:
    """Whether a generated folder has the C step (its manifest's ``step`` entry; read each time, ~0.2 ms, so a
    folder generated later in the process is seen)."""
    try:
        return bool(json.loads((folder / "manifest.json").read_text()).get("step"))
    except (OSError, ValueError):
        return False


