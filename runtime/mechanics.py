"""What the rigid modes need of a chain, from the emitted functions only: the active-set rigid model.

Built from the scene's generated Functions (no SymPy, no law written here): the mass matrix M(q), the forcing f
(every generalised force but the contacts: free flight is M a = f), and per contact its gap delta_i and gap rate
(delta_i > 0: penetration) and its direction e_i = d(delta_i)/dq, the columns of E(q) (NQ x m). From those:

- the Delassus matrix W = E^T M^-1 E (m x m; W_ii = 1 / I_i, I_i the contact's effective inertia, eq 20);
- **impacts** (Newton's law per contact, simultaneous impacts as one linear complementarity problem over the
  touching set A, in the manner of Siconos' event-driven scheme): impulses P_A >= 0 with
  v+ = v- - W_AA P_A, w = -v+ - chi max(v-, 0) >= 0 and P^T w = 0, i.e. the LCP
  w = W_AA P + q, q_i = -v-_i - chi_i max(v-_i, 0), over the touching contacts that close or rest, in stages
  (``Mechanics.impact``: a touching contact the impulses turn round to closing takes the next stage). Each closing
  contact leaves at no less than chi_i times its closing speed; a contact that would not close stays (P_i = 0).
  The impulses are internal (angular momentum about the hip unchanged) and every stage loses
  sum P_i (1 - chi_i) v-_i / 2 >= 0 of kinetic energy;
- **locked contacts** (sticking): M a = f - E_S lambda with E_S^T a + (dE_S^T/dt) v = 0, so
  W_SS lambda = E_S^T a_free + (dE_S^T/dt) v; lambda_i >= 0 is the torque contact i carries. A contact is
  released when its lambda falls through zero; which of the touching contacts lock is again an LCP
  (w = W lambda - (E^T a_free + dE^T/dt v), lambda >= 0, w >= 0: no gap accelerating inwards, no pull).

LCPs with at most ``ENUMERATION_MAX`` contacts are solved by enumerating the index sets (exact, and W is positive
definite for stoppers on distinct joints, so the solution is unique); larger ones by Lemke's complementary pivoting.
Shapes: x (NX,) theta1..thetaN [rad] then omega1..omegaN [rad/s]; contact vectors (m,) in ``Model.contacts`` order.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .contact import Contact, cached

#: LCPs of at most this many contacts are solved by enumeration of the 2^m index sets, larger ones by Lemke
ENUMERATION_MAX = 4
#: stages of one impact (Newton's law re-applied to the touching contacts the impulses turned round to closing)
MAX_STAGES = 64
#: a touching contact with a gap rate within this of zero (relative to the fastest, in rad/s) is at rest
RATE_SLACK = 1e-12
#: rad per rad of the largest angle: how far beyond its stopper a projected gap lands (a few ulps of the angles)
PROJECTION_MARGIN = 8e-16
#: relative slack of the LCP's sign conditions (relative to the largest |q| and |W| |z|: rounding is ~1e-16 of them)
LCP_TOL = 1e-12


def lcp_enumerate(W: np.ndarray, q: np.ndarray, tol: float = LCP_TOL) -> np.ndarray:
    """z >= 0 with w = W z + q >= 0 and z^T w = 0, by trying the index sets of the non-zero z in order of size
    (the empty set first: q >= 0 means nothing acts). For W positive definite the first set that satisfies the
    signs is the unique solution. Raises ValueError when none does (W not a P-matrix)."""
    n = len(q)
    # slack relative to the problem's own scale (no absolute floor: a closing speed of 1e-11 rad/s is an impact)
    q_scale, w_scale = float(np.max(np.abs(q), initial=0.0)), float(np.max(np.abs(W), initial=0.0))
    for size in range(n + 1):
        for chosen in itertools.combinations(range(n), size):
            z = np.zeros(n)
            if size:
                idx = list(chosen)
                try:
                    z[idx] = np.linalg.solve(W[np.ix_(idx, idx)], -q[idx])
                except np.linalg.LinAlgError:
                    continue
                if np.any(z[idx] < -tol * float(np.max(np.abs(z)))):
                    continue
            w = W @ z + q
            if np.all(w >= -tol * (q_scale + w_scale * float(np.max(np.abs(z), initial=0.0)))):
                return np.maximum(z, 0.0)
    raise ValueError(f"no solution of the LCP by enumeration (W = {W.tolist()}, q = {q.tolist()})")


def lcp_lemke(W: np.ndarray, q: np.ndarray, max_pivots: int = 1000) -> np.ndarray:
    """The LCP of ``lcp_enumerate`` by Lemke's method (covering vector of ones; ratio-test ties go to the smallest
    row, no lexicographic rule). Terminates for W positive definite (fuzzed: 20k degenerate problems); raises
    ValueError on a ray or after ``max_pivots``."""
    n = len(q)
    if np.all(q >= 0):
        return np.zeros(n)
    # tableau rows: w - W z - z0 * 1 = q; basis starts as w; columns 0..n-1 w, n..2n-1 z, 2n the artificial z0
    T = np.hstack([np.eye(n), -W, -np.ones((n, 1)), q.reshape(-1, 1)]).astype(float)
    basis = list(range(n))
    row = int(np.argmin(q))
    entering = 2 * n
    for _ in range(max_pivots):
        T[row] /= T[row, entering]
        for r in range(n):
            if r != row:
                T[r] -= T[r, entering] * T[row]
        leaving, basis[row] = basis[row], entering
        if leaving == 2 * n:
            break
        entering = leaving + n if leaving < n else leaving - n
        col = T[:, entering]
        ratios = np.where(col > 1e-14, T[:, -1] / np.where(col > 1e-14, col, 1.0), np.inf)
        if not np.isfinite(ratios).any():
            raise ValueError(f"Lemke's method met a ray (W = {W.tolist()}, q = {q.tolist()})")
        row = int(np.argmin(ratios))
    else:
        raise ValueError(f"Lemke's method did not end in {max_pivots} pivots")
    z = np.zeros(n)
    for r, var in enumerate(basis):
        if n <= var < 2 * n:
            z[var - n] = T[r, -1]
    return np.maximum(z, 0.0)


def solve_lcp(W: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The LCP w = W z + q, z >= 0, w >= 0, z^T w = 0: by enumeration up to ENUMERATION_MAX unknowns, else Lemke
    (one unknown in closed form, z = max(0, -q / W): the enumeration's answer without its overhead, ~0.3 ms)."""
    if not (np.all(np.isfinite(W)) and np.all(np.isfinite(q))):
        raise ValueError(f"an LCP with non-finite entries (W = {np.asarray(W).tolist()}, q = {np.asarray(q).tolist()})")
    if len(q) == 1 and W[0, 0] > 0:
        return np.array([max(0.0, -float(q[0]) / float(W[0, 0]))])
    return lcp_enumerate(W, q) if len(q) <= ENUMERATION_MAX else lcp_lemke(W, q)


