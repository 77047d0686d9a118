"""chi as a true free parameter (issue 17 item 2): the generated functions take chi and compute
c = 2 xi(chi) sqrt(k I) inside, differentiably, so that chi can be a decision variable of a CasADi NLP;
and the restitution relation as CasADi functions, damping_ratio(chi) and damping(chi, k[, p])."""

import math

import casadi as ca
import numpy as np
import pytest

from selfimpact.derive import emit, restitution, scene
from selfimpact.runtime.model import Model
from selfimpact.runtime.simulate import simulate

LEG = """name = "{name}"
description = "a soft leg for the chi-free tests"
targets = ["casadi"]
free = [{free}, "k"]
inputs = ["hip"]
outputs = ["energy"]
[geometry]
upper = {{ mass = 7.0, length = 0.43 }}
lower = {{ mass = 3.5, length = 0.45 }}
stopper_angle = 0.05
[contact]
k = 1e6
chi = 0.7
r = 1e8
[initial]
state = [-1.0, -1.3, 0.0, 0.0]
t_end = 1.0
"""


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """The same leg twice: chi free (legchi) and c free (legc), generated into a temp folder."""
    root = tmp_path_factory.mktemp("chi_free")
    out = {}
    for name, free in (("legchi", '"chi"'), ("legc", '"c"')):
        path = root / f"{name}.toml"
        path.write_text(LEG.format(name=name, free=free))
        out[name] = Model.load(emit.write(scene.load(path), root / "gen"))
    return out


def test_the_functions_take_chi_and_no_c_is_baked(models):
    m = models["legchi"]
    assert m.free == ("chi", "k")
    assert "c" not in m.baked
    assert m.signatures["ode"]["args"][-1]["entries"] == ("chi", "k")
    assert m.signatures["ode"]["args"][-1]["units"] == ("1", "N m/rad")
    assert m.nominal == {"chi": 0.7, "k": 1e6}
    p = m.parameters({"chi": 0.6, "k": 2e6})
    assert p.vector == (0.6, 2e6)  # unconverted
    xi = float(m.function("damping_ratio")(0.6))
    assert p.values["c"] == pytest.approx(2 * xi * math.sqrt(2e6 * m.inertia(p.values)), rel=1e-15)
    # c given: the functions still take chi, from the derived relation
    q = m.parameters({"c": p.values["c"], "k": 2e6})
    assert q.vector[0] == pytest.approx(0.6, abs=1e-14)


@pytest.mark.parametrize("chi", [0.99, 0.9, 0.8, 0.5, 0.3, 0.135, 0.1, 1e-2, 1e-3, 1e-6, 1e-9])
def test_damping_ratio_inverts_the_restitution(models, chi):
    m = models["legchi"]
    xi = float(m.function("damping_ratio")(chi))
    assert xi == pytest.approx(restitution.xi_for_chi(chi), rel=1e-13)  # bisection on the SymPy chi(xi)
    assert float(m.function("restitution")(xi)) == pytest.approx(chi, rel=4e-15)


def test_damping_ratio_at_and_near_the_elastic_end(models):
    f = models["legchi"].function("damping_ratio")
    assert float(f(1.0)) == 0.0
    rest = models["legchi"].function("restitution")
    for chi in (1 - 1e-12, 1 - 1e-9, 1 - 1e-6, 1 - 1e-4):
        # xi itself is ill-conditioned here (relative error ~ eps / (1 - chi)); chi round-trips to an ulp
        assert float(rest(float(f(chi)))) == pytest.approx(chi, abs=3e-16)


def test_damping_is_two_xi_sqrt_k_inertia_and_its_derivatives_are_the_inverse_functions(models):
    m = models["legchi"]
    inertia = m.inertia(m.parameters().values)
    chi, k = ca.SX.sym("chi"), ca.SX.sym("k")
    c = m.function("damping")(chi, k)
    dc = ca.Function("dc", [chi, k], [ca.jacobian(c, ca.vertcat(chi, k))])
    xi = restitution.xi_for_chi(0.6)
    assert float(m.function("damping")(0.6, 1e6)) == pytest.approx(2 * xi * math.sqrt(1e6 * inertia), rel=1e-14)
    # d xi / d chi by the implicit function theorem: 1 / (d chi / d xi) of the emitted chi(xi)
    z = ca.SX.sym("z")
    dchi_dxi = float(ca.Function("d", [z], [ca.jacobian(m.function("restitution")(z), z)])(xi))
    d = np.array(dc(0.6, 1e6)).ravel()
    assert d[0] == pytest.approx(2 * math.sqrt(1e6 * inertia) / dchi_dxi, rel=1e-10)
    assert d[1] == pytest.approx(xi * math.sqrt(inertia / 1e6), rel=1e-12)


