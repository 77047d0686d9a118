"""The restitution appendix: derived branches against an independent numerical integration."""

import math

import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from selfimpact.derive import restitution as R
from selfimpact.derive import symbols as s
from selfimpact.derive.geometry import Geometry, Link, paper_geometry


def integrate_unit_impact(xi: float) -> tuple[float, float]:
    """psi'' + 2 xi psi' + psi = 0, psi(0) = 0, psi'(0) = -1, integrated by DOP853 (rtol 1e-13) to
    the first up-crossing of the contact force psi + 2 xi psi'. Returns (tau_c, psi'(tau_c))."""
    def force(t, y):
        return y[0] + 2 * xi * y[1]
    force.direction, force.terminal = 1, True
    sol = solve_ivp(lambda t, y: [y[1], -2 * xi * y[1] - y[0]], (0, 50), [0.0, -1.0],
                    method="DOP853", rtol=1e-13, atol=1e-20, events=force)
    return sol.t_events[0][0], sol.y_events[0][0][1]


XIS = [0.0, 1e-3, 0.05, 0.2, 0.5, 0.7071, 0.9, 0.999, 0.99999, 1.0, 1.00001, 1.0005, 1.2, 2, 5, 20, 100]


@pytest.mark.parametrize("xi", XIS)
def test_chi_and_duration_match_integration(xi):
    """Relative agreement <= 1e-9 on both chi and tau_c (measured: ~1e-11 at worst, xi = 100)."""
    tau_c, chi = integrate_unit_impact(xi)
    assert R.chi_of_xi(xi) == pytest.approx(chi, rel=1e-9)
    tau_formula = float(sp.lambdify(s.xi, R.contact_end(), "math")(xi))
    assert tau_formula == pytest.approx(tau_c, rel=1e-9)


def test_paper_scene_inertia_and_duration():
    rep = R.report(paper_geometry(), 1e12, c=0.0)
    assert rep.inertia == pytest.approx(7.2917e-5, rel=1e-4)  # the paper prints 4 digits
    assert rep.duration == pytest.approx(2.68e-8, rel=2e-3)  # the paper prints 2.68e-8 s
    assert rep.chi == 1.0 and rep.branch.startswith("undamped")


@pytest.mark.parametrize("branch", [R.underdamped, R.critically_damped, R.overdamped])
def test_branch_solution_satisfies_oscillator(branch):
    b = branch()
    psi = b.psi
    xi = s.xi if branch is not R.critically_damped else 1
    residual = psi.diff(s.tau, 2) + 2 * xi * psi.diff(s.tau) + psi
    assert sp.simplify(residual) == 0
    assert sp.simplify(psi.subs(s.tau, 0)) == 0
    assert sp.simplify(psi.diff(s.tau).subs(s.tau, 0)) == -1


@pytest.mark.parametrize("xi", [0.01, 0.3, 0.8, 0.99, 1.0, 1.01, 3.0, 50.0])
def test_emitted_form_equals_each_derived_branch(xi):
    """The single stable Piecewise that is emitted equals the branch derived for that xi (1e-13)."""
    b = R.underdamped() if xi < 1 else R.critically_damped() if xi == 1 else R.overdamped()
    # the derived closed forms cancel badly in floating point (e.g. 2 xi^2 - 2 xi sigma - 1 at
    # large xi), so they are evaluated with 40 digits; the emitted form is evaluated in doubles
    tau_b = float(b.tau_c.evalf(40, subs={s.xi: sp.Rational(str(xi))}))
    chi_b = float(b.chi.evalf(40, subs={s.xi: sp.Rational(str(xi))}))
    assert float(sp.lambdify(s.xi, R.contact_end(), 'math')(xi)) == pytest.approx(tau_b, rel=1e-13)
    assert R.chi_of_xi(xi) == pytest.approx(chi_b, rel=1e-13)


def test_critical_values_and_continuity():
    """xi = 1: tau_c = 2, chi = e^-2 exactly; continuous across the series band edges."""
    assert R.critically_damped().tau_c == 2 and R.critically_damped().chi == sp.exp(-2)
    for edge in (math.sqrt(1 - 1e-3), math.sqrt(1 + 1e-3)):
        below, above = R.chi_of_xi(edge * (1 - 1e-12)), R.chi_of_xi(edge * (1 + 1e-12))
        assert below == pytest.approx(above, rel=1e-11)


