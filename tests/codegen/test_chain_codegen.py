"""The generated functions of chains (the shipped leg3 and arm4, and chains written here), checked numerically
against what they must equal, computed from the other emitted functions or from the two-link format:

- ``ode``: M(q) a = forcing + sum_j Q_j with Q_j = -torque_j e_j (``mass_matrix``, ``forcing``, each stopper's
  ``torque`` and ``direction``), solved here by numpy: the LDL^T factor in the generated code against LU;
- a stopper given chi: its law T = k delta + 2 xi sqrt(k I(x)) delta' with I from ``<stopper>_inertia``, and
  1/I = e^T M^-1 e from ``mass_matrix``; its rate against a central difference along xdot;
- ``ode_jac`` against CasADi's own derivative of ``ode``;
- a two-link chain in the chain format with the paper's numbers: the same ``ode`` as the two-link format's.

Tolerances are relative to the largest entry (rounding of sums of terms up to k delta ~ 1e5 N m in contact).
"""

import numpy as np
import pytest

from selfimpact.derive import emit, scene
from selfimpact.runtime import Model

RNG = np.random.default_rng(24)


@pytest.fixture(scope="module", params=["leg3", "arm4"])
def model(request):
    return Model.load(request.param)


def _states(m: Model, n: int, in_contact: bool) -> list[np.ndarray]:
    """Random states; with ``in_contact`` each put 1e-9 .. 1e-6 rad into one of the stoppers, closing."""
    out = []
    params = m.parameters()
    contacts = m.contacts(params)
    for i in range(n):
        x = np.concatenate([RNG.uniform(-2, 2, m.nq), RNG.uniform(-6, 6, m.nq)])
        if in_contact:
            c = contacts[i % len(contacts)]
            gap, _ = c.gap(x)
            e = c.direction(x)
            j = int(np.nonzero(e)[0][-1])
            x[j] += (-gap + 10 ** RNG.uniform(-9, -6)) / e[j]
            x[m.nq + j] += (abs(c.gap(x)[1]) + 1.0) / e[j]        # closing at >= 1 rad/s
        out.append(x)
    return out


@pytest.mark.parametrize("in_contact", [False, True], ids=["free", "contact"])
def test_the_ode_solves_the_mass_matrix_form(model, in_contact):
    p = model.parameters()
    vec = list(p.vector)
    u = [0.3] * len(model.inputs)
    uargs = [u] if model.inputs else []
    contacts = model.contacts(p)
    for x in _states(model, 40, in_contact):
        M = np.array(model.function("mass_matrix")(x, vec)).reshape(model.nq, model.nq)
        f = np.array(model.function("forcing")(x, *uargs, vec)).ravel()
        Q = sum(-c.torque(x) * c.direction(x) for c in contacts)
        want = np.linalg.solve(M, f + Q)
        got = np.array(model.function("ode")(x, *uargs, vec)).ravel()
        np.testing.assert_array_equal(got[:model.nq], x[model.nq:])
        scale = np.max(np.abs(np.linalg.solve(M, np.abs(f) + np.abs(Q))))
        assert np.max(np.abs(got[model.nq:] - want)) <= 1e-12 * scale


def test_a_damping_ratio_stopper_damps_with_the_inertia_of_the_configuration(model):
    p = model.parameters()
    vec = list(p.vector)
    for c in model.contacts(p):
        if c.damping != "xi":
            continue
        for x in _states(model, 10, True):
            M = np.array(model.function("mass_matrix")(x, vec)).reshape(model.nq, model.nq)
            e = c.direction(x)
            inertia = c.inertia(x)
            assert inertia == pytest.approx(1.0 / (e @ np.linalg.solve(M, e)), rel=1e-13)
            delta, rate = c.gap(x)
            T, _ = np.array(model.function(f"{c.name}_force")(x, np.zeros(model.nx), vec)).ravel()
            want = c.k * delta + 2 * c.xi_value * np.sqrt(c.k * inertia) * rate
            assert T == pytest.approx(want, rel=1e-12, abs=1e-12 * abs(c.k * delta))


def test_the_law_rate_is_the_derivative_along_xdot(model):
    """dT/dt = dT/dx . xdot (the gap atoms and, for a damping ratio, dI/dt = I^2 sum_k w^T dM/dq_k w v_k) against a
    central difference of T along xdot, relative step 1e-6 (agreement to ~1e-7)."""
    p = model.parameters()
    vec = list(p.vector)
    for c in model.contacts(p):
        force = model.function(f"{c.name}_force")
        for x in _states(model, 8, False):
            xdot = RNG.uniform(-3, 3, model.nx)
            _, rate = np.array(force(x, xdot, vec)).ravel()
            h = 1e-6
            plus = float(force(x + h * xdot, np.zeros(model.nx), vec)[0])
            minus = float(force(x - h * xdot, np.zeros(model.nx), vec)[0])
            assert rate == pytest.approx((plus - minus) / (2 * h), rel=1e-6, abs=1e-6 * c.k)


