"""The fits of eqs 22-23 (analysis/fit.py) on data that is not exactly on the law: R^2 is about the mean, the
parameters are the least-squares ones, the refusals say so. The exact-data recoveries are in test_cycles.py.

Why the bounds can fail: the omega data of eq 23 sit at ~8.5 rad/s and vary by ~0.5, so an R^2 computed against
sum(y^2) instead of sum((y - mean)^2) reads 0.999994 where the true value is 0.966: the 1e-9 agreement with an
independent computation and the 0.99 ceiling each fail by orders of magnitude (the envelope: 0.99960 for 0.9934).
"""

import numpy as np
import pytest

from selfimpact.analysis import fit


def _r2(y, model):
    """R^2 = 1 - SS_res / SS_tot with SS_tot about the mean (the definition the docstring states)."""
    return 1 - np.sum((y - model) ** 2) / np.sum((y - np.mean(y)) ** 2)


def _chirp_data():
    t = np.linspace(0.4, 19.6, 26)
    return t, 8.53 - 0.491 * np.exp(-t / 12.0) + 0.03 * np.sin(3.0 * t)


def _envelope_data():
    t = np.linspace(0.3, 19.5, 26)
    return t, 0.02574 * np.exp(-(t / 21.9) ** 0.59) * (1 + 0.03 * np.sin(2.0 * t))


def test_r2_of_the_frequency_fit_is_about_the_mean():
    t, w = _chirp_data()
    f = fit.exponential_chirp(t, w)
    model = f["B"] - f["C"] * np.exp(-t / f["tau"])
    assert f.converged and f.points == 26
    assert f.r2 == pytest.approx(_r2(w, model), rel=1e-9)
    assert 0.9 < f.r2 < 0.99                          # measured 0.966 (about sum(y^2): 0.999994)
    # the fitted parameters are a least-squares minimum: moving any of them raises the residual
    cost = np.sum((model - w) ** 2)
    for k in range(3):
        for step in (1e-4, -1e-4):
            p = np.array([f["B"], f["C"], f["tau"]])
            p[k] *= 1 + step
            assert np.sum((p[0] - p[1] * np.exp(-t / p[2]) - w) ** 2) > cost


def test_r2_of_the_envelope_fit_is_about_the_mean():
    t, y = _envelope_data()
    f = fit.stretched_exponential(t, y)
    model = f["A"] * np.exp(-(t / f["alpha"]) ** f["beta"])
    assert f.converged
    assert f.r2 == pytest.approx(_r2(y, model), rel=1e-9)
    assert 0.98 < f.r2 < 0.998                        # measured 0.9934 (about sum(y^2): 0.99960)
    cost = np.sum((model - y) ** 2)
    for k in range(3):
        for step in (1e-4, -1e-4):
            p = np.array([f["A"], f["alpha"], f["beta"]])
            p[k] *= 1 + step
            assert np.sum((p[0] * np.exp(-(t / p[1]) ** p[2]) - y) ** 2) > cost


def test_the_fits_recover_the_law_from_a_far_start():
    # the start is the log-linear beta = 1 fit; beta = 0.35 and a 30 % chirp put the minimum far from it, so a
    # wrong Jacobian (no downhill step) or a wrong step leaves the start and misses the law by > 10 %
    t = np.linspace(0.3, 40, 30)
    f = fit.stretched_exponential(t, 2.0 * np.exp(-(t / 5.0) ** 0.35))
    assert f.converged and f.r2 > 1 - 1e-12
    assert (f["A"], f["alpha"], f["beta"]) == pytest.approx((2.0, 5.0, 0.35), rel=1e-6)
    g = fit.exponential_chirp(t, 3.0 - 1.0 * np.exp(-t / 4.0))
    assert g.converged and g.r2 > 1 - 1e-12
    assert (g["B"], g["C"], g["tau"]) == pytest.approx((3.0, 1.0, 4.0), rel=1e-6)


