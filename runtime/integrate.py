"""Integrate a generated scene with CasADi's CVODES (explicit ODE) or IDAS (implicit mass-matrix form).

State x = (theta1 .. thetaN [rad], omega1 .. omegaN [rad/s]), NX = 2 NQ entries read from the generated module;
time in s. Along with the state, one
quadrature per contact is integrated: the contact impulse P_j(t) = int T_j dt [N m s] (T_j: the
switched torque the generator emits for contact j). It is what finds impacts on a coarse output grid
(``impacts``).

The run is cut into chunks of ``SolverOptions.chunk`` seconds, each a fresh integrator call from the
last chunk's end (the model is autonomous, so one CasADi integrator serves every chunk). A failure
therefore loses at most one chunk, which is then replayed interval by interval to say where it broke.

Defaults, measured on the paper scene (k = 1e12, chi = 0.8 and 1, 20 s, this machine; see the
issue note for the tables):
- BDF ``max_order`` 5 (CVODES' own). Order 2 took 5-7x more steps and drifted more in energy at
  chi = 1 (3e-7 vs 1e-8 relative over 20 s at rtol 1e-12), so the order cap is an option, not a default.
- rtol 1e-10, atol 1e-12: 68k steps, 0.6 s for 20 s; energy at 20 s agrees with rtol 1e-12 to 1e-9
  relative. atol must stay far below the peak penetration (~1e-7 rad).
- IDAS solves M(q) a + h = Q with the accelerations a as algebraic states. It fails at t = 0 unless
  the initial derivative is consistent (``init_xdot``, computed here) and the algebraic accelerations
  are left out of the error test (``suppress_algebraic``): during an impact a reaches 1e9 rad/s^2 and
  the error test on it collapsed the step (IDA_TOO_MUCH_WORK at the first impact).
"""

from __future__ import annotations

import io
import math
import os
import re
import sys
import tempfile
import threading
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from selfimpact.choices import LINEAR_SOLVERS, SOLVERS
from selfimpact.numeric import is_real

from .contact import cached, padded_map
from .model import Model, Parameters, SettingError
from .result import STAT_KEYS, Failure, Recorder, SimResult, Stretch, add_stats