def test_the_ode_jacobian_is_the_derivative_of_the_ode():
    import casadi as ca

    m = Model.load("leg3")
    vec = list(m.parameters().vector)
    x = ca.SX.sym("x", m.nx)
    u = [0.2] * len(m.inputs)
    ad = ca.Function("ad", [x], [ca.jacobian(m.function("ode")(x, u, vec), x)])
    for xv in _states(m, 20, False) + _states(m, 20, True):
        want = np.array(ad(xv))
        got = np.array(m.function("ode_jac")(xv, u, vec)).reshape(m.nx, m.nx)
        assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))


TWO_LINK = """name = "{name}"
targets = ["casadi"]
free = ["{k}", "{c}", "{r}"]
outputs = ["energy"]
{body}
[initial]
state = [-1.0, -1.0, 0.0, 0.0]
"""
LEGACY = """[geometry]
upper = { mass = 0.1, length = 0.1 }
lower = { mass = 0.1, length = 0.1 }
[contact]
k = 1e12
c = 1000.0
r = 1e10
"""
CHAIN = """[[geometry.links]]
name = "upper"
mass = 0.1
length = 0.1
[[geometry.links]]
name = "lower"
mass = 0.1
length = 0.1
[[stoppers]]
name = "knee"
joint = "lower"
side = "upper"
k = 1e12
c = 1000.0
r = 1e10
"""


def test_the_two_link_format_is_the_chain_of_two(tmp_path):
    """The paper's geometry with a constant c written both ways: the same ode (to rounding), the same free
    parameters under the two naming schemes, the chain's bare aliases accepted."""
    models = {}
    for name, body, names in (("legacy", LEGACY, ("k", "c", "r")), ("chained", CHAIN, ("k", "c", "r"))):
        path = tmp_path / f"{name}.toml"
        path.write_text(TWO_LINK.format(name=name, body=body, k=names[0], c=names[1], r=names[2]))
        models[name] = Model.load(emit.write(scene.load(path), tmp_path / "gen"))
    a, b = models["legacy"], models["chained"]
    assert a.free == ("k", "c", "r") and b.free == ("knee.k", "knee.c", "knee.r")
    pa = a.parameters({"c": 800.0, "k": 1e11, "r": 1e9})
    pb = b.parameters({"c": 800.0, "k": 1e11, "r": 1e9})          # bare names: the one stopper's
    assert pa.vector == pb.vector == (1e11, 800.0, 1e9)
    for x in _states(a, 30, False) + _states(a, 30, True):
        ya = np.array(a.function("ode")(x, list(pa.vector))).ravel()
        yb = np.array(b.function("ode")(x, list(pb.vector))).ravel()
        assert np.max(np.abs(ya - yb)) <= 1e-13 * np.max(np.abs(ya))


NESTED = """name = "nested"
targets = ["casadi"]
outputs = ["penetration"]
[[geometry.links]]
name = "a"
mass = 1.0
length = 0.3
[[geometry.links]]
name = "b"
mass = 1.0
length = 0.3
[[stoppers]]
name = "knee"
joint = "b"
side = "upper"
angle = 0.5
chi = 0.8
[[stoppers]]
name = "{other}"
joint = "b"
side = "lower"
angle = -0.5
chi = 0.8
[initial]
state = [0.0, 0.0, 0.0, 0.0]
"""


@pytest.mark.parametrize("other", ["rate_knee", "dot_knee", "knee_delta", "rate"])
def test_stoppers_whose_names_nest_keep_their_own_gaps_and_inertias(tmp_path, other):
    """Each stopper's atoms (gap, rate, inertia) are named after it; names chosen so that a quantity-first naming
    (delta_rate_knee: the knee's rate, or the gap of rate_knee) would make two stoppers share one. Each stopper's
    gap and rate must be its own joint's, exactly (one subtraction each)."""
    (tmp_path / "s.toml").write_text(NESTED.format(other=other))
    m = Model.load(emit.write(scene.load(tmp_path / "s.toml"), tmp_path / "generated"))
    knee, second = m.contacts(m.parameters())
    x = np.array([0.1, 0.7, 0.3, 2.3])                    # phi = 0.6, phi' = 2.0
    assert knee.gap(x) == pytest.approx((0.6 - 0.5, 2.0), abs=1e-15)
    assert second.gap(x) == pytest.approx((-0.5 - 0.6, -2.0), abs=1e-15)
    vec = list(m.parameters().vector)
    for c in (knee, second):
        T, _ = np.array(m.function(f"{c.name}_force")(x, np.zeros(4), vec)).ravel()
        delta, rate = c.gap(x)
        want = c.k * delta + 2 * c.xi_value * np.sqrt(c.k * c.inertia(x)) * rate
        assert T == pytest.approx(want, rel=1e-12)


def test_joint_positions_are_the_links_laid_end_to_end(model):
    """``joint_positions``: the distal end of link j is sum_{i <= j} l_i (sin theta_i, -cos theta_i) from the hip
    (angles from the downward vertical, as the kinetic energy's positions); numbers against numbers (1e-15 m:
    rounding of a sum of N terms of ~0.5 m)."""
    v = model.parameters().values
    lengths = np.array([v[f"l{i}"] for i in range(1, model.nq + 1)])
    f = model.function("joint_positions")
    for x in _states(model, 10, False):
        th = x[:model.nq]
        want = np.cumsum(lengths[:, None] * np.stack([np.sin(th), -np.cos(th)], axis=1), axis=0).ravel()
        got = np.array(f(x, list(model.parameters().vector))).ravel()
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
