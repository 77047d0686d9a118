"""Measure impacts from the run's force-free samples either side of them, without re-integrating the window.

1. **Free flight to the contact**, this contact's torque removed (non-stiff): fixed-step RK4 at h <= ``FREE_STEP``.
   The start t_a is the root of the gap's cubic Hermite on its samples, the state there one RK4 step away.
2. **The contact**, from a force-free state a little before t_a (``ONSETS``): the full model by fixed-step RK4 on
   (x, P), ``STEPS_PER_DURATION`` steps per nominal duration (eq 18), ``SWITCH_STEPS`` across the soft switch: an
   error relative to the contact's own scales (a variable-step rtol acts on abs(theta) ~ 1 rad, 1e8 times the
   penetration). The end (k delta + c delta' = 0, eq 18) by Newton on exact RK4 steps: the adhesion cut's kink
   never lies inside a step.
3. **On to the next sample**: another closing is the next impact of a chatter (up to ``MAX_CHAIN``); else the
   flight must land on the run's sample (``LAND_ANGLE``, ``LAND_RATE``), the impulses agree (``IMPULSE_MATCH``).

**Sticking entries** (the last sample pressed into the stopper): the chain's last contact settles (``SETTLED``)
or closes too slowly for its onset; there the links are locked (the relative rate removed along M^-1 e, H kept;
e^T a = 0, T_s = I e^T a_free) and flown to the pressed sample, on which they must land. The lock forgets the
motion before it: one plain pass of the run's integrator vouches for the chain (``VOUCH_ANGLE``, ``VOUCH_RATE``).

Any other window is returned as None and refined (``runtime.impacts``); ``Bracket.rejected`` counts why. All of
a run's windows advance together, a few CasADi calls per round (a call costs ~30 us of Python).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np

from .contact import Contact
from .integrate import Integrator, SolverFailure
from .mechanics import lock_impulse, locked_acceleration, rk4
from .result import Impact

STEPS_PER_DURATION = 50      # RK4 steps per nominal duration: h omega0 ~ pi / 50, ~5e-7 relative (vs 200 steps)
WINDOWS = (1.3, 5.0, 20.0)   # the contact's window: its onset plus this many nominal durations, tried in turn
# steps across +-SWITCH_WIDTHS / (r v) of the switch U(delta): RK4 stepping over it errs by ~1e-5 on chi_eff
SWITCH_STEPS, SWITCH_WIDTHS = 40, 10.0
ONSETS = (0.1, 0.4, 1.6, 6.4)  # onsets tried before t_a [nominal durations]: the first force-free one is used
FREE_STEP = 1e-4             # free-flight RK4 step at most [s]
ONSET_LEAK = 1e-9            # the torque at the window's start carries at most this of the impact's impulse
# the run's impulse and the windows' agree to this (relative): a coarse guard against a missed contact (the run's
# quadrature is not in CVODES' error test: measured 3e-4 off on fast impacts, 1.7e-2 on slow 0.17 rad/s ones)
IMPULSE_MATCH = 5e-2
# the same in a sticking entry, whose run impulse includes the pressed stretch (measured: the chain's 0.55..0.97
# of the run's over chi = 1e-3..0.2, 20 s): a guard against a gross miss only; the pass vouches
ENTRY_IMPULSE_MATCH = 0.6
# landing on the run's next sample: angles [rad], rates relative to the gap rate (the run's own error through a
# contact at rtol 1e-10 is ~1e-4 on rates)
LAND_ANGLE, LAND_RATE = 1e-5, 1e-2
MAX_CHAIN = 16               # impacts measured in one output interval at most (a longer chatter is refined)
SETTLED = 1e-2               # settled: the pressed gap rate below this of the closing speed over a duration
VOUCH_SAMPLES = 32           # outputs of the integrator pass that vouches for a sticking entry's chain
# the pass agrees with the free flights: angles to this times rtol [rad] (measured <= 1.2e-9 rad at rtol 1e-10,
# chi = 1e-3..0.2, 20 s), rates to this of the window's fastest closing v (measured <= 6.7e-6; up to 9e-3 where
# the switch's damping acts, which the flights stop short of). chi_eff 2e-4 off moves rates by ~1e-4 v
VOUCH_ANGLE, VOUCH_RATE = 100.0, 1e-4
END_NEWTON = 3               # Newton iterations on the end's RK4 step (from an O(h^4) Hermite guess)
BLOWN = 1e6                  # a free flight beyond this [rad, rad/s] met another, stiff, contact (refined)


class Bracket:
    """One contact of an ``Integrator``'s scene at its parameters: ``measure_all`` -> per window the list of its
    impacts, or None (refine it); ``rejected`` counts why."""

    def __init__(self, integ: Integrator, contact: Contact, duration: float, energy, momentum):
        self.contact, self.duration, self._integ = contact, duration, integ
        self._vouch_angle = VOUCH_ANGLE * integ.options.rtol
        #: the switch's steepness [1/rad] where the scene has one (only to place finer steps)
        self._r = float(contact.r) if contact.blocks.get("switch", False) and math.isfinite(contact.r) else 0.0
        # built once per process per model, parameters, inputs and contacts (14 ms: 15 % of a default 2 s run)
        key = ("bracket", tuple(integ.params.vector), tuple(integ.u), contact.name,
               tuple(c.name for c in integ.contacts), energy is not None, momentum is not None)
        self.__dict__.update(integ.model.remember(key, lambda: _build(integ, contact, energy, momentum)))
        #: why windows were left to refinement: reason -> count
        self.rejected: dict[str, int] = {}
        #: per sticking entry: (t of the pressed sample [s], |miss| (NX,) of the locked flight [rad, rad/s],
        #: closing speed of the last contact [rad/s])
        self.landing: list[tuple[float, np.ndarray, float]] = []
        #: per point of a vouching pass: (t [s], |miss| (NX,) [rad, rad/s], rate scale [rad/s])
        self.vouched: list[tuple[float, np.ndarray, float]] = []

    def _fn(self, name: str, acc: int, width: int) -> ca.Function:
        """``name`` accumulated over ``acc`` steps (0: a single call) and mapped over ``width`` tasks."""
        key = (name, acc, width)
        if key not in self._maps:
            f = getattr(self, name).mapaccum(name.strip("_"), acc) if acc else getattr(self, name)
            self._maps[key] = f.map(width) if width > 1 else f
        return self._maps[key]

    def measure_all(self, t: np.ndarray, x: np.ndarray, impulse: np.ndarray,
                    runs: list[tuple[int, int]], others: np.ndarray | None = None) -> list[list[Impact] | None]:
        """The impacts of each flagged window (i0, i1) of a run (samples ``t`` (n,) [s], ``x`` (n, NX); this
        contact's ``impulse`` (n,) [N m s] grew from i0 to i1), or None for a window to refine. ``others``: the
        other contacts' impulses (n, m - 1); a window where one grows too is refined (the flights are non-stiff)."""
        W = len(runs)
        if not W:
            return []
        grew = np.diff(others, axis=0) > 0 if others is not None and others.size else np.zeros((len(t), 0), bool)
        i0s, i1s = np.array(runs).T
        at = _cols(self._fn("_sample", 0, 2 * W)(x[np.array(runs).ravel()].T)).reshape(W, 2, 3)
        p_run, span = impulse[i1s] - impulse[i0s], t[i1s] - t[i0s]
        # verdict: None while measuring, "ok" or the reason; entry: the last sample pressed (the run sticks there)
        verdict, entry = (list(v) for v in zip(*(_opening(at[w], span[w], p_run[w], grew[i0s[w]:i1s[w]].any())
                                                for w in range(W))))
        entry = np.array(entry)
        found: list[list[Impact]] = [[] for _ in range(W)]
        # w -> (t [s], x (NX,), impulse of the last contact [N m s], its closing speed [rad/s]) where it settled
        tails: dict[int, tuple[float, np.ndarray, float, float]] = {}
        spent = np.zeros(W)     # the contacts' RK4 impulse from their force-free starts (the onset carries some)
        segs: dict[int, list] = {w: [] for w in range(W)}    # free flights (t0, x0, t1, rate scale [rad/s])
        # tasks: windows still measuring, each from a force-free (t, x, (gap, rate))
        tasks = [(w, float(t[i0s[w]]), x[i0s[w]], at[w, 0, 1:]) for w in range(W) if verdict[w] is None]
        for _ in range(MAX_CHAIN + 1):
            if tasks:
                tasks = self._round(tasks, t[i1s], x[i1s], p_run, found, verdict, entry, tails, spent, segs)
        for w, *_ in tasks:
            verdict[w] = f"more than {MAX_CHAIN} impacts in one output interval"
        tail_impulse = self._land_locked(tails, t[i1s], x[i1s], verdict)
        ok = [w for w in range(W) if entry[w] and verdict[w] == "ok"]
        self._vouch(ok, t[i0s], x[i0s], {w: tails[w][0] for w in ok}, segs, verdict)
        out: list[list[Impact] | None] = []
        for w in range(W):
            match = ENTRY_IMPULSE_MATCH if entry[w] else IMPULSE_MATCH
            if verdict[w] == "ok" and not abs(spent[w] + tail_impulse.get(w, 0.0) - p_run[w]) <= match * p_run[w]:
                verdict[w] = "impulse differs from the run's"
            if verdict[w] != "ok":
                self.rejected[verdict[w]] = self.rejected.get(verdict[w], 0) + 1
            out.append(found[w] if verdict[w] == "ok" else None)
        return out

    def _round(self, tasks, t1s, x1s, p_run, found, verdict, entry, tails, spent, segs):
        """Free flight of every task to its window's next sample; where it closes the gap, the contact and its end.
        Returns the tasks that continue from the ends (a sticking entry's last contact goes to ``tails``)."""
        fl = self._flights(tasks, t1s, verdict)
        if fl is None:
            return []
        # rates are judged relative to the window's fastest closing so far: the run's own rate error after a
        # contact scales with that contact's speed, not with the (much slower) last bounce
        fl.scale = [max([abs(im.v_before) for im in found[w]] + [abs(fl.g0[k, 1])]) for k, w in enumerate(fl.ws)]
        has = fl.closes.any(axis=1)
        for k in np.nonzero(~has)[0]:
            verdict[fl.ws[k]] = self._complete(fl, k, t1s, x1s, found, entry, segs)
        if not has.any():
            return []
        on = self._onsets(fl, np.nonzero(has)[0], p_run, verdict, entry, tails, segs)
        done = self._through(fl, on, verdict, entry, tails)
        return self._ends(fl, on, done, found, verdict, spent) if done else []

    def _flights(self, tasks, t1s, verdict):
        """Every task's free flight by RK4 to its window's next sample, and where its gap closes inside a step
        (also a dip above zero and back within one: a slow bounce). None when no task is left."""
        ws, t0, x0, g0 = (np.array(a) for a in zip(*tasks))
        spans = t1s[ws] - t0
        ws, t0, x0, g0, spans = _drop(verdict, spans <= 0, "end after the run's next sample", ws, t0, x0, g0, spans)
        if not len(ws):
            return None
        T, n = len(ws), max(2, math.ceil(spans.max() / FREE_STEP))
        hf = spans / n
        xs, gs = self._fn("_free_steps", n, T)(x0.T, np.repeat(hf, n)[None, :])
        fx = np.concatenate([x0[:, None, :], _cols(xs).reshape(T, n, self._nx)], axis=1)   # (T, n + 1, NX)
        fg = np.concatenate([g0[:, None, :], _cols(gs).reshape(T, n, 2)], axis=1)       # (T, n + 1, 2)
        with np.errstate(invalid="ignore"):
            diverged = ~((np.abs(fx) < BLOWN).all(axis=(1, 2)) & (np.abs(fg) < BLOWN).all(axis=(1, 2)))
        ws, t0, x0, g0, hf, fx, fg = _drop(verdict, diverged, "free flight met another contact", ws, t0, x0, g0, hf,
                                           fx, fg)
        if not len(ws):
            return None
        closes, sub = _closings(fg[:, :-1], fg[:, 1:], hf[:, None])
        return SimpleNamespace(ws=ws, t0=t0, x0=x0, g0=g0, hf=hf, fx=fx, fg=fg, n=n, closes=closes, sub=sub)

    def _complete(self, fl, k: int, t1s, x1s, found, entry, segs) -> str:
        """The verdict on a window whose flight k meets no further contact before the run's next sample."""
        w = fl.ws[k]
        segs[w].append((fl.t0[k], fl.x0[k], t1s[w], fl.scale[k]))
        if entry[w]:
            return "no settled contact before the run's pressed sample"
        if not found[w]:
            return "no closing in free flight"
        miss, nq = np.abs(fl.fx[k, -1] - x1s[w]), self._nq
        land = np.all(miss[:nq] <= LAND_ANGLE) and np.all(miss[nq:] <= LAND_RATE * abs(found[w][-1].v_after))
        return "ok" if land else "does not land on the run's next sample"

    def _onsets(self, fl, ks, p_run, verdict, entry, tails, segs):
        """Where each closing flight k in ``ks`` starts its contact (s_a, the gap's Hermite root), and the first onset
        before it (``ONSETS``) leaking under ONSET_LEAK; too slow a closing in a sticking entry goes to ``tails``."""
        dur, hf, sub = self.duration, fl.hf, fl.sub
        kk = fl.closes[ks].argmax(axis=1)
        sa = np.array([cubic_root((kk[i] + sub[k, kk[i], 0]) * hf[k], (kk[i] + sub[k, kk[i], 1]) * hf[k],
                                  *sub[k, kk[i], 2:]) for i, k in enumerate(ks)])
        offsets = np.array([0.0, *ONSETS]) * dur
        targets = sa[:, None] - offsets[None, :]                                        # (K, 1 + onsets)
        idx = np.clip(np.floor(targets / hf[ks, None]).astype(int), 0, fl.n - 1)
        starts = fl.fx[ks[:, None], idx]                                                # (K, 1 + onsets, NX)
        pts, extra = self._fn("_free_step", 0, targets.size)(starts.reshape(-1, self._nx).T,
                                                            (targets - idx * hf[ks, None]).ravel()[None, :])
        on = SimpleNamespace(sa=sa, targets=targets, pts=_cols(pts).reshape(len(ks), -1, self._nx),
                             extra=_cols(extra).reshape(len(ks), -1, 3), windows=[])   # extra: gap, rate, torque
        for i, k in enumerate(ks):
            w = fl.ws[k]
            choice = next((o for o in range(1, targets.shape[1]) if targets[i, o] >= 0 and
                           abs(on.extra[i, o, 2]) * dur <= ONSET_LEAK * p_run[w] and on.extra[i, o, 0] < 0), None)
            if choice is not None:
                on.windows.append((i, k, choice))
                segs[w].append((fl.t0[k], fl.x0[k], fl.t0[k] + targets[i, choice], fl.scale[k]))
            elif entry[w]:
                # locked at the gap's zero: the soft onset and the settling it skips last ~1e-7 s
                v_c = float(on.extra[i, 0, 1])
                tails[w] = (float(fl.t0[k] + sa[i]), on.pts[i, 0], 0.0, v_c)
                # force-free only up to the switch's reach: its damping leaks across the open gap and can stop so
                # slow a closing short of the zero (measured at chi = 0.01: the pass's rates 3e-3..9e-3 of the
                # fastest closing off at t_a, 1e-3 the switch's widths before)
                reach = max(ONSETS[-1] * dur, 100 * SWITCH_WIDTHS / (self._r * v_c) if self._r and v_c > 0 else 0.0)
                segs[w].append((fl.t0[k], fl.x0[k], fl.t0[k] + sa[i] - reach, fl.scale[k]))
            else:
                verdict[w] = "soft onset longer than the window"
        return on

    def _through(self, fl, on, verdict, entry, tails) -> list:
        """Each contact by RK4 on (x, P) from its onset, in windows of WINDOWS nominal durations (one still open
        gets the next): (i, k, onset, step of the law's zero, steps, trajectory, probes) per contact that ended."""
        dur, done, pending, last = self.duration, [], on.windows, {}   # last: k -> the open contact's (s, X, probe)
        for length in WINDOWS:
            if not pending:
                break
            steps = [self._steps(on.targets[i, o], on.sa[i], on.sa[i] - on.targets[i, o] + length * dur,
                                 on.extra[i, 0, 1]) for i, k, o in pending]
            hs = np.zeros((len(pending), max(len(h) for h in steps)))
            for r, h in enumerate(steps):
                hs[r, :len(h)] = h                      # zero steps pad the shorter windows
            X0 = np.array([np.concatenate([on.pts[i, o], [0.0]]) for i, k, o in pending])
            traj, probes = self._fn("_contact_steps", hs.shape[1], len(pending))(X0.T, hs.reshape(1, -1))
            traj = np.concatenate([X0[:, None, :], _cols(traj).reshape(len(pending), hs.shape[1], self._nx + 1)],
                                  axis=1)
            probes = _cols(probes).reshape(len(pending), hs.shape[1], 3)
            still = []
            for r, (i, k, o) in enumerate(pending):
                delta, law = probes[r, :, 0], probes[r, :, 1]
                d_all = np.concatenate([[on.extra[i, o, 0]], delta])
                off = np.nonzero((delta[:-1] > 0) & (law[:-1] > 0) & (law[1:] <= 0))[0]
                closings = np.count_nonzero((d_all[:-1] <= 0) & (d_all[1:] > 0))
                if closings != 1 and not entry[fl.ws[k]]:
                    verdict[fl.ws[k]] = "more than one closing in the window"
                elif closings != 1 or not len(off):
                    # open at the window's end (in a sticking entry also a slow closing the switch stopped short of
                    # the zero, or one settling at round-off around it): it must settle, or go on
                    still.append((i, k, o))
                    n = len(steps[r])
                    last[k] = on.targets[i, o] + float(np.sum(steps[r])), traj[r][n], probes[r][n - 1]
                else:
                    done.append((i, k, o, int(off[0]) + 1, hs[r, :len(steps[r])], traj[r], probes[r]))
            pending = self._settle(pending, still, steps, traj, on.extra, fl.t0, fl.ws, entry, last, tails)
        for _, k, _ in pending:
            verdict[fl.ws[k]] = "contact open at the window's end"
        return done

    def _ends(self, fl, on, done, found, verdict, spent) -> list:
        """The end of each contact (Newton on the law's zero along one exact RK4 step from the last sample before
        it), its Impact appended to ``found``; returns the tasks that continue from the ends."""
        Xk = np.array([tr[kb] for *_, kb, h, tr, pr in done])
        guess = np.array([cubic_root(0.0, h[kb], pr[kb - 1, 1], pr[kb, 1], pr[kb - 1, 2], pr[kb, 2])
                          for *_, kb, h, tr, pr in done])
        xa = np.array([on.pts[i, 0] for i, *_ in done])
        sb, Xb, summ = self._fn("_end_summary", 0, len(done))(Xk.T, guess[None, :], xa.T)
        sb, Xb = _cols(sb).ravel(), _cols(Xb).reshape(len(done), self._nx + 1)
        summ = _cols(summ).reshape(len(done), 8)
        nxt, nx = [], self._nx
        for r, (i, k, o, kb, h, tr, pr) in enumerate(done):
            w = fl.ws[k]
            va, vb, gap_b, elastic, ea, eb, ha, hb = summ[r]
            if not (0 <= sb[r] <= 1.5 * h[kb]):
                verdict[w] = "end not located"
                continue
            if not va > 0 > vb:
                verdict[w] = "gap rates of the wrong sign"
                continue
            times = on.targets[i, o] + np.concatenate([[0.0], np.cumsum(h)])
            ta, tb = fl.t0[k] + on.sa[i], fl.t0[k] + times[kb] + sb[r]
            impulse = float(Xb[r, nx] - np.interp(on.sa[i], times, tr[:len(h) + 1, nx]))
            found[w].append(Impact(
                t=float(ta), duration=float(tb - ta), angles=tuple(float(a) for a in xa[r, :self._nq]),
                inertia=self.contact.inertia(xa[r]),
                v_before=float(va), v_after=float(vb), chi=float(-vb / va), energy_lost=float(ea - (eb - elastic)),
                impulse=impulse, max_penetration=_peak(pr[:len(h), 0], h), momentum_change=float(hb - ha),
                sustained=False, contact=self.contact.name))
            spent[w] += Xb[r, nx]
            nxt.append((w, float(tb), Xb[r, :nx], np.array([gap_b, vb])))
        return nxt

    def _settle(self, pending, still, steps, traj, extra, t0, ws, entry, last, tails) -> list:
        """The sticking entries' contacts of ``still`` that settle go to ``tails``: pressed (law > 0) at the end, gap
        rate below ``SETTLED`` of the closing speed over the last ``STEPS_PER_DURATION`` steps. Returns the others."""
        rows = {k: r for r, (_, k, _) in enumerate(pending)}
        cand = [(i, k, o) for i, k, o in still if entry[ws[k]] and last[k][2][1] > 0]
        if not cand:
            return still
        K = STEPS_PER_DURATION
        spans = [(rows[k], len(steps[rows[k]])) for _, k, _ in cand]
        states = np.concatenate([traj[r, max(0, n - K + 1):n + 1, :self._nx] for r, n in spans])
        rates = _cols(self._fn("_sample", 0, len(states))(states.T))[:, 2]
        cuts = np.cumsum([0] + [min(n, K - 1) + 1 for _, n in spans])
        out = []
        for c, (i, k, o) in enumerate(cand):
            v_c = float(extra[i, 0, 1])
            if np.abs(rates[cuts[c]:cuts[c + 1]]).max() <= SETTLED * v_c:
                s_end, X_end, _ = last[k]
                tails[ws[k]] = (float(t0[k] + s_end), X_end[:self._nx], float(X_end[self._nx]), v_c)
            else:
                out.append((i, k, o))
        return [item for item in still if item not in cand] + out

    def _vouch(self, ws: list[int], t0s, x0s, t_lock: dict, segs, verdict) -> None:
        """One plain pass of the run's integrator over each sticking entry in ``ws``, from its first sample to the lock
        (not through the pressed contact, which would cost most), against the chain's free flights."""
        points = []                     # (w, t0 of the flight, x0, tau, rate scale, x of the pass)
        for w in ws:
            span = t_lock[w] - t0s[w]
            try:
                xs, _, _ = self._integ.sample(x0s[w], span, VOUCH_SAMPLES)
            except SolverFailure:
                verdict[w] = "the run's integrator failed over the window"
                continue
            taus = t0s[w] + span * np.arange(1, VOUCH_SAMPLES + 1) / VOUCH_SAMPLES
            for j, tau in enumerate(taus):
                for ta, xa, tb, sc in segs[w]:
                    if ta < tau <= tb:
                        points.append((w, ta, xa, tau, sc, xs[j]))
                        break
        if not points:
            return
        P, lengths = len(points), np.array([tau - ta for _, ta, _, tau, *_ in points])
        n = max(2, math.ceil(lengths.max() / FREE_STEP))
        xs, _ = self._fn("_free_steps", n, P)(np.array([xa for _, _, xa, *_ in points]).T,
                                              np.repeat(lengths / n, n)[None, :])
        xe = _cols(xs).reshape(P, n, self._nx)[:, -1]
        for r, (w, _, _, tau, sc, xr) in enumerate(points):
            miss = np.abs(xe[r] - xr)
            self.vouched.append((float(tau), miss, sc))
            if not (np.all(miss[:self._nq] <= self._vouch_angle) and np.all(miss[self._nq:] <= VOUCH_RATE * sc)):
                verdict[w] = "the run's integrator disagrees with the chain"

    def _land_locked(self, tails, t1s, x1s, verdict) -> dict[int, float]:
        """Every tail locked (plastic) and flown locked by RK4 to its window's pressed sample, which it must land on.
        Returns per window the tail's impulse (contact, lock and the locked flight's stopper torque) [N m s]."""
        if not tails:
            return {}
        ws = np.array(sorted(tails))
        T, spans = len(ws), t1s[ws] - np.array([tails[w][0] for w in ws])
        for w in ws[spans <= 0]:
            verdict[w] = "contact settles after the run's pressed sample"
        xl, plastic = self._fn("_lock", 0, T)(np.array([tails[w][1] for w in ws]).T)
        xl, plastic = _cols(xl).reshape(T, self._nx), _cols(plastic).ravel()
        n = max(2, math.ceil(max(spans.max(), 0.0) / FREE_STEP))
        hl = np.maximum(spans, 0.0) / n
        X0 = np.concatenate([xl, np.zeros((T, 1))], axis=1)
        traj = _cols(self._fn("_locked_steps", n, T)(X0.T, np.repeat(hl, n)[None, :])).reshape(T, n, self._nx + 1)
        out = {}
        for r, w in enumerate(ws):
            if verdict[w] is not None:
                continue
            _, _, p_contact, v_c = tails[w]
            miss = np.abs(traj[r, -1, :self._nx] - x1s[w])
            self.landing.append((float(t1s[w]), miss, v_c))
            land = np.all(miss[:self._nq] <= LAND_ANGLE) and np.all(miss[self._nq:] <= LAND_RATE * abs(v_c))
            verdict[w] = "ok" if land else "locked flight does not land on the run's pressed sample"
            out[w] = p_contact + float(plastic[r]) + float(traj[r, -1, self._nx])
        return out

    def _steps(self, s0: float, sa: float, length: float, rate: float) -> np.ndarray:
        """RK4 steps from s0 over length: ``STEPS_PER_DURATION`` per nominal duration, and ``SWITCH_STEPS`` across
        +-``SWITCH_WIDTHS`` / (r v) around the start sa (where r is known and that is finer)."""
        h = length / math.ceil(length / self.duration * STEPS_PER_DURATION)
        w = SWITCH_WIDTHS / (self._r * rate) if self._r and rate > 0 else math.inf
        if not 2 * w < h * SWITCH_STEPS / 4:
            return np.full(round(length / h), h)
        a, b = max(sa - w, s0), min(sa + w, s0 + length)
        nb = math.ceil((a - s0) / h)
        na = math.ceil((s0 + length - b) / h)
        return np.concatenate([np.full(nb, (a - s0) / nb) if nb else [], np.full(SWITCH_STEPS, (b - a) / SWITCH_STEPS),
                               np.full(na, (s0 + length - b) / na) if na else []])


def _build(integ: Integrator, contact: Contact, energy, momentum) -> dict:
    """The bracket's CasADi functions for ``contact`` (``energy``, ``momentum``: the scene's or None)."""
    m, p = integ.model, ca.DM(list(integ.params.vector))
    uargs = [ca.DM(list(integ.u))] if m.inputs else []
    nq, nx = m.nq, m.nx
    x, h = ca.SX.sym("x", nx), ca.SX.sym("h")
    ode = m.function("ode")(x, *uargs, p)
    mass = ca.reshape(m.function("mass_matrix")(x, p), nq, nq).T   # emitted row-major
    # M a = f + sum_c Q_c, Q_c = -T_c e_c (eqs 15-16), every other contact kept. (Not ode + M^-1 e T: past the
    # gap's zero that cancels two 1e8 terms in round-off.)
    forcing = m.function("forcing")(x, *uargs, p)
    for other in integ.contacts:
        if other is not contact:
            forcing = forcing - other.direction_sx(x) * other.torque_sx(x)
    free = ca.Function("free", [x], [ca.vertcat(x[nq:], ca.solve(mass, forcing))])
    gap, law = contact.gap_sx(x), contact.force_sx(x, ode)
    # free flight: one step (with the gap and torque where it lands), and steps to accumulate (with the gap)
    fstep = rk4(free, x, h)
    fs = {"_free_step": ca.Function("free_step", [x, h], [fstep, ca.vertcat(contact.gap_sx(fstep),
                                                                             contact.torque_sx(fstep))]),
          "_free_steps": ca.Function("free_steps", [x, h], [fstep, contact.gap_sx(fstep)]),
          "_sample": ca.Function("sample", [x], [ca.vertcat(contact.torque_sx(x), gap[0], gap[1])])}
    # the contact: RK4 on (x, P), P = int T dt, with the gap, the law and its rate after each step
    X = ca.SX.sym("X", nx + 1)
    full = ca.Function("full", [X], [ca.vertcat(m.function("ode")(X[:nx], *uargs, p), contact.torque_sx(X[:nx]))])
    step = rk4(full, X, h)
    probe = ca.Function("probe", [x], [ca.vertcat(gap[0], law[0], law[1])])
    fs["_contact_steps"] = ca.Function("contact_steps", [X, h], [step, probe(step[:nx])])
    # the end: Newton on the law's zero along one exact step of length s from a sample before it; with the gap
    # rates, energies (E, the contact's elastic energy) and H at the impact's start xa and end
    s, Xk = ca.SX.sym("s"), ca.SX.sym("Xk", nx + 1)
    si = s
    for _ in range(END_NEWTON):
        pl = probe(rk4(full, Xk, si)[:nx])
        si = si - pl[1] / pl[2]
    end = ca.Function("end", [Xk, s], [si, rk4(full, Xk, si)])
    xa, xb = ca.SX.sym("xa", nx), ca.SX.sym("xb", nx)
    extra = []
    for f in (energy, momentum):
        extra += [f(xa, p), f(xb, p)] if f is not None else [ca.SX.nan(), ca.SX.nan()]
    summary = ca.Function("summary", [xa, xb], [ca.vertcat(
        contact.gap_sx(xa)[1], contact.gap_sx(xb)[1], contact.gap_sx(xb)[0], contact.elastic_energy_sx(xb), *extra)])
    s_end, X_end = end(Xk, s)
    fs["_end_summary"] = ca.Function("end_summary", [Xk, s, xa], [s_end, X_end, summary(xa, X_end[:nx])])
    return {**fs, **_build_lock(x, X, h, mass, forcing, contact), "_maps": {}, "_nq": nq, "_nx": nx}


def _build_lock(x, X, h, mass, forcing, contact: Contact) -> dict:
    """The locked flight (e^T a = 0, every other contact kept, T_s = I e^T a_free) by RK4 on (x, P = int T_s dt);
    ``_lock``: the relative rate removed along M^-1 e (H unchanged), and the impulse that took."""
    nx, nq = x.numel(), x.numel() // 2
    e, gap = contact.direction_sx(x), contact.gap_sx(x)
    a_free, minv_e = ca.solve(mass, forcing), ca.solve(mass, e)
    curvature = ca.dot(ca.jacobian(gap[1], x[:nq]).T, x[nq:])
    a_lock, stick_torque = locked_acceleration(a_free, [e], [minv_e], [curvature])
    lock_rhs = ca.Function("lock_rhs", [x], [ca.vertcat(x[nq:], a_lock, stick_torque)])
    locked = ca.Function("locked", [X], [lock_rhs(X[:nx])])
    plastic = lock_impulse([e], [minv_e], [gap[1]])
    return {"_locked_steps": ca.Function("locked_steps", [X, h], [rk4(locked, X, h)]),
            "_lock": ca.Function("lock", [x], [ca.vertcat(x[:nq], x[nq:] - plastic * minv_e), plastic])}


def _drop(verdict: list, bad: np.ndarray, reason: str, ws: np.ndarray, *arrays: np.ndarray) -> list[np.ndarray]:
    """The tasks' arrays without the ``bad`` ones, whose windows get the verdict ``reason``."""
    for w in ws[bad]:
        verdict[w] = reason
    return [a[~bad] for a in (ws, *arrays)]


def _opening(at: np.ndarray, span: float, p_run: float, busy: bool) -> tuple[str | None, bool]:
    """A window's verdict from ``at``, (torque, gap, rate) at its first and last sample: None to measure it, else
    why not; and whether it enters sticking (its last sample pressed into the stopper)."""
    leak0, leak1 = np.abs(at[:, 0]) * span
    if busy:
        return "another contact in the window", False
    if not p_run > 0 or leak0 > ONSET_LEAK * p_run or not at[0, 1] < 0:
        return "force at the first sample", False
    if leak1 > ONSET_LEAK * p_run:
        if at[1, 0] > 0 and at[1, 1] > 0:
            return None, True
        return "force at the last sample, not pressed into the stopper", False
    return None, False


def _peak(delta: np.ndarray, h: np.ndarray) -> float:
    """The largest gap of a contact's RK4 samples [rad], refined by the parabola through the three around it
    where the steps there are equal."""
    kp = int(np.argmax(delta))
    peak = float(delta[kp])
    if 0 < kp < len(h) - 1 and h[kp] == h[kp + 1]:
        a, b, c = delta[kp - 1], delta[kp], delta[kp + 1]
        if a - 2 * b + c < 0:
            peak = float(b - 0.125 * (a - c) ** 2 / (a - 2 * b + c))
    return peak


def _cols(dm) -> np.ndarray:
    """A CasADi matrix whose columns are records, as (records, rows)."""
    return np.array(dm).T


def _closings(lo: np.ndarray, hi: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Upward zero crossings of the gap's cubic Hermite on steps with (gap, rate) ``lo`` and ``hi`` (..., 2) at
    their ends, h their lengths (broadcast): per step whether it holds one, and (..., 6) the first one's sub-step
    [s0, s1] (fractions of the step) with (gap, gap, rate, rate) at its ends, a sign change for ``cubic_root``.
    The Hermite's interior extremes (at most two) split the step."""
    y0, y1 = lo[..., 0], hi[..., 0]
    m0, m1 = lo[..., 1] * h, hi[..., 1] * h
    a = 6 * y0 + 3 * m0 - 6 * y1 + 3 * m1            # y'(s) = a s^2 + b s + m0 (per unit s)
    b = -6 * y0 - 4 * m0 + 6 * y1 - 2 * m1
    disc = b * b - 4 * a * m0
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        q = -0.5 * (b + np.copysign(root, b))      # the stable pair of quadratic roots
        c1 = np.where(a != 0, q / a, np.where(b != 0, -m0 / b, np.nan))
        c2 = np.where(q != 0, m0 / q, np.nan)
    crit = np.sort(np.stack([c1, c2], axis=-1), axis=-1)
    crit = np.where((disc >= 0)[..., None] & (crit > 0) & (crit < 1), crit, np.nan)
    pts = np.concatenate([np.zeros_like(y0)[..., None], crit, np.ones_like(y0)[..., None]], axis=-1)

    def herm(s):
        s2, s3 = s * s, s * s * s
        y = ((2 * s3 - 3 * s2 + 1) * y0[..., None] + (s3 - 2 * s2 + s) * m0[..., None]
             + (-2 * s3 + 3 * s2) * y1[..., None] + (s3 - s2) * m1[..., None])
        d = ((6 * s2 - 6 * s) * y0[..., None] + (3 * s2 - 4 * s + 1) * m0[..., None]
             + (-6 * s2 + 6 * s) * y1[..., None] + (3 * s2 - 2 * s) * m1[..., None])
        return y, d / h[..., None] if np.ndim(h) else d / h

    # the points in order; a missing (NaN) extreme carries the previous point over
    filled = pts.copy()
    for j in (1, 2):
        filled[..., j] = np.where(np.isnan(pts[..., j]), filled[..., j - 1], pts[..., j])
    ys, ds = herm(filled)
    ys[..., 0], ys[..., 3] = y0, y1
    ds[..., 0], ds[..., 3] = lo[..., 1], hi[..., 1]
    up = (ys[..., :-1] <= 0) & (ys[..., 1:] > 0)
    j = up.argmax(axis=-1)[..., None]
    pick = lambda arr, o: np.take_along_axis(arr, j + o, axis=-1)[..., 0]   # noqa: E731
    sub = np.stack([pick(filled, 0), pick(filled, 1), pick(ys, 0), pick(ys, 1), pick(ds, 0), pick(ds, 1)], axis=-1)
    return up.any(axis=-1), sub


def cubic_root(t0, t1, y0, y1, d0, d1) -> float:
    """Root in [t0, t1] of the cubic Hermite interpolant (values y0, y1 of opposite signs, derivatives d0, d1):
    Newton safeguarded by bisection, to the interval's round-off."""
    h = t1 - t0
    lo, hi, flo = 0.0, 1.0, y0
    s = y0 / (y0 - y1) if y0 != y1 else 0.5
    for _ in range(60):
        s2, s3 = s * s, s * s * s
        f = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * d1
        if f == 0:
            return t0 + s * h
        if (f > 0) == (flo > 0):
            lo, flo = s, f
        else:
            hi = s
        df = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * h * d0 + (-6 * s2 + 6 * s) * y1
              + (3 * s2 - 2 * s) * h * d1)
        step = s - f / df if df != 0 else 0.5 * (lo + hi)
        if not (lo < step < hi):
            step = 0.5 * (lo + hi)
        if abs(step - s) <= 1e-16:
            return t0 + step * h
        s = step
    return t0 + s * h
