"""Optimal control and identification on a generated scene with CasADi (exact derivatives throughout).

- ``swing``: direct multiple shooting with ``casadi.Opti`` and IPOPT. The dynamics are the scene's
  generated ``ode`` integrated by fixed-step RK4 inside each control interval, so every derivative IPOPT
  sees comes from CasADi's AD of the generated SX (no finite differences). The contact must be smooth on
  the NLP's step: k = 10 N m/rad gives omega0 = sqrt(k / I) = 370 rad/s (an impact of ~8 ms, resolved by
  2.5 ms RK4 substeps, omega0 h = 0.93 < 2.8, RK4's stability limit) and r = 1e3 keeps r v / omega0 >> 1
  for impacts faster than ~0.4 rad/s. Measured: with 1 s and a linear initial guess IPOPT did not
  converge in 1000 iterations (NaN in the RK4 rollouts of wild iterates); with T = 0.5 s (one forward
  half-swing) and the passive swing as the initial guess it converges.
- ``resimulate``: the optimal piecewise-constant torque applied open loop to the stiff model (any k, r;
  compliant CVODES with the sticking mode), to say how far the result lands from the target.
- ``identify``: least squares through CVODES (forward sensitivities from CasADi) on sampled angles, for
  the damping ratio xi (hence chi) and log10 k, by Levenberg-Marquardt.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.sticking import StickingSimulator


@dataclass
class SwingResult:
    t: np.ndarray          # node times [s], N + 1
    x: np.ndarray          # states at the nodes, (N + 1, 4)
    u: np.ndarray          # hip torque per interval [N m], N
    status: str
    success: bool
    iterations: int
    cost: float            # int u^2 dt [N^2 m^2 s]
    defect: float          # largest multiple-shooting gap
    solve_time: float
    settings: dict
    contact_nodes: int     # nodes with the knee in contact (penetration > 0)
    max_penetration: float


def _rk4(f, x, u, p, h):
    k1 = f(x, u, p)
    k2 = f(x + h / 2 * k1, u, p)
    k3 = f(x + h / 2 * k2, u, p)
    k4 = f(x + h * k3, u, p)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def swing(model: Model, *, T: float = 0.5, N: int = 50, substeps: int = 4, target: float = 0.8,
          u_max: float = 0.5, chi: float = 0.8, k: float = 10.0, r: float = 1e3, x0=None,
          print_level: int = 0) -> SwingResult:
    """Hip torque taking the leg from ``x0`` (default: the scene's, at rest) to theta1 = ``target``
    with the knee against its stopper and at rest at time T, minimising int u^2 dt, |u| <= u_max."""
    if "hip" not in model.inputs:
        raise ValueError(f"scene {model.scene!r} has inputs {model.inputs}: the swing problem needs the hip torque")
    params = model.parameters({"chi": chi, "k": k, "r": r})
    p = ca.DM(list(params.vector))
    f = model.function("ode")
    x0 = np.asarray(model.initial_state if x0 is None else x0, dtype=float)
    opti = ca.Opti()
    X = opti.variable(4, N + 1)
    U = opti.variable(1, N)
    h = T / N / substeps
    defects = []
    for i in range(N):
        xi = X[:, i]
        for _ in range(substeps):
            xi = _rk4(f, xi, U[:, i], p, h)
        defects.append(X[:, i + 1] - xi)
        opti.subject_to(X[:, i + 1] == xi)
    opti.subject_to(X[:, 0] == x0)
    opti.subject_to(opti.bounded(-u_max, U, u_max))
    opti.subject_to(X[0, N] == target)
    knee = model.contacts(params)[0]
    opti.subject_to(knee.gap_sx(X[:, N])[0] == 0)                     # knee against its stopper
    opti.subject_to(X[2:, N] == 0)                                     # held there, at rest
    opti.minimize(ca.sumsqr(U) * (T / N))
    # initial guess: the passive swing (u = 0) through the same RK4, which already strikes the stopper
    guess = [x0]
    for _ in range(N):
        xi = ca.DM(guess[-1])
        for _ in range(substeps):
            xi = _rk4(f, xi, ca.DM.zeros(1), p, h)
        guess.append(np.array(xi).ravel())
    opti.set_initial(X, np.array(guess).T)
    opti.set_initial(U, 0.0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": print_level, "max_iter": 1000, "tol": 1e-10,
                                                  "sb": "yes"})
    start = time.perf_counter()
    try:
        sol = opti.solve()
        success = True
        get = sol.value
        stats = sol.stats()
    except RuntimeError:
        success = False
        get = opti.debug.value
        stats = opti.stats()
    xs = np.array(get(X)).T
    us = np.array(get(U)).ravel()
    gap = max(float(np.max(np.abs(get(d)))) for d in defects)
    delta = knee.gaps(xs)[:, 0]
    return SwingResult(np.linspace(0, T, N + 1), xs, us, stats.get("return_status", "?"), success,
                       int(stats.get("iter_count", -1)), float(np.sum(us**2) * T / N), gap,
                       time.perf_counter() - start, {"chi": chi, "k": k, "r": r, "u_max": u_max, "T": T, "N": N,
                                                     "substeps": substeps, "target": target},
                       int(np.sum(delta > 0)), float(delta.max()))


@dataclass
class Resimulation:
    t: np.ndarray
    x: np.ndarray
    impacts: int
    sticking_phases: int
    miss_theta1: float       # theta1(T) - target [rad]
    miss_knee: float         # theta2(T) - theta1(T) - phi_s [rad]
    miss_rates: float        # max |omega(T)| [rad/s]
    settings: dict


def resimulate(model: Model, result: SwingResult, *, chi: float | None = None, k: float = 1e12,
               r: float = 1e10, dt_out: float = 1e-3) -> Resimulation:
    """Apply the optimal torques open loop to the model at stiffness k (compliant, sticking mode on)."""
    chi = result.settings["chi"] if chi is None else chi
    params = model.parameters({"chi": chi, "k": k, "r": r})
    options = SolverOptions(dt_out=dt_out, chunk=max(dt_out, float(result.t[1] - result.t[0])))
    x = result.x[0].copy()
    ts, xs = [0.0], [x.copy()]
    impacts = sticks = 0
    for i, u in enumerate(result.u):
        t0, t1 = float(result.t[i]), float(result.t[i + 1])
        sim = StickingSimulator(model, params, options, u=[float(u)])
        res = sim.run(x, t1, t0=t0)
        traj, phases = res.trajectory, res.phases
        ts += list(traj.t[1:])
        xs += list(traj.x[1:])
        x = traj.x[-1].copy()
        grown = np.diff(traj.impulse[:, 0]) > 1e-12
        impacts += int(np.sum(grown[1:] & ~grown[:-1]) + (1 if len(grown) and grown[0] else 0))
        sticks += sum(p.mode.endswith("stick") for p in phases)
    target = result.settings["target"]
    knee_gap = model.contacts(params)[0].gap(x)[0]
    return Resimulation(np.array(ts), np.array(xs), impacts, sticks, float(x[0] - target), float(knee_gap),
                        float(np.max(np.abs(x[2:]))), {"chi": chi, "k": k, "r": r})


@dataclass
class Identification:
    xi: float
    chi: float
    log10_k: float
    xi_true: float
    chi_true: float
    log10_k_true: float
    sigma_xi: float
    sigma_log10_k: float
    iterations: int
    residual_rms: float      # rad
    noise: float             # rad
    t: np.ndarray
    data: np.ndarray
    fit: np.ndarray


def identify(model: Model, *, chi_true: float = 0.7, k_true: float = 1e6, r: float = 1e8, T: float = 0.6,
             rate: float = 1000.0, noise: float = 1e-4, seed: int = 3, guess: tuple[float, float] = (0.02, 5.0),
             max_iter: int = 30) -> Identification:
    """Estimate (xi, log10 k) from noisy angles sampled at ``rate`` Hz over T s of a simulated swing.

    The restitution depends on xi = c / (2 sqrt(k I)) alone, so (xi, log10 k) rather than (c, k): c and k
    trade off along constant xi. The residuals are the two angles at every sample; their Jacobian comes
    from CVODES forward sensitivities (CasADi), the step from Levenberg-Marquardt.
    """
    inertia = model.inertia(model.parameters().values)
    n = int(round(T * rate))
    grid = list(np.arange(1, n + 1) / rate)
    x = ca.SX.sym("x", 4)
    q = ca.SX.sym("q", 2)                       # (xi, log10 k)
    kk = 10 ** q[1]
    cc = 2 * q[0] * ca.sqrt(kk * inertia)
    names = model.free
    values = {"c": cc, "k": kk, "r": r}
    pvec = ca.vertcat(*[values[nm] for nm in names])
    uargs = [ca.DM.zeros(len(model.inputs))] if model.inputs else []
    dae = {"x": x, "p": q, "ode": model.function("ode")(x, *uargs, pvec)}
    F = ca.integrator("F", "cvodes", dae, 0.0, grid, {"reltol": 1e-10, "abstol": 1e-12, "max_num_steps": 100000})
    x0 = model.initial_state
    angles = lambda qq: F(x0=x0, p=qq)["xf"][:2, :]
    qs = ca.MX.sym("q", 2)
    res_fun = ca.Function("res", [qs], [ca.vec(angles(qs))])
    jac_fun = ca.Function("res_jac", [qs], [ca.jacobian(ca.vec(angles(qs)), qs)])
    from selfimpact.numeric import bisect_decreasing

    rest = model.function("restitution")
    xi_true = bisect_decreasing(lambda z: float(rest(z)), chi_true, 0.0, 1.0)
    q_true = np.array([xi_true, math.log10(k_true)])
    clean = np.array(res_fun(q_true)).ravel()
    rng = np.random.default_rng(seed)
    data = clean + rng.normal(0.0, noise, clean.shape)
    qk = np.array(guess, dtype=float)
    lam = 1e-2
    r_k = np.array(res_fun(qk)).ravel() - data
    cost = r_k @ r_k
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 (it is reported after the loop)
        J = np.array(jac_fun(qk))
        A = J.T @ J
        grad = J.T @ r_k
        if np.linalg.norm(grad) <= 1e-10 * np.linalg.norm(J) * np.linalg.norm(r_k) or lam > 1e6:
            break   # stationary to rounding: no step can lower the cost further
        step = np.linalg.solve(A + lam * np.diag(np.diag(A)), -grad)
        trial = qk + step
        trial[0] = max(trial[0], 1e-6)
        r_t = np.array(res_fun(trial)).ravel() - data
        if r_t @ r_t < cost:
            done = abs(cost - r_t @ r_t) < 1e-10 * cost or np.max(np.abs(step)) < 1e-10 * (1 + np.max(np.abs(qk)))
            qk, r_k, cost = trial, r_t, r_t @ r_t
            lam = max(lam / 5, 1e-8)
            if done:
                break
        else:
            lam *= 10
    J = np.array(jac_fun(qk))
    dof = max(1, len(r_k) - 2)
    s2 = cost / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    t = np.arange(0, n + 1) / rate
    fit = np.array(res_fun(qk)).ravel()
    return Identification(float(qk[0]), float(rest(qk[0])), float(qk[1]), xi_true, chi_true, math.log10(k_true),
                          float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1])), it,
                          float(math.sqrt(cost / len(r_k))), noise, t[1:], data.reshape(-1, 2), fit.reshape(-1, 2))