def rk4(f: ca.Function, X, h):
    """One classical Runge-Kutta step of x' = f(x) from X over h (CasADi expressions)."""
    k1 = f(X)
    k2 = f(X + h / 2 * k1)
    k3 = f(X + h / 2 * k2)
    k4 = f(X + h * k3)
    return X + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def locked_acceleration(a_free, E, minv_E, bias) -> tuple:
    """Accelerations and contact torques with the contacts of columns E (their M^-1 e in ``minv_E``, their gaps'
    curvature terms dE^T/dt v in ``bias``) locked: M a = f - E lambda, E^T a + bias = 0, so
    (E^T M^-1 E) lambda = E^T a_free + bias and a = a_free - M^-1 E lambda (CasADi expressions; one contact:
    lambda = I (e^T a_free + bias), I = 1 / (e^T M^-1 e) the effective inertia, eq 20)."""
    if not E:
        return a_free, ca.SX(0, 1)
    if len(E) == 1:
        lam = (1.0 / ca.dot(E[0], minv_E[0])) * (ca.dot(E[0], a_free) + bias[0])
        return a_free - minv_E[0] * lam, lam
    E_S, M_E = ca.horzcat(*E), ca.horzcat(*minv_E)
    lam = ca.solve(E_S.T @ M_E, ca.vertcat(*[ca.dot(e, a_free) + b for e, b in zip(E, bias)]))
    return a_free - M_E @ lam, lam