def test_a_growing_frequency_and_a_negative_c_are_fitted_too():
    t = np.linspace(0.4, 19.6, 26)
    f = fit.exponential_chirp(t, 8.5 + 0.4 * np.exp(-t / 6.0))
    assert f.converged and (f["B"], f["C"], f["tau"]) == pytest.approx((8.5, -0.4, 6.0), rel=1e-6)


@pytest.mark.parametrize("n", [0, 1, 3])
def test_fewer_than_four_points_are_not_fitted(n):
    t = np.linspace(0.3, 19.5, n)
    for law in (fit.stretched_exponential, fit.exponential_chirp):
        f = law(t, 0.02 * np.exp(-t / 10) if law is fit.stretched_exponential else 8.5 - 0.5 * np.exp(-t / 10))
        assert not f.converged and f.points == n and np.isnan(f.r2) and all(np.isnan(f.values))


def test_four_points_are_fitted():
    t = np.array([0.5, 3.0, 7.0, 12.0])
    f = fit.exponential_chirp(t, 8.53 - 0.491 * np.exp(-t / 12.0))
    assert f.converged and f.points == 4 and f["tau"] == pytest.approx(12.0, rel=1e-6)


def test_constant_data_have_no_r2():
    # SS_tot = 0: R^2 is undefined (nan), and the fit is not reported as converged
    t = np.linspace(0.4, 19.6, 26)
    f = fit.exponential_chirp(t, np.full_like(t, 8.5))
    assert np.isnan(f.r2) and not f.converged


def test_a_slow_decay_is_still_a_fit():
    # alpha = 5e3 s over a 20 s window is far from the 1e6 * 20 s ceiling that marks "no decay"
    t = np.linspace(0.3, 19.5, 26)
    f = fit.stretched_exponential(t, 0.02 * np.exp(-(t / 5e3) ** 1.0))
    assert f.converged and f["alpha"] == pytest.approx(5e3, rel=1e-3)


def test_fit_results_read_by_name():
    t, w = _chirp_data()
    f = fit.exponential_chirp(t, w)
    d = f.as_dict()
    assert d == {"B": f.values[0], "C": f.values[1], "tau": f.values[2], "R2": f.r2, "points": 26,
                 "converged": True}
    assert f["tau"] == f.values[2] and f.names == ("B", "C", "tau")


def test_levenberg_marquardt_reports_a_minimum_and_an_exhausted_budget():
    # a linear least-squares problem: one Gauss-Newton step is exact
    A = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]])
    b = np.array([1.0, 2.0, 2.0])
    p, ok = fit.levenberg_marquardt(lambda p: A @ p - b, lambda p: A, np.zeros(2))
    assert ok and p == pytest.approx(np.linalg.lstsq(A, b, rcond=None)[0], rel=1e-10)
    _, ok = fit.levenberg_marquardt(lambda p: np.exp(p) - np.array([5.0, 7.0]), lambda p: np.diag(np.exp(p)),
                                    np.zeros(2), max_iter=1)
    assert not ok


def test_a_short_fit_names_its_three_parameters():
    for law, names in ((fit.stretched_exponential, ("A", "alpha", "beta")), (fit.exponential_chirp, ("B", "C", "tau"))):
        f = law(np.array([0.5, 1.0]), np.array([0.02, 0.01]))
        assert f.names == names and len(f.values) == 3 and list(f.as_dict())[:3] == list(names)


@pytest.mark.parametrize("law", [fit.stretched_exponential, fit.exponential_chirp])
def test_a_minimisation_that_did_not_converge_is_not_reported_as_converged(law, monkeypatch):
    # the same data converge; with Levenberg-Marquardt reporting its budget spent, the fit must say so
    t, y = _envelope_data() if law is fit.stretched_exponential else _chirp_data()
    assert law(t, y).converged
    real = fit.levenberg_marquardt
    monkeypatch.setattr(fit, "levenberg_marquardt", lambda *a, **k: (real(*a, **k)[0], False))
    f = law(t, y)
    assert not f.converged and np.isfinite(f.r2) and all(np.isfinite(f.values))
