"""The contact and mass-matrix functions of every CasADi scene against references written here.

Nothing below comes from ``derive``: the references are the paper's equations typed in again, with
general links (centre of mass d_i from the proximal joint, inertia J_i about it):

    M = [[m1 d1^2 + J1 + m2 l1^2,          m2 l1 d2 cos(theta1 - theta2)],
         [m2 l1 d2 cos(theta1 - theta2),   m2 d2^2 + J2                 ]]                 (eqs 5-6)
    h = (m2 l1 d2 sin(theta1 - theta2) omega2^2 + (m1 d1 + m2 l1) g sin(theta1),
         -m2 l1 d2 sin(theta1 - theta2) omega1^2 + m2 d2 g sin(theta2))                      (eqs 5-6)
    delta = theta2 - theta1 - phi_s,  T = k delta + c (omega2 - omega1)                      (eq 12)
    U(z) = (1 + tanh(r z)) / 2                                                               (eq 9)
    Q_c = U(delta) U(T) T (1, -1)   (+T on the upper link, -T on the lower, eqs 12-13, 15-16)
    elastic energy U(delta) k delta^2 / 2,  e = d(delta)/dq = (-1, 1)

For uniform rods (d = l/2, J = m l^2/12) M and h reduce to the paper's coefficients (m1/3 + m2) l1^2,
m2 l1 l2 / 2, m2 l2^2 / 3, (m1/2 + m2) g l1, m2 g l2 / 2; ``test_reference_is_lagrange`` checks the
typed-in M and h against an independent sympy.physics.mechanics derivation.

Tolerances: both sides compute delta and the gap rate by the same single subtraction, so the gap
agrees to the rounding of that subtraction. Everything else is compared in units of eps = 2.2e-16
times the sum of the magnitudes of the terms (the rounding bound of a sum): near contact T is a
difference of terms k delta ~ 1e3 N m, and the switch U is accurate to ~eps absolutely, not
relatively, in its tail (U ~ 1e-300 is still correct to 1e-16). The adhesion cut's U(T) does not
amplify an error dT of T: |T U'(T) r dT| <= max(z sech^2 z) |dT| < 0.45 |dT|. Bounds: 2 eps (gap),
8 eps (M, T, dT/dt, elastic energy), 16 eps (forcing, switched torque), 64 eps for M a - f - Q_c
(Cramer's rule in the ODE, then M a again here). Measured worst (seed 13): 12 eps for M a - f - Q_c,
2 eps for forcing, 1 eps or exact elsewhere.
"""

import math

import numpy as np
import pytest
import sympy as sp

from selfimpact.derive import scene

from .conftest import GENERATED, load_casadi_module

EPS = np.finfo(float).eps
N_STATES = 400

t1, t2, w1, w2 = sp.symbols("theta1 theta2 omega1 omega2", real=True)
m1, m2, l1, l2, d1, d2, J1, J2, g, phi_s = sp.symbols("m1 m2 l1 l2 d1 d2 J1 J2 g phi_s", real=True)
GEO = (m1, m2, l1, l2, d1, d2, J1, J2, g, phi_s)
X = (t1, t2, w1, w2)

M_REF = sp.Matrix([[m1 * d1**2 + J1 + m2 * l1**2, m2 * l1 * d2 * sp.cos(t1 - t2)],
                   [m2 * l1 * d2 * sp.cos(t1 - t2), m2 * d2**2 + J2]])
H_REF = sp.Matrix([m2 * l1 * d2 * sp.sin(t1 - t2) * w2**2 + (m1 * d1 + m2 * l1) * g * sp.sin(t1),
                   -m2 * l1 * d2 * sp.sin(t1 - t2) * w1**2 + m2 * d2 * g * sp.sin(t2)])
#: each term of h separately, for the rounding scale
H_TERMS = [sp.lambdify(X + GEO, [term for term in sp.Add.make_args(sp.expand(h))], "numpy") for h in H_REF]
M_NUM = sp.lambdify(X + GEO, M_REF, "numpy")
H_NUM = sp.lambdify(X + GEO, H_REF, "numpy")