def test_chi_strictly_decreasing_and_inverse_round_trips():
    xs = [i * 0.05 for i in range(400)]
    chis = [R.chi_of_xi(x) for x in xs]
    assert all(a > b for a, b in zip(chis, chis[1:]))
    for chi in (1.0, 0.999, 0.9, 0.8, 0.5, 0.2, 0.1353352832366127, 0.01, 1e-3, 1e-6):
        assert R.chi_of_xi(R.xi_for_chi(chi)) == pytest.approx(chi, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, math.nan, math.inf])
def test_inverse_rejects_out_of_range(bad):
    with pytest.raises(ValueError, match="0 < chi <= 1"):
        R.report(paper_geometry(), 1e12, chi=bad)


def test_chi_zero_error_names_the_damping_for_1e_minus_3():
    with pytest.raises(ValueError) as err:
        R.report(paper_geometry(), 1e12, chi=0.0)
    msg = str(err.value)
    c_small = 2 * R.xi_for_chi(1e-3) * math.sqrt(1e12 * 7.291666666666667e-5)
    assert "no finite damping" in msg and f"{c_small:.6g}" in msg


def test_effective_inertia_is_projection_for_general_links():
    """I = 1/(e^T M^-1 e) checked against a direct numeric inverse, stopper at 0.4 rad."""
    import numpy as np

    geo = Geometry(Link(0.3, 0.4, 0.1, 0.002), Link(0.7, 0.2, 0.15, 0.001), stopper_angle=0.4)
    m1, m2, l1, l2, d1, d2, J1, J2, _, ps = geo.values()
    M = np.array([[J1 + m1 * d1**2 + m2 * l1**2, m2 * l1 * d2 * math.cos(ps)],
                  [m2 * l1 * d2 * math.cos(ps), J2 + m2 * d2**2]])
    e = np.array([1.0, -1.0])
    assert R.inertia_of(geo) == pytest.approx(1 / (e @ np.linalg.solve(M, e)), rel=1e-13)


def test_asinh_series_is_sympys_series():
    """The emitted series near xi = 1 from asinh's Maclaurin coefficients is SymPy's own series, term for term."""
    x = sp.Symbol("x")
    for order in (1, 4, R.SERIES_ORDER):
        series = sp.series(2 * sp.asinh(x) / x, x, 0, 2 * order).removeO()
        assert sp.srepr(R.asinh_series(order)) == sp.srepr(series)


def damping_ratio_steps_built(chi, prefix="newton", steps=R.NEWTON_STEPS):
    """R.damping_ratio_steps with every Newton step built from contact_end and contact_end_rate (the
    generator builds the first and renames its symbols for the others)."""
    y = -sp.log(chi)
    w = sp.Symbol(f"{prefix}_w0", real=True)
    defs = [(w, y / 2)]
    scale = 2 / sp.pi
    for n in range(steps + 1):
        ch = sp.Symbol(f"{prefix}_cosh{n}", real=True)
        x = sp.Symbol(f"{prefix}_xi{n}" if n < steps else f"{prefix}_xi", real=True)
        defs += [(ch, (sp.exp(w) + sp.exp(-w)) / 2), (x, scale * sp.tanh(w) * ch)]
        if n == steps:
            break
        t = sp.Symbol(f"{prefix}_tau{n}", real=True)
        defs.append((t, R.contact_end(x)))
        slope = (t + x * R.contact_end_rate(x, t)) * scale * ch
        w_next = sp.Symbol(f"{prefix}_w{n + 1}", real=True)
        defs.append((w_next, w - (x * t - y) / slope))
        w = w_next
    return tuple(defs)


@pytest.mark.parametrize("prefix, steps", [("newton", R.NEWTON_STEPS), ("a", 12)])
def test_renamed_newton_steps_are_the_built_ones(prefix, steps):
    """Renaming the first Newton step's symbols gives exactly the tree that building each step gives."""
    renamed = R.damping_ratio_steps(s.chi, prefix, steps)
    built = damping_ratio_steps_built(s.chi, prefix, steps)
    assert [(a.name, sp.srepr(e)) for a, e in renamed] == [(a.name, sp.srepr(e)) for a, e in built]


def test_inverse_inertia_by_adjugate_is_by_inverse():
    """e^T M^-1 e cancelled: the 2x2 adjugate over the determinant gives the tree M.inv() gives."""
    eom = R._eom()
    by_inverse = sp.cancel((R.E.T * R._mass_at_stopper(eom).inv() * R.E)[0, 0])
    assert sp.srepr(R._inverse_inertia(eom)) == sp.srepr(by_inverse)
