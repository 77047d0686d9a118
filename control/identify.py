"""Identification of the knee's restitution and stiffness from sampled angles, through CVODES.

Least squares on the two angles at every sample for (xi, log10 k), by Levenberg-Marquardt; the residuals'
Jacobian comes from CVODES forward sensitivities (CasADi). CVODES' own warnings (``mxstep steps taken``,
``t + h = t``) are held back unless ``verbose``; a parameter at which it cannot integrate is a rejected step,
and one at the guess or the truth is refused by name with CVODES' reason.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from selfimpact.numeric import bisect_decreasing, is_real
from selfimpact.runtime import SettingError
from selfimpact.runtime.contact import damping
from selfimpact.runtime.model import Model

from . import arguments, quiet

#: the most samples ``identify`` fits (its CVODES output grid)
MAX_SAMPLES = 100_000


@dataclass
class Identification:
    """An identification of (xi, log10 k) from sampled angles.

    Attributes
    ----------
    xi, chi, log10_k : float
        Estimated damping ratio, its restitution (eq 17) and log10 of k [N m/rad].
    xi_true, chi_true, log10_k_true : float
        The values the data were simulated with.
    sigma_xi, sigma_log10_k : float
        Standard errors from the Gauss-Newton covariance.
    iterations : int
        Levenberg-Marquardt iterations.
    residual_rms : float
        Root mean square residual [rad].
    noise : float
        Standard deviation of the added noise [rad].
    t : numpy.ndarray
        Sample times [s], shape (n,).
    data, fit : numpy.ndarray
        Noisy and fitted angles theta1, theta2 [rad], shape (n, 2).
    failed_evaluations : int
        Trial parameters at which CVODES could not integrate the model (each a rejected step).
    nonfinite_evaluations : int
        CasADi's reports of a NaN or Inf from the ode inside CVODES (a diverging integration at such a trial;
        shown only when ``verbose``).
    message : str
        How the iteration ended: converged, stationary, at ``max_iter``, or stopped where CVODES cannot compute
        the sensitivities (the standard errors are then NaN).
    """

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
    failed_evaluations: int = 0
    message: str = ""
    nonfinite_evaluations: int = 0


def _reason(error: RuntimeError) -> str:
    """CVODES' return flag from CasADi's error (``CV_TOO_MUCH_WORK`` ...), else the error's last line."""
    text = str(error)
    flag = re.search(r'CVode\w* returned "(\w+)"', text)
    return flag.group(1) if flag else text.strip().splitlines()[-1][:200]