Solver = Literal["cvodes", "idas", "cstep"]
CSTEP_RIGID_ONLY = ("solver option solver = 'cstep': allowed only in the rigid mode (mode='rigid'); the compliant "
                    "mode integrates with cvodes | idas")


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings by name (frozen); ``check()`` says which is out of range.

    The defaults were measured on the paper's scene (module docstring): 20 s at k = 1e12, chi = 0.8 take
    ~70k steps and 0.6 s.

    Attributes
    ----------
    solver : {"cvodes", "idas", "cstep"}
        CVODES on the explicit ODE, or IDAS on the implicit form M(q) a + h = Q; ``cstep``: the rigid mode
        (``simulate(..., mode="rigid")`` only) run by the scene's generated C step at the fixed ``step``.
    rtol : float
        Relative tolerance [1], 0 < rtol < 1.
    atol : float
        Absolute tolerance on every state component [rad, rad/s]; keep it far below the peak penetration
        (~1e-7 rad on the paper's scene).
    max_step : float
        Largest step [s]; ``math.inf`` for none.
    max_num_steps : int
        Steps allowed per output interval (SUNDIALS counts per call of CVode/IDASolve).
    max_order : int
        BDF order limit, 1..5.
    method : {"bdf", "adams"}
        Linear multistep method; ``adams`` with CVODES only.
    linear_solver : {"qr", "csparse", "lsqr"}
        CasADi's linear solver for the Newton systems.
    dt_out : float
        Output grid spacing [s]: samples at exactly t0 + i dt_out (plus both sides of each rigid event).
    chunk : float
        Seconds per integrator call [s], >= dt_out; a failure loses at most one chunk.
    step : float
        The fixed step h of ``cstep`` [s]; dt_out must be a whole multiple of it. Its error falls as h^4:
        at the default 1e-4 s the paper's 20 s run at chi = 0.8 ends within 3e-11 of a scipy DOP853 reference
        and its impact times within 1e-12 s (``bench/RIGID_RESULTS.md``). The other options do not apply to
        ``cstep``.
    """

    solver: Solver = "cvodes"
    rtol: float = 1e-10
    atol: float = 1e-12
    max_step: float = math.inf
    max_num_steps: int = 200_000
    max_order: int = 5
    method: Literal["bdf", "adams"] = "bdf"
    linear_solver: str = "qr"
    dt_out: float = 1e-3
    chunk: float = 0.5
    step: float = 1e-4

    def check(self) -> SolverOptions:
        """Return self if every option is in range.

        Returns
        -------
        SolverOptions

        Raises
        ------
        SettingError
            The first option out of range, with its value and what is allowed.
        """
        def bad(key, value, allowed):
            raise SettingError(f"solver option {key} = {value!r}: allowed {allowed}")

        for key in ("rtol", "atol", "max_step", "dt_out", "chunk", "step"):
            if not is_real(getattr(self, key)):
                bad(key, getattr(self, key), "a real number")
            try:
                float(getattr(self, key))
            except OverflowError:
                bad(key, getattr(self, key), "a number within the float range")
        for key in ("max_num_steps", "max_order"):
            v = getattr(self, key)
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                bad(key, v, "an integer")
        for key in ("solver", "method", "linear_solver"):
            if not isinstance(getattr(self, key), str):
                bad(key, getattr(self, key), "a string")
        if self.solver not in SOLVERS:
            bad("solver", self.solver, " | ".join(SOLVERS))
        for key in ("rtol", "atol"):
            v = getattr(self, key)
            if not (math.isfinite(v) and 0 < v < 1):
                bad(key, v, "0 < value < 1")
        if not (self.max_step > 0):
            bad("max_step", self.max_step, "max_step > 0 s (inf for none)")
        if not 0 < self.max_num_steps < 2**31:
            bad("max_num_steps", self.max_num_steps, "an integer 1 .. 2^31 - 1 (SUNDIALS counts steps in a long)")
        if self.max_order not in (1, 2, 3, 4, 5):
            bad("max_order", self.max_order, "1, 2, 3, 4 or 5")
        if self.method not in ("bdf", "adams") or (self.method == "adams" and self.solver != "cvodes"):
            bad("method", self.method, "bdf, or adams with cvodes")
        if self.linear_solver not in LINEAR_SOLVERS:
            bad("linear_solver", self.linear_solver, " | ".join(LINEAR_SOLVERS))
        if not (math.isfinite(self.dt_out) and self.dt_out > 0):
            bad("dt_out", self.dt_out, "dt_out > 0 s")
        if not (math.isfinite(self.chunk) and self.chunk >= self.dt_out):
            bad("chunk", self.chunk, f"chunk >= dt_out = {self.dt_out} s")
        every = self.dt_out / self.step if math.isfinite(self.step) and self.step > 0 else math.nan
        if self.solver == "cstep" and not (math.isfinite(every) and every >= 1 - 1e-9
                                           and abs(every - round(every)) <= 1e-9 * every):
            bad("step", self.step, f"0 < step <= dt_out = {self.dt_out} s with dt_out a whole multiple of it "
                f"(e.g. {self.dt_out / 10:g})")
        return self

    def casadi_options(self) -> dict:
        """The options as CasADi's integrator plugin takes them."""
        opts = {"reltol": self.rtol, "abstol": self.atol, "max_num_steps": self.max_num_steps,
                "max_order": float(self.max_order), "linear_solver": self.linear_solver}
        if self.solver == "cvodes" and self.method == "adams":
            opts["linear_multistep_method"] = "adams"
            opts["nonlinear_solver_iteration"] = "functional"
        return opts


class _Stderr:
    """Capture what SUNDIALS prints (it says at which t it gave up). CasADi's Python build routes it
    through ``sys.stderr``; a plain C build writes file descriptor 2. Both are captured."""

    # one temporary file serves every capture (creating one per integrator call cost ~50 us, measured in the
    # rigid mode's many short calls); a nested capture gets its own
    _shared = None
    _busy = False
    # one capture at a time in the process: file descriptor 2 and sys.stderr are the process's, and a thread
    # switching in between another's capture and its call took the words (and so where the solver stopped, which
    # the sticking mode's recovery reads) meant for the other. CasADi holds the GIL through a call, so this
    # serializes nothing that ran in parallel; reentrant for a nested capture
    _lock = threading.RLock()

    def __enter__(self):
        type(self)._lock.acquire()
        try:
            return self._enter()
        except BaseException:
            type(self)._lock.release()
            raise

    def _enter(self):
        sys.stderr.flush()
        cls = type(self)
        if cls._busy or cls._shared is None or cls._shared.closed:
            self._file = tempfile.TemporaryFile(mode="w+b")
            if not cls._busy:
                cls._shared = self._file
        else:
            self._file = cls._shared
        self._own = self._file is not cls._shared
        cls._busy = cls._busy or not self._own
        self._saved = os.dup(2)
        os.dup2(self._file.fileno(), 2)
        self._py, self._buffer = sys.stderr, io.StringIO()
        sys.stderr = self._buffer
        return self

    def __exit__(self, *exc):
        try:
            return self._exit()
        finally:
            type(self)._lock.release()

    def _exit(self):
        sys.stderr = self._py
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._file.seek(0)
        self.text = self._buffer.getvalue() + self._file.read().decode(errors="replace")
        if self._own:
            self._file.close()
        else:
            self._file.seek(0)
            self._file.truncate()
            type(self)._busy = False
        return False


def _reason(exc: Exception, printed: str, span: float) -> tuple[str, float | None]:
    """The solver's flag and its own words, with its (scaled) times turned into seconds from the call's
    start; and that offset, when the solver said one."""
    flags = re.findall(r'returned "([A-Z_]+)"', str(exc))
    text = flags[-1] if flags else type(exc).__name__
    offset = None
    words = []
    for line in printed.splitlines():
        line = line.strip()
        m = re.match(r"At t = ([-+0-9.eE]+)(.*)", line)
        if not m:
            continue
        offset = float(m.group(1)) * span
        rest = re.sub(r"h = ([-+0-9.eE]+)", lambda h: f"step {float(h.group(1)) * span:.3g} s", m.group(2))
        words.append(rest.strip(" ,"))
    if words:
        text += ": " + "; ".join(dict.fromkeys(words))
    return text, offset


def next_chunk(t: float, t0: float, t_end: float, dt: float, chunk: float) -> np.ndarray:
    """Output times of the next integrator call from t: the grid t0 + i dt, exactly, up to ``chunk`` seconds
    ahead; off the grid (after an event) one shorter interval to re-join it; the last interval ends at t_end."""
    k = (t - t0) / dt
    i = round(k)
    if abs(k - i) > 1e-9:                         # off the grid: re-join it
        return np.array([min(t0 + (math.floor(k) + 1) * dt, t_end)])
    full = math.floor((t_end - t) / dt + 1e-9)    # whole intervals left
    if full == 0:
        return np.array([t_end])
    n = min(max(1, math.floor(chunk / dt + 1e-9)), full)
    return t0 + (i + np.arange(1, n + 1)) * dt


def uniform(t: float, grid: np.ndarray) -> tuple[float, int]:
    """(span, n) of an integrator call from t sampling ``grid`` (uniform by construction of next_chunk)."""
    return float(grid[-1] - t), len(grid)


class SolverFailure(Exception):
    """One integrator call failed: ``text`` is the solver's flag and words, ``offset`` where it stopped
    [s from the call's start] when it said."""

    def __init__(self, text: str, offset: float | None):
        super().__init__(text)
        self.text, self.offset = text, offset

    def at(self, t0: float) -> str:
        """The reason, with where the solver stopped as an absolute time when it said."""
        return self.text if self.offset is None else f"{self.text} (solver stopped at t = {t0 + self.offset:.9g} s)"


class Integrator:
    """One scene, one parameter set, one solver: ``run(x0, t_end)`` -> SimResult (one 'compliant' phase);
    ``sample`` and ``replay`` are the building blocks the other simulators and the impact finder use."""

    def __init__(self, model: Model, params: Parameters, options: SolverOptions | None = None,
                 u: np.ndarray | None = None, rhs: ca.Function | None = None):
        """``rhs(x) -> xdot`` replaces the scene's ODE (the rigid mode's free flight and locked contacts), as an
        explicit ODE for CVODES or IDAS, without the impulse quadrature."""
        self.model, self.params = model, params
        self._rhs = rhs
        self.options = (options or SolverOptions()).check()
        if self.options.solver == "cstep":
            raise SettingError(CSTEP_RIGID_ONLY)
        self.u = np.zeros(len(model.inputs)) if u is None else np.asarray(u, dtype=float)
        if self.u.shape != (len(model.inputs),):
            raise SettingError(f"inputs u = {self.u!r}: allowed {len(model.inputs)} values "
                               f"({', '.join(model.inputs) or 'the scene has no inputs'}) [N m]")
        self.contacts = model.contacts(params) if rhs is None else []
        self._riding = 0        # impulses carried as scaled states after the NX state components (cvodes)
        self._dae, self._explicit = self._build_dae()
        self._cache: dict[tuple, ca.Function] = {}
        self._maps: dict[tuple, ca.Function] = {}

    def _build_dae(self):
        """The DAE in scaled time s in [0, 1]: dx/ds = L f(x), L (the span in seconds) a parameter.

        The model is autonomous, so one CasADi integrator per number of output points serves every
        chunk, window and replay.
        """
        m = self.model
        x = ca.SX.sym("x", m.nx)
        span = ca.SX.sym("L")
        p = ca.DM(list(self.params.vector))
        uargs = [ca.DM(list(self.u))] if m.inputs else []
        if self._rhs is not None:
            explicit = self._rhs(x)
            return {"x": x, "p": span, "ode": span * explicit}, ca.Function("explicit", [x], [explicit])
        explicit = m.function("ode")(x, *uargs, p)
        if self.options.solver == "cvodes":
            dae = {"x": x, "p": span, "ode": span * explicit}
        else:
            nq = m.nq
            a = ca.SX.sym("a", nq)
            xdot = ca.vertcat(x[nq:], a)
            res = m.function("dae_res")(x, xdot, *uargs, p)
            dae = {"x": x, "z": a, "p": span, "ode": span * xdot, "alg": res[nq:]}
        if self.contacts:
            torques = span * ca.vertcat(*[c.torque_sx(x) for c in self.contacts])
            if self.options.solver == "cvodes":
                # the impulses ride along as states: a quadrature is a callback and an error test of its own every
                # step (a third of a run's time), states share the step's Newton solve. Unscaled, in the error test
                # like the angles (measured: 70,226 steps over 20 s at chi 0.8 against the quadrature's 69,017);
                # scaled below atol they no longer steered the step, and with Adams or lsqr a cascade was kicked
                # (an energy rise of 1.3e-4 J) or a blow-up integrated on instead of stopping
                P = ca.SX.sym("P", len(self.contacts))
                dae = {"x": ca.vertcat(x, P), "p": span, "ode": ca.vertcat(dae["ode"], torques)}
                self._riding = len(self.contacts)
            else:
                dae["quad"] = torques
        return dae, ca.Function("explicit", [x], [explicit])

    @property
    def has_impulse(self) -> bool:
        return "quad" in self._dae or self._riding > 0

    def xdot(self, x: np.ndarray) -> np.ndarray:
        """f(x) at the samples x, shape (n, NX) -> (n, NX)."""
        return padded_map(self._maps, "explicit", self._explicit, (np.atleast_2d(x),))

    def _function(self, n: int, x0: np.ndarray, span: float) -> ca.Function:
        opts = self.options.casadi_options()
        if self.options.max_step < math.inf:
            opts["max_step_size"] = self.options.max_step / span   # in scaled time
        grid = [i / n for i in range(1, n + 1)]
        if self.options.solver == "idas":
            opts.update(calc_ic=False, suppress_algebraic=True, init_xdot=list(span * self.xdot(x0)[0]))
            return ca.integrator("F", "idas", self._dae, 0.0, grid, opts)
        key = (n, span if self.options.max_step < math.inf else None)
        return cached(self._cache, key, lambda: ca.integrator("F", "cvodes", self._dae, 0.0, grid, opts))

    def sample(self, x0: np.ndarray, span: float, n: int):
        """States at span * i / n, i = 1..n, from x0: (x (n, NX), impulse (n, contacts) or None, stats).

        Raises SolverFailure with the solver's reason.
        """
        F = self._function(n, x0, span)
        args = {"x0": np.concatenate([x0, np.zeros(self._riding)]) if self._riding else x0, "p": span}
        if "z" in self._dae:
            args["z0"] = self.xdot(x0)[0, self.model.nq:]
        with _Stderr() as err:
            try:
                out = F(**args)
                exc = None
            except RuntimeError as e:
                out, exc = None, e
        if exc is not None:
            text, offset = _reason(exc, err.text, span)
            raise SolverFailure(text, offset)
        stats = F.stats()
        xf = np.array(out["xf"]).T
        if self._riding:
            xf, qf = xf[:, :self.model.nx], xf[:, self.model.nx:]
        else:
            qf = np.array(out["qf"]).T if self.has_impulse else None
        return xf, qf, {k: int(stats.get(k, 0)) for k in STAT_KEYS}

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None) -> SimResult:
        """Integrate from x0 at t0 to t_end; raise IntegrationError (with the partial result) on failure.

        ``progress(t)`` is called after every chunk.
        """
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (self.model.nx,) or not np.all(np.isfinite(x0)):
            raise SettingError(f"initial state x0 = {x0!r}: allowed {self.model.nx} finite numbers "
                               f"({', '.join(self.model.state_names)})")
        if not (math.isfinite(t_end) and t_end > t0):
            raise SettingError(f"t_end = {t_end!r}: allowed t_end > t0 = {t0} s")
        o = self.options
        rec = Recorder(t0, x0, len(self.contacts), self.has_impulse, "compliant",
                       lambda x: self.model.energy_of(x, self.params))
        while rec.t < t_end - 1e-12 * max(1.0, abs(t_end)):
            tc = rec.t
            grid = next_chunk(tc, t0, t_end, o.dt_out, o.chunk)
            span, n = uniform(tc, grid)
            try:
                xf, qf, st = self.sample(rec.x, span, n)
            except SolverFailure:
                failure, part = self.replay(rec.x, tc, tuple(grid - tc))
                rec.take(part)
                if failure is not None:
                    rec.fail(failure.t, failure.x, failure.t_next, failure.reason + self.hint(failure))
                continue
            rec.take(Stretch(grid, xf, qf, st))
            rec.tick(progress)
        return rec.result()

    def hint(self, failure: Failure) -> str:
        """What to try, for failures whose cause is known (measured, see the module docstring)."""
        if self.options.solver != "idas" or self.params.values.get("c", 1.0) != 0.0:
            return ""
        for contact in self.contacts:
            gap, rate = contact.gap(failure.x)
            if abs(gap) < 1e-12 and abs(rate) < 1e-9:
                return (f" -- IDAS cannot leave a state resting exactly on the {contact.name} stopper (gap = 0) "
                        "when c = 0: its Newton iteration ping-pongs across the one-sided spring; use --solver "
                        "cvodes, a chi slightly below 1, or a start off the stopper")
        return ""

    def replay(self, x: np.ndarray, tc: float, grid: tuple[float, ...]) -> tuple[Failure | None, Stretch]:
        """Replay a failed call from (tc, x) one output interval at a time (``grid``: times after tc).

        Returns the failure (None when the replay got through: a restart of the multistep method at each
        output time was enough) and the good stretch, impulses relative to x, so nothing is lost either way.
        """
        good_t, good_x, good_q = [], [], []
        stats = dict.fromkeys(STAT_KEYS, 0)
        prev = 0.0
        q = np.zeros(len(self.contacts))
        failure = None
        for g in grid:
            try:
                xf, qf, st = self.sample(x, g - prev, 1)
            except SolverFailure as e:
                failure = Failure(tc + prev, x.copy(), tc + g, e.at(tc + prev))
                break
            add_stats(stats, st)
            x = xf[-1]
            if qf is not None:
                q = q + qf[-1]
            good_t.append(tc + g)
            good_x.append(x)
            good_q.append(q)
            prev = g
        part = Stretch(np.array(good_t), np.array(good_x).reshape(-1, self.model.nx),
                       np.array(good_q).reshape(len(good_t), len(self.contacts)) if self.has_impulse else None, stats)
        return failure, part