def lock_impulse(E, minv_E, rates):
    """The impulses P that stop the gap rates ``rates`` of the contacts of columns E: (E^T M^-1 E) P = rates (a
    plastic, bilateral lock; CasADi expressions; one contact: P = I rate)."""
    if len(E) == 1:
        return (1.0 / ca.dot(E[0], minv_E[0])) * rates[0]
    return ca.solve(ca.horzcat(*E).T @ ca.horzcat(*minv_E), ca.vertcat(*rates))


@dataclass(frozen=True)
class Jump:
    """An impact: the state after (NX,), each contact's impulse P (m,) [N m s], its closing speed where it first
    took an impulse (else its gap rate before) [rad/s], and the kinetic energy its impulses removed [J]. Unpacks as
    (x, P)."""

    x: np.ndarray
    impulse: np.ndarray
    closing: np.ndarray
    lost: np.ndarray

    def __iter__(self):
        return iter((self.x, self.impulse))


class Mechanics:
    """The rigid model of a scene at one parameter set: free flight, impacts and locked contacts.

    ``contacts`` are the ``Model.contacts(params)`` the gaps and directions come from; ``u`` the joint torques
    [N m], held constant. Locked sets are tuples of contact indices (sorted); ``()`` is free flight.
    """

    def __init__(self, model, params, contacts: list[Contact], u=None):
        self.model, self.contacts = model, list(contacts)
        self.names = tuple(c.name for c in self.contacts)
        self.nq, self.nx = int(model.nq), int(model.nx)
        nq = self.nq
        x = ca.SX.sym("x", self.nx)
        self._x = x
        self._p = list(params.vector)
        p = ca.DM(self._p)
        uargs = [ca.DM(list(np.zeros(len(model.inputs)) if u is None else u))] if model.inputs else []
        mass = ca.reshape(model.function("mass_matrix")(x, p), nq, nq).T    # emitted row-major
        forcing = model.function("forcing")(x, *uargs, p)
        gaps = [c.gap_sx(x) for c in self.contacts]
        self._gap = ca.vertcat(*[g[0] for g in gaps]) if gaps else ca.SX(0, 1)
        self._rate = ca.vertcat(*[g[1] for g in gaps]) if gaps else ca.SX(0, 1)
        self._E = [c.direction_sx(x) for c in self.contacts]
        self._mass, self._a_free = mass, ca.solve(mass, forcing)
        self._minv_e = [ca.solve(mass, e) for e in self._E]
        # the gap's acceleration is e^T a + (d rate / dq) v: the second term vanishes for gaps linear in q
        self._bias = [ca.dot(ca.jacobian(r, x[:nq]).T, x[nq:]) for r in ca.vertsplit(self._rate)] if gaps else []
        m = len(self.contacts)
        W = ca.SX(m, m)
        for i in range(m):
            for j in range(m):
                W[i, j] = ca.dot(self._E[i], self._minv_e[j])
        demand = ca.vertcat(*[ca.dot(e, self._a_free) + b for e, b in zip(self._E, self._bias)]) if m else ca.SX(0, 1)
        minv_E = ca.horzcat(*self._minv_e) if m else ca.SX(nq, 0)
        #: (gap, rate, W, M^-1 E, E^T a_free + dE^T/dt v) at a state, in one vector (one conversion to numpy):
        #: everything an event's law needs
        self._at = ca.Function("contacts_at", [x], [ca.vertcat(self._gap, self._rate, ca.vec(W), ca.vec(minv_E),
                                                               demand)])
        self._last: dict[bytes, tuple] = {}
        self.free_rhs = ca.Function("free", [x], [ca.vertcat(x[nq:], self._a_free)])
        energy = model.function("mechanical_energy") if model.has("mechanical_energy") else None
        momentum = model.function("angular_momentum") if model.has("angular_momentum") else None
        self._energy = ca.Function("energy", [x], [energy(x, p)]) if energy is not None else None
        self._momentum = ca.Function("momentum", [x], [momentum(x, p)]) if momentum is not None else None
        self._sets: dict = {}

    # -- numbers at a state ------------------------------------------------------------------------------

    def at(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """(gaps (m,) [rad], gap rates (m,) [rad/s], W (m, m) [1/(kg m^2)], M^-1 E (NQ, m), demand (m,)
        [rad/s^2]) at x; demand = E^T a_free + dE^T/dt v, the gaps' acceleration in free flight. The last few
        states' answers are kept (an event asks several times about the same state; read-only arrays)."""
        x = np.ascontiguousarray(x, dtype=float)
        key = x.tobytes()
        hit = self._last.get(key)
        if hit is not None:
            return hit
        m, nq = len(self.contacts), self.nq
        v = np.array(self._at(x)).ravel()
        cuts = np.cumsum([m, m, m * m, nq * m])
        gap, rate, W, minv_E, demand = np.split(v, cuts)
        out = (gap, rate, W.reshape(m, m, order="F"), minv_E.reshape(nq, m, order="F"), demand)
        for a in out:
            a.flags.writeable = False
        if len(self._last) >= 8:
            self._last.pop(next(iter(self._last)))
        self._last[key] = out
        return out

    def inertia(self, x: np.ndarray, i: int) -> float:
        """Effective inertia of contact i at x, I_i = 1 / (e_i^T M^-1 e_i) [kg m^2] (eq 20)."""
        return 1.0 / float(self.at(x)[2][i, i])

    def impact(self, x: np.ndarray, active, chi) -> Jump:
        """Newton's law over the touching contacts ``active`` (indices) with restitutions ``chi`` (m,), in stages
        within the instant: each stage solves the LCP above over the touching contacts that close or rest
        (v- >= 0: one that is opening takes no part, as it would gain energy held at zero rate) and the next stage
        takes those the impulses turned round to closing. Every stage dissipates,
        sum P_i (v-_i + v+_i) / 2 = sum P_i (1 - chi_i) v-_i / 2 >= 0, and ends with no touching contact closing.
        Unpacks as (state after, impulses P (m,) [N m s], zero off ``active``)."""
        active = list(active)
        m = len(self.contacts)
        chi = np.broadcast_to(np.asarray(chi, dtype=float), (m,))
        y = np.array(x, dtype=float)
        P, lost, took = np.zeros(m), np.zeros(m), np.zeros(m, dtype=bool)
        closing = np.array(self.at(y)[1])
        for _ in range(MAX_STAGES):
            _, rate, W, minv_E, _ = self.at(y)
            slack = RATE_SLACK * max(1.0, float(np.max(np.abs(rate[active]), initial=0.0)))
            part = [i for i in active if rate[i] >= -slack]
            if not any(rate[i] > slack for i in part):
                break
            v = rate[part]
            Pa = solve_lcp(W[np.ix_(part, part)], -v - chi[part] * np.maximum(v, 0.0))
            for i, p in zip(part, Pa):
                if p > 0 and not took[i]:
                    closing[i], took[i] = rate[i], True
            lost[part] += Pa * (2 * v - W[np.ix_(part, part)] @ Pa) / 2
            P[part] += Pa
            y[self.nq:] -= minv_E[:, part] @ Pa
        else:
            raise ValueError(f"the impact did not end in {MAX_STAGES} stages (the touching contacts kept turning each "
                             "other round to closing)")
        return Jump(y, P, closing, lost)

    def lock(self, x: np.ndarray, S) -> np.ndarray:
        """The state with the gap rates of the contacts S removed by a plastic impulse along M^-1 E_S (either
        sign: a bilateral lock of contacts already at rest to within the resting speed; the angular momentum
        about the hip unchanged)."""
        idx = list(S)
        y = np.array(x, dtype=float)
        if idx:
            y[self.nq:] -= self.at(x)[3][:, idx] @ self.lock_impulses(x, idx)
        return y

    def lock_impulses(self, x: np.ndarray, S) -> np.ndarray:
        """The impulses (|S|,) [N m s] that stop the gap rates of the contacts S: W_SS P = rates (``lock``)."""
        idx = list(S)
        _, rate, W, _, _ = self.at(x)
        return np.linalg.solve(W[np.ix_(idx, idx)], rate[idx])

    def project(self, x: np.ndarray) -> np.ndarray:
        """The state with every positive gap (a contact a rounding's width inside its stopper) moved onto its
        stopper along M^-1 E (the least change of configuration in the kinetic metric), rates unchanged. A
        state resting a few 1e-13 rad inside an unpressed stopper is otherwise an event at every step."""
        y = np.array(x, dtype=float)
        for _ in range(4):
            gap, _, W, minv_E, _ = self.at(y)
            inside = [i for i in range(len(gap)) if gap[i] > 0]
            if not inside:
                break
            # aim a little beyond the surface: landing exactly on it leaves half the states an ulp inside
            aim = gap[inside] + PROJECTION_MARGIN * np.maximum(1.0, np.abs(y[:self.nq]).max())
            y[:self.nq] -= minv_E[:, inside] @ np.linalg.solve(W[np.ix_(inside, inside)], aim)
        return y

    def pressed(self, x: np.ndarray, candidates) -> tuple[int, ...]:
        """Which of the ``candidates`` (touching, at rest relative to their stoppers) the free motion presses
        into their stoppers: those with lambda > 0 in the acceleration LCP over the candidates."""
        idx = list(candidates)
        if not idx:
            return ()
        _, _, W, _, demand = self.at(x)
        lam = solve_lcp(W[np.ix_(idx, idx)], -demand[idx])
        return tuple(i for i, value in zip(idx, lam) if value > 0)

    def energy(self, x: np.ndarray) -> float:
        """The rigid model's energy T + V [J] (the emitted ``mechanical_energy``: without the contacts' elastic
        terms, which belong to the compliant model)."""
        return float(self._energy(x)) if self._energy is not None else float("nan")

    def momentum(self, x: np.ndarray) -> float:
        """Angular momentum about the hip [kg m^2/s] (NaN where the scene does not emit it)."""
        return float(self._momentum(x)) if self._momentum is not None else float("nan")

    def ahead(self, x: np.ndarray, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Free flight from x by n RK4 steps of h [s], every contact open: the gaps [rad] and their rates [rad/s]
        after each step, (n, m) each. A look-ahead for where the next impact falls (cached per (h, n))."""
        def build():
            X = self._x
            xn = rk4(self.free_rhs, X, h)
            gaps = ca.Function("gaps", [X], [ca.vertcat(self._gap, self._rate)])
            return ca.Function("ahead_step", [X], [xn, gaps(xn)]).mapaccum("ahead", n)
        out = np.array(cached(self._sets, ("ahead", h, n), build)(x)[1])
        m = len(self.contacts)
        return out[:m].T, out[m:].T

    # -- a locked set as Functions -----------------------------------------------------------------------

    def locked(self, S: tuple[int, ...]) -> LockedSet:
        """The dynamics and events of the locked set S (cached per set)."""
        return cached(self._sets, tuple(S), lambda: LockedSet(self, tuple(S)))


class LockedSet:
    """Free flight with the contacts S locked, as CasADi Functions of x.

    ``rhs(x)`` -> xdot; ``events(x)`` -> (h (m,), dh/dt (m,)) with h_j the gap of a contact j not in S (an event
    when it rises through zero: an impact) and h_i = lambda_i for i in S (an event when it falls through zero: a
    release); ``event(k)`` the k-th as a scalar Function (for ``runtime.events.locate``); ``rising[k]`` the
    direction of event k.
    """

    def __init__(self, mech: Mechanics, S: tuple[int, ...]):
        x, nq = mech._x, mech.nq
        self.S = S
        a, lam = locked_acceleration(mech._a_free, [mech._E[i] for i in S], [mech._minv_e[i] for i in S],
                                     [mech._bias[i] for i in S])
        f = ca.vertcat(x[nq:], a)
        self.rhs = ca.Function("locked", [x], [f])
        values, rates, rising = [], [], []
        for k in range(len(mech.contacts)):
            if k in S:
                li = lam[S.index(k)]
                values.append(li)
                rates.append(ca.dot(ca.jacobian(li, x).T, f))
                rising.append(False)
            else:
                values.append(mech._gap[k])
                rates.append(mech._rate[k])
                rising.append(True)
        self.rising = tuple(rising)
        self.events = ca.Function("events", [x], [ca.vertcat(*values), ca.vertcat(*rates)]) if values else None
        self._one = [ca.Function(f"event{k}", [x], [values[k], rates[k]]) for k in range(len(values))]
        self.multipliers = ca.Function("lambda", [x], [lam])
        self._maps: dict = {}

    def event(self, k: int) -> ca.Function:
        """Event k as x -> (h, dh/dt)."""
        return self._one[k]

    def mapped(self, n: int) -> ca.Function:
        """``events`` mapped over n states (cached: a map costs ~0.2 ms to build)."""
        return cached(self._maps, n, lambda: self.events.map(n))