def identify(model: Model, *, chi_true: float = 0.7, k_true: float = 1e6, r: float = 1e8, T: float = 0.6,
             rate: float = 1000.0, noise: float = 1e-4, seed: int = 3, guess: tuple[float, float] = (0.02, 5.0),
             max_iter: int = 30, verbose: bool = False) -> Identification:
    """Estimate (xi, log10 k) from noisy angles sampled at ``rate`` Hz over T s of a simulated swing.

    The restitution depends on xi = c / (2 sqrt(k I)) alone, so (xi, log10 k) rather than (c, k): c and k
    trade off along constant xi. The residuals are the two angles at every sample; their Jacobian comes
    from CVODES forward sensitivities (CasADi), the step from Levenberg-Marquardt.

    Parameters
    ----------
    model : selfimpact.runtime.Model
        A scene in the two-link format with c, k and r free (e.g. ``paper``).
    chi_true, k_true : float
        Restitution and stiffness [N m/rad] of the simulated data.
    r : float
        Switch steepness.
    T : float
        Observed time [s].
    rate : float
        Sampling rate [Hz].
    noise : float
        Standard deviation of the Gaussian noise on the angles [rad].
    seed : int
        Seed of the noise.
    guess : tuple of float
        Starting (xi, log10 k).
    max_iter : int
        Iteration limit.
    verbose : bool
        Show CVODES' warnings (held back otherwise).

    Returns
    -------
    Identification

    Raises
    ------
    selfimpact.runtime.SettingError
        The scene lacks free c, k and r, an argument is out of range (the message names it), or CVODES cannot
        integrate the model at the truth or at the guess (the message names which, and CVODES' reason).
    """
    arguments.model(model)
    if not (model.two_link and {"c", "k", "r"} <= set(model.free)):
        raise SettingError(f"scene {model.scene!r}: identify fits the damping c and stiffness k of the two-link "
                           f"format's knee; the scene has free parameters {model.free}")
    chi_true = arguments.restitution("chi_true", chi_true)
    k_true = arguments.positive("k_true", k_true, "N m/rad")
    r = arguments.positive("r", r, "1")
    T = arguments.positive("T", T, "s")
    rate = arguments.positive("rate", rate, "Hz")
    noise = arguments.nonnegative("noise", noise, "rad")
    seed = arguments.count("seed", seed, 0, 2**63 - 1)
    max_iter = arguments.count("max_iter", max_iter, 1, arguments.MAX_ITER)
    verbose = arguments.flag("verbose", verbose)
    if (isinstance(guess, (str, bytes, dict)) or not hasattr(guess, "__len__") or len(guess) != 2
            or not all(is_real(g) and math.isfinite(arguments.as_float(g)) for g in guess) or not guess[0] > 0):
        raise SettingError(f"guess = {arguments.shown(guess)}: allowed two finite numbers (xi > 0, log10 k)")
    samples = round(T * rate) if math.isfinite(T * rate) else math.inf
    if not 1 <= samples <= MAX_SAMPLES:
        way = "lengthen T or raise the rate" if samples < 1 else "shorten T or lower the rate"
        raise SettingError(f"T = {T:g} s at rate = {rate:g} Hz gives {samples:g} samples: allowed 1 .. "
                           f"{MAX_SAMPLES} samples ({way})")
    n = int(samples)
    inertia = model.inertia(model.parameters().values)
    grid = list(np.arange(1, n + 1) / rate)
    x = ca.SX.sym("x", model.nx)
    q = ca.SX.sym("q", 2)                       # (xi, log10 k)
    kk = 10 ** q[1]
    cc = damping(q[0], kk, inertia)
    names = model.free
    values = {"c": cc, "k": kk, "r": r}
    pvec = ca.vertcat(*[values[nm] for nm in names])
    uargs = [ca.DM.zeros(len(model.inputs))] if model.inputs else []
    dae = {"x": x, "p": q, "ode": model.function("ode")(x, *uargs, pvec)}
    F = ca.integrator("F", "cvodes", dae, 0.0, grid, {"reltol": 1e-10, "abstol": 1e-12, "max_num_steps": 100000})
    x0 = model.initial_state
    angles = lambda qq: F(x0=x0, p=qq)["xf"][:model.nq, :]
    qs = ca.MX.sym("q", 2)
    res_fun = ca.Function("res", [qs], [ca.vec(angles(qs))])
    jac_fun = ca.Function("res_jac", [qs], [ca.jacobian(ca.vec(angles(qs)), qs)])
    failed = 0
    tally = quiet.Tally()

    def evaluate(fun, qq, refuse: tuple[str, str] | None = None):
        """fun(qq) as an array; None where CVODES fails (a SettingError naming ``refuse``'s argument, with its
        advice, if given)."""
        nonlocal failed
        try:
            with quiet.held(verbose, tally):
                return np.array(fun(qq))
        except RuntimeError as error:
            if refuse is not None:
                raise SettingError(f"{refuse[0]}: CVODES cannot integrate the model over T = {T:g} s there "
                                   f"({_reason(error)}); {refuse[1]}") from None
            failed += 1
            return None

    rest = model.function("restitution")
    xi_true = bisect_decreasing(lambda z: float(rest(z)), chi_true, 0.0, 1.0)
    q_true = np.array([xi_true, math.log10(k_true)])
    clean = evaluate(res_fun, q_true, (f"chi_true = {chi_true!r}, k_true = {k_true!r} N m/rad",
                                       "try a softer k_true or a shorter T")).ravel()
    rng = np.random.default_rng(seed)
    data = clean + rng.normal(0.0, noise, clean.shape)
    qk = np.array(guess, dtype=float)
    lam = 1e-2
    at_guess = (f"guess = {arguments.shown(guess)}", "start nearer the data's values (the default guess is "
                "(0.02, 5.0): xi 0.02, k 1e5 N m/rad)")
    r_k = evaluate(res_fun, qk, at_guess).ravel() - data
    cost = r_k @ r_k
    it = 0
    message = f"stopped at max_iter = {max_iter}"
    for it in range(1, max_iter + 1):  # noqa: B007 (it is reported after the loop)
        J = evaluate(jac_fun, qk, at_guess if it == 1 else None)
        if J is None:
            # the sensitivities fail where the residual did not: no step can be computed from here
            message = (f"stopped: CVODES cannot compute the sensitivities at xi = {qk[0]:.6g}, log10 k = "
                       f"{qk[1]:.6g}")
            break
        A = J.T @ J
        grad = J.T @ r_k
        if np.linalg.norm(grad) <= 1e-10 * np.linalg.norm(J) * np.linalg.norm(r_k) or lam > 1e6:
            message = "stationary: no step lowers the cost further"   # to rounding
            break
        step = np.linalg.solve(A + lam * np.diag(np.diag(A)), -grad)
        trial = qk + step
        trial[0] = max(trial[0], 1e-6)
        r_t = evaluate(res_fun, trial)
        r_t = None if r_t is None else r_t.ravel() - data
        if r_t is not None and r_t @ r_t < cost:
            done = abs(cost - r_t @ r_t) < 1e-10 * cost or np.max(np.abs(step)) < 1e-10 * (1 + np.max(np.abs(qk)))
            qk, r_k, cost = trial, r_t, r_t @ r_t
            lam = max(lam / 5, 1e-8)
            if done:
                message = "converged"
                break
        else:
            lam *= 10
    J = evaluate(jac_fun, qk)
    dof = max(1, len(r_k) - 2)
    s2 = cost / dof
    cov = s2 * np.linalg.pinv(J.T @ J) if J is not None else np.full((2, 2), math.nan)
    t = np.arange(0, n + 1) / rate
    fit = evaluate(res_fun, qk).ravel()
    return Identification(float(qk[0]), float(rest(qk[0])), float(qk[1]), xi_true, chi_true, math.log10(k_true),
                          float(math.sqrt(cov[0, 0])), float(math.sqrt(cov[1, 1])), it,
                          float(math.sqrt(cost / len(r_k))), noise, t[1:], data.reshape(-1, model.nq),
                          fit.reshape(-1, model.nq), failed, f"{message} after {it} iterations", tally.nonfinite)