@pytest.mark.slow   # 21 s
def test_an_nlp_gradient_wrt_chi_through_the_ode_matches_finite_differences(models):
    """chi as a decision variable: the gradient of an RK4 shooting objective through the generated ode
    (soft stopper k = 300 N m/rad so that a fixed step resolves the impact) against central differences,
    and IPOPT recovering chi from the energy it leaves."""
    m = models["legchi"]
    chi = ca.MX.sym("chi")
    step = ca.Function("rk4", [chi], [_rk4_step_map(m, chi)])
    grad = ca.Function("g", [chi], [ca.gradient(step(chi), chi)])
    for c0 in (0.4, 0.7):
        h = 1e-5
        fd = (float(step(c0 + h)) - float(step(c0 - h))) / (2 * h)
        assert float(grad(c0)) == pytest.approx(fd, rel=1e-6), c0
        assert abs(fd) > 1e-3   # the impact's energy loss really depends on chi
    target = float(step(0.55))
    nlp = {"x": chi, "f": (step(chi) - target) ** 2 * 1e4}
    solver = ca.nlpsol("fit", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-14})
    sol = solver(x0=0.9, lbx=0.05, ubx=1.0)
    assert solver.stats()["success"]
    assert float(sol["x"]) == pytest.approx(0.55, abs=1e-6)


def _rk4_step_map(m, chi):
    ode, energy = m.function("ode"), m.function("energy")
    k = 300.0
    p = ca.vertcat(chi, k)
    x = ca.MX(ca.DM(m.initial_state))
    u = ca.MX(ca.DM([0.0]))
    n, t_end = 600, 0.6
    h = t_end / n
    x_s, p_s = ca.MX.sym("x", 4), ca.MX.sym("p", 2)
    k1 = ode(x_s, u, p_s)
    k2 = ode(x_s + h / 2 * k1, u, p_s)
    k3 = ode(x_s + h / 2 * k2, u, p_s)
    k4 = ode(x_s + h * k3, u, p_s)
    rk = ca.Function("rk", [x_s, p_s], [x_s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    run = rk.mapaccum(n)
    xs = run(x, ca.repmat(p, 1, n))
    return energy(xs[:, -1], p)


def test_a_chi_free_run_equals_the_c_free_run_at_the_converted_c(models):
    mchi, mc = models["legchi"], models["legc"]
    a = simulate(mchi, {"chi": 0.6}, t_end=1.0)
    c = a.params.values["c"]
    assert a.params.vector == (0.6, 1e6)
    # the same right-hand side, in and out of contact (the knee at 0.05 rad, within +-1e-3 of it)
    rng = np.random.default_rng(3)
    ode_chi, ode_c = mchi.function("ode"), mc.function("ode")
    for _ in range(200):
        th1 = rng.uniform(-2, 2)
        x = [th1, th1 + 0.05 + rng.uniform(-1e-3, 1e-3), rng.uniform(-5, 5), rng.uniform(-5, 5)]
        u = [rng.uniform(-10, 10)]
        want = np.array(ode_c(x, u, [c, 1e6])).ravel()
        got = np.array(ode_chi(x, u, [0.6, 1e6])).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
    b = simulate(mc, {"c": c}, t_end=1.0)
    # the runs agree as closely as two c-free runs whose c differ by a few ulp (impacts amplify rounding)
    ulps = simulate(mc, {"c": c * (1 + 4e-16)}, t_end=1.0)
    spread = np.max(np.abs(ulps.trajectory.x - b.trajectory.x))
    assert len(a.impacts) == len(b.impacts) >= 2
    assert np.max(np.abs(a.trajectory.x - b.trajectory.x)) <= max(1e-8, 10 * spread)
    # impact times likewise: the few-ulp change of c moves them by up to ~5e-9 s (measured), so the bound is that
    # spread, never below 1e-9 s
    t_spread = max(abs(iu.t - ib.t) for iu, ib in zip(ulps.impacts, b.impacts))
    for ia, ib in zip(a.impacts, b.impacts):
        assert ia.t == pytest.approx(ib.t, abs=max(1e-9, 10 * t_spread))
        assert ia.chi == pytest.approx(ib.chi, abs=1e-6)
        assert ia.chi == pytest.approx(0.6, abs=2e-3)
