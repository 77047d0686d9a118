"""The optimal-control examples at reduced size: convergence, constraints, landing, identification."""

import importlib.util
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from selfimpact.control import ocp
from selfimpact.runtime.model import Model

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def swing_model():
    return Model.load("swing")


@pytest.fixture(scope="module")
def solved(swing_model):
    return ocp.swing(swing_model, N=25)


def test_swing_nlp_converges_and_constraints_hold(solved):
    res = solved
    assert res.success and res.status == "Solve_Succeeded"
    assert res.defect < 1e-8                                     # multiple-shooting continuity
    assert np.max(np.abs(res.u)) <= res.settings["u_max"] + 1e-8  # torque bounds
    xT = res.x[-1]
    assert abs(xT[0] - 0.8) < 1e-8 and abs(xT[1] - xT[0]) < 1e-8 and np.max(np.abs(xT[2:])) < 1e-8
    assert res.contact_nodes >= 1 and res.max_penetration > 1e-3   # through at least one knee impact


def test_open_loop_resimulation_lands_near_the_target(swing_model, solved):
    # on the NLP's own contact (k = 10) with adaptive CVODES: only the RK4 discretisation differs;
    # measured at N = 25: 0.024 rad; at N = 50: 1.2e-4 rad
    same = ocp.resimulate(swing_model, solved, k=10.0, r=1e3)
    assert abs(same.miss_theta1) < 0.05 and abs(same.miss_knee) < 0.1
    # on the stiff model (k = 1e12): measured 0.062 rad (N = 25) and 0.040 rad (N = 50) in theta1, the knee
    # 0.17 / 0.12 rad open; bounds 0.1 and 0.25 rad
    stiff = ocp.resimulate(swing_model, solved)
    assert abs(stiff.miss_theta1) < 0.1 and abs(stiff.miss_knee) < 0.25
    assert stiff.impacts >= 1 and np.all(np.isfinite(stiff.x))


def test_the_nlp_sees_exact_derivatives(swing_model):
    # the RK4 step on the generated ode, differentiated by CasADi AD, against central differences
    p = ca.DM(list(swing_model.parameters({"chi": 0.8, "k": 10.0, "r": 1e3}).vector))
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 1)
    step = ocp._rk4(swing_model.function("ode"), x, u, p, 2.5e-3)
    J = ca.Function("J", [x, u], [ca.jacobian(step, x)])
    F = ca.Function("F", [x, u], [step])
    x0, u0 = np.array([-0.2, -0.2 + 0.01, 3.0, 4.0]), np.array([0.1])
    Jad = np.array(J(x0, u0))
    eps = 1e-6
    Jfd = np.column_stack([(np.array(F(x0 + eps * e, u0)) - np.array(F(x0 - eps * e, u0))).ravel() / (2 * eps)
                           for e in np.eye(4)])
    assert np.allclose(Jad, Jfd, rtol=1e-5, atol=1e-6)


def test_identification_recovers_chi():
    res = ocp.identify(Model.load("paper"), T=0.3)
    # measured chi error 9e-5 with 1e-4 rad noise over 0.3 s (sigma_xi 2e-5); bound 1e-3
    assert abs(res.chi - res.chi_true) < 1e-3
    assert abs(res.xi - res.xi_true) < 10 * res.sigma_xi + 1e-6
    assert abs(res.log10_k - res.log10_k_true) < 0.3
    assert res.residual_rms == pytest.approx(res.noise, rel=0.1)   # the fit leaves the noise


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _number(pattern: str, text: str) -> float:
    m = re.search(pattern, text, re.S)
    assert m, f"{pattern!r} not in the report:\n{text}"
    return float(m.group(1))


def test_example_scripts_write_reports(tmp_path):
    assert _load("swing").main(["--N", "25", "--out", str(tmp_path / "swing")]) == 0
    assert _load("identify").main(["--T", "0.3", "--out", str(tmp_path / "identify")]) == 0
    for sub, fig in (("swing", "swing.png"), ("identify", "identify.png")):
        assert (tmp_path / sub / fig).stat().st_size > 10_000
        assert f"![{sub}]({fig})" in (tmp_path / sub / "REPORT.md").read_text()
    # the reports state what the tests above check on the same problems, with the same bounds
    swing = (tmp_path / "swing" / "REPORT.md").read_text()
    assert swing.startswith("# Swing problem") and "IPOPT: Solve_Succeeded" in swing
    assert _number(r"largest shooting gap ([-+0-9.e]+)", swing) < 1e-8
    u_max, bound = _number(r"max \|u\| = ([-+0-9.e]+) N m", swing), _number(r"N m \(bound ([-+0-9.e]+)\)", swing)
    assert u_max <= bound + 1e-8
    assert _number(r"(\d+) nodes in contact", swing) >= 1
    # open loop on the NLP's contact (k = 10), then on the stiff model: the bounds of the resimulation test
    assert abs(_number(r"k = 10\), CVODES: theta1\(T\) - target = ([-+0-9.e]+) rad", swing)) < 0.05
    assert abs(_number(r"r = 1e10\): theta1\(T\) - target = ([-+0-9.e]+) rad", swing)) < 0.1
    ident = (tmp_path / "identify" / "REPORT.md").read_text()
    assert ident.startswith("# Identification")
    # chi error bound 1e-3 (measured 9e-5 with 1e-4 rad noise over 0.3 s), residual rms within 10 % of the noise
    chi = _number(r"; chi = ([-+0-9.e]+) \(true", ident)
    true = _number(r"; chi = [-+0-9.e]+ \(true ([-+0-9.e]+)", ident)
    err = _number(r"error ([-+0-9.e]+)\)", ident)
    assert abs(err) < 1e-3 and chi == pytest.approx(true + err, abs=1e-6)
    assert _number(r"residual rms ([-+0-9.e]+) rad against noise", ident) == pytest.approx(1e-4, rel=0.1)