def test_reference_is_lagrange():
    """The typed-in M and h equal those of sympy.physics.mechanics.LagrangesMethod (absolute angles
    from the downward vertical, y up)."""
    from sympy.physics import mechanics as me

    q1, q2 = me.dynamicsymbols("q1 q2")
    u1, u2 = me.dynamicsymbols("q1 q2", 1)
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", (q1, N.z))
    B = N.orientnew("B", "Axis", (q2, N.z))
    A.set_ang_vel(N, u1 * N.z)
    B.set_ang_vel(N, u2 * N.z)
    O = me.Point("O")
    O.set_vel(N, 0)
    knee = O.locatenew("K", -l1 * A.y)
    c1, c2 = O.locatenew("C1", -d1 * A.y), knee.locatenew("C2", -d2 * B.y)
    knee.v2pt_theory(O, N, A)
    c1.v2pt_theory(O, N, A)
    c2.v2pt_theory(knee, N, B)
    I1, I2 = me.inertia(A, 0, 0, J1), me.inertia(B, 0, 0, J2)
    link1, link2 = me.RigidBody("L1", c1, A, m1, (I1, c1)), me.RigidBody("L2", c2, B, m2, (I2, c2))
    link1.potential_energy = m1 * g * c1.pos_from(O).dot(N.y)
    link2.potential_energy = m2 * g * c2.pos_from(O).dot(N.y)
    L = me.Lagrangian(N, link1, link2)
    lm = me.LagrangesMethod(L, [q1, q2])
    lm.form_lagranges_equations()
    plain = {q1: t1, q2: t2, u1: w1, u2: w2}
    mass = lm.mass_matrix.subs(plain)
    forcing = lm.forcing.subs({**{sp.diff(q1): w1, sp.diff(q2): w2}, **plain})
    assert sp.simplify(mass - M_REF) == sp.zeros(2, 2)
    assert sp.simplify(forcing + H_REF) == sp.zeros(2, 1)


def _step(z, r):
    """U(z) = (1 + tanh(r z)) / 2 (eq 9)."""
    return (1 + math.tanh(r * z)) / 2


def _states(rng, n):
    """Random states; a third within 1e-9 rad of contact (either side), a sixth well inside."""
    x = np.column_stack([rng.uniform(-3, 3, n), np.zeros(n), rng.uniform(-20, 20, n), rng.uniform(-20, 20, n)])
    x[:, 1] = x[:, 0] + rng.uniform(-0.5, 0.5, n)
    near = rng.random(n) < 1 / 3
    x[near, 1] = x[near, 0] + rng.uniform(-1e-9, 1e-9, near.sum())
    inside = ~near & (rng.random(n) < 1 / 4)
    x[inside, 1] = x[inside, 0] + rng.uniform(0, 1e-6, inside.sum())
    return x


def _sample(name, rng):
    """A value of a free parameter in a range the scenes are used with."""
    ranges = {"m1": (0.05, 0.5), "m2": (0.05, 0.5), "l1": (0.05, 0.5), "l2": (0.05, 0.5), "g": (0.0, 20.0),
              "c": (0.0, 2e3)}
    if name in ranges:
        return rng.uniform(*ranges[name])
    if name == "k":
        return 10 ** rng.uniform(1, 12)
    if name == "r":
        return 10 ** rng.uniform(3, 10)
    raise KeyError(name)


def _values(module, rng):
    """Every parameter by name: the baked ones from the module, the free ones sampled."""
    values = dict(module.BAKED)
    for name in module.PARAMETERS:
        if name not in ("d1", "d2", "J1", "J2"):
            values[name] = _sample(name, rng)
    for i in ("1", "2"):  # com within the link, inertia up to twice the uniform rod's
        if f"d{i}" in module.PARAMETERS:
            values[f"d{i}"] = rng.uniform(0, values[f"l{i}"])
        if f"J{i}" in module.PARAMETERS:
            values[f"J{i}"] = rng.uniform(0, values[f"m{i}"] * values[f"l{i}"] ** 2 / 6)
    p = np.array([values[n] for n in module.PARAMETERS])
    return values, p


#: the two-link scenes: the references here are the paper's equations (chains: tests/codegen/test_chain_codegen.py)
CASADI_SCENES = [n for n in scene.shipped() if scene.Target.CASADI in scene.load(n).targets and scene.load(n).legacy]


@pytest.fixture(scope="module", params=CASADI_SCENES)
def generated(request):
    sc = scene.load(request.param)
    module = load_casadi_module(GENERATED / sc.name / f"{sc.ident}_casadi.py")
    return sc, module, module.build()


def _call(module, functions, name, **given):
    """Call a Function with the arguments its SIGNATURES entry lists, by name."""
    args = [given[a["name"]] for a in module.SIGNATURES[name]["args"]]
    return np.array(functions[name](*args), dtype=float).ravel()


def test_signatures_describe_the_functions(generated):
    """SIGNATURES lists every Function with its arguments' names and sizes in call order; entries
    and units have one item per element."""
    sc, module, functions = generated
    assert set(module.SIGNATURES) == set(functions)
    for name, sig in module.SIGNATURES.items():
        f = functions[name]
        assert [a["name"] for a in sig["args"]] == list(f.name_in()), name
        assert [a["size"] for a in sig["args"]] == [f.numel_in(i) for i in range(f.n_in())], name
        (out,) = sig["outputs"]
        assert [out["name"]] == list(f.name_out()) and out["size"] == f.numel_out(0), name
        for item in (*sig["args"], out):
            assert len(item["entries"]) == len(item["units"]) == item["size"], (name, item["name"])
    assert module.NQ == 2 and module.NX == 4
    assert module.OUTPUTS == tuple(o.value for o in sc.outputs)
    if sc.contact.stopper:
        (knee,) = module.CONTACTS
        assert knee["name"] == "knee" and knee["blocks"] == module.CONTACT_BLOCKS
        assert set(knee["functions"].values()) <= set(functions)
    else:
        assert module.CONTACTS == () and not any(n.startswith("knee_") for n in functions)


def test_contact_functions_match_the_paper(generated):
    sc, module, functions = generated
    rng = np.random.default_rng(13)
    has_u = "u" in [a["name"] for a in module.SIGNATURES["forcing"]["args"]]
    worst = {}

    def check(label, got, want, scale, tol):
        err = float(np.max(np.abs(got - want) / scale))
        worst[label] = max(worst.get(label, 0.0), err)
        assert err <= tol, (label, err, repr(x), values)

    for x in _states(rng, N_STATES):
        values, p = _values(module, rng)
        u = rng.uniform(-0.5, 0.5, len(module.INPUTS))
        xdot = rng.uniform(-1e3, 1e3, 4)
        given = {"x": x, "p": p, "u": u, "xdot": xdot}
        geo = [values[s.name] for s in GEO]
        M_want = np.array(M_NUM(*x, *geo), dtype=float)
        h_want = np.array(H_NUM(*x, *geo), dtype=float).ravel()
        u_force = np.zeros(2)
        if has_u:
            hip = u[list(module.INPUTS).index("hip")] if "hip" in module.INPUTS else 0.0
            knee_u = u[list(module.INPUTS).index("knee")] if "knee" in module.INPUTS else 0.0
            u_force = np.array([hip - knee_u, knee_u])
        M_got = _call(module, functions, "mass_matrix", **given).reshape(2, 2)
        check("mass_matrix", M_got, M_want, np.max(np.abs(M_want)), 8 * EPS)
        f_got = _call(module, functions, "forcing", **given)
        h_scale = np.array([np.sum(np.abs(terms(*x, *geo))) for terms in H_TERMS]) + np.abs(u_force) + 1e-300
        check("forcing", f_got, u_force - h_want, h_scale, 16 * EPS)

        # M a = forcing + sum over contacts of Q_c reproduces the ODE
        a = _call(module, functions, "ode", **given)[2:]
        q_contact = np.zeros(2)
        for ct in module.CONTACTS:
            fn = ct["functions"]
            torque = _call(module, functions, fn["torque"], **given)[0]
            q_contact -= torque * _call(module, functions, fn["direction"], **given)
        residual = M_got @ a - f_got - q_contact
        scale = np.abs(M_got) @ np.abs(a) + np.abs(f_got) + np.abs(q_contact) + 1e-300
        check("M a = f + Q_c", residual, 0.0, scale, 64 * EPS)

        if not module.CONTACTS:
            continue
        k, c, r = values["k"], values["c"], values["r"]
        delta = x[1] - x[0] - values["phi_s"]
        rate = x[3] - x[2]
        T = k * delta + c * rate
        switched = _step(delta, r) * T * (_step(T, r) if module.CONTACT_BLOCKS["adhesion_cut"] else 1.0)
        T_scale = abs(k * delta) + abs(c * rate) + 1e-300
        fn = module.CONTACTS[0]["functions"]
        check("gap", _call(module, functions, fn["gap"], **given), np.array([delta, rate]),
              np.array([abs(x[1]) + abs(x[0]) + abs(values["phi_s"]), abs(x[3]) + abs(x[2])]) + 1e-300, 2 * EPS)
        rate_want = k * (xdot[1] - xdot[0]) + c * (xdot[3] - xdot[2])  # d/dt of eq 12 along xdot
        force = _call(module, functions, fn["force"], **given)
        check("force T", force[0], T, T_scale, 8 * EPS)
        check("force dT/dt", force[1], rate_want,
              abs(k * (xdot[1] - xdot[0])) + abs(c * (xdot[3] - xdot[2])) + 1e-300, 8 * EPS)
        check("torque", _call(module, functions, fn["torque"], **given)[0], switched, T_scale, 16 * EPS)
        check("elastic energy", _call(module, functions, fn["elastic_energy"], **given)[0],
              _step(delta, r) * k * delta**2 / 2, k * delta**2 / 2 + 1e-300, 8 * EPS)
        assert list(_call(module, functions, fn["direction"], **given)) == [-1.0, 1.0]
    print(sc.name, {k: f"{v:.2g}" for k, v in worst.items()})


def test_a_wrong_law_would_fail(generated):
    """The comparison can fail: a swapped delta / delta_rate in T differs far beyond the tolerance."""
    sc, module, functions = generated
    if not module.CONTACTS:
        pytest.skip("no contact")
    rng = np.random.default_rng(5)
    values, p = _values(module, rng)
    x = np.array([0.3, 0.3 + 1e-3, 1.0, -2.0])
    k, c = values["k"], values["c"]
    got = _call(module, functions, module.CONTACTS[0]["functions"]["force"], x=x, p=p, xdot=np.zeros(4),
                u=np.zeros(len(module.INPUTS)))[0]
    wrong = k * (x[3] - x[2]) + c * (x[1] - x[0])
    assert abs(got - wrong) > 1e3 * 8 * EPS * (abs(k * 1e-3) + abs(c * 3.0))
