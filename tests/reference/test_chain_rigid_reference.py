"""The rigid chain reference (``tests/reference/chain_rigid.py``) validated on its own, then against the project
where the project already has an answer:

1. T + V conserved in free flight (the stoppers removed) and through elastic impacts (every chi = 1), leg3 and
   arm4;
2. its M(q) and free acceleration against the emitted ``mass_matrix`` and ``forcing``, and its velocity terms
   against the Christoffel symbols of its own M(q) by finite differences;
3. the paper's two-link scene against the project's rigid mode (one stopper): impact times, samples, and the
   sticking switches at a low chi; and leg3 and arm4 against its rigid mode for several stoppers;
4. the enumerated LCP against non-negative least squares;
plus the simultaneous-impact law on a constructed double impact, the locked phases, and leg3 against the
project's compliant mode (several stoppers, k = 1e12).

Measured numbers are quoted beside each bound.
"""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import nnls

from tests.reference import chain_rigid as cr


def _rng(*key) -> np.random.Generator:
    """A generator per test and case, so that each draws the same numbers however the tests are selected."""
    return np.random.default_rng([20240611, *(sum(map(ord, str(k))) for k in key)])


def _chain(scene, chi=None, stoppers=True) -> cr.Chain:
    sc = cr.read_scene(scene)
    if not stoppers:
        sc = dataclasses.replace(sc, stoppers=())
    return cr.Chain(sc, chi)


def _energy_error(res: cr.Result) -> float:
    """max |E - E(0)| relative to the energy's scale (|E(0)| or the largest kinetic energy met)."""
    kinetic = max(res.chain.kinetic(x) for x in res.x)
    scale = max(abs(res.energy[0]), kinetic)
    return float(np.max(np.abs(res.energy - res.energy[0])) / scale)


# --- the scene reader ------------------------------------------------------------------------------------------


def test_the_flail_is_combined_by_the_parallel_axis_theorem():
    # docs/chains.rst "What the parts give": m 0.7 kg, com 0.3 m, inertia about it 0.0064167 kg m^2
    flail = cr.read_scene("arm4").links[3]
    assert flail.mass == pytest.approx(0.7, rel=1e-15)
    assert flail.com == pytest.approx(0.3, rel=1e-15)
    assert flail.inertia == pytest.approx(0.2 * 0.35**2 / 12 + 0.2 * 0.125**2 + 0.5 * 0.05**2, rel=1e-15)


def test_the_gaps_follow_the_documented_sides():
    c = _chain("leg3")
    # thigh 0.3, shank 0.5 (knee angle 0.2 > 0: 0.2 rad into the upper stop at 0), foot 0.5 + 1.0
    x = np.array([0.3, 0.5, 1.5, 0.0, 0.0, 0.0])
    want = {"hip_flexion": 0.3 - 2.0944, "knee": 0.2, "ankle_dorsi": 1.0 - 1.9199, "ankle_plantar": 0.6981 - 1.0}
    assert dict(zip(c.names, c.gaps(x))) == pytest.approx(want, abs=1e-15)
    # the two-link format: the knee, upper, on theta2 - theta1
    p = _chain("paper")
    assert p.names == ("knee",) and p.E[:, 0].tolist() == [-1.0, 1.0] and p.chi.tolist() == [0.8]


# --- 1. energy -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("scene", ["leg3", "arm4"])
def test_free_flight_keeps_the_energy(scene):
    # 10 s of the chain without stoppers, started swinging hard (chaotic); measured 8e-12 (leg3), 2e-12 (arm4)
    chain = _chain(scene, stoppers=False)
    n = chain.n
    rng = _rng("free", scene)
    x0 = np.concatenate([rng.uniform(-2, 2, n), rng.uniform(-6, 6, n)])
    res = cr.Simulator(chain).run(x0, 10.0, np.linspace(0, 10, 2001))
    assert not res.impacts and res.events == 0
    assert _energy_error(res) < 1e-9


@pytest.mark.parametrize("scene, x0", [
    ("leg3", None),
    ("arm4", None),
    ("arm4", [-1.5, -1.5, -0.6, -1.2, 0.0, 0.0, 0.0, 0.0]),     # the wrist reaches its stop too
])
def test_elastic_impacts_keep_the_energy(scene, x0):
    # every chi = 1, 5 s; measured 5e-12 (leg3: 37 impacts on 3 stoppers), 4e-12 (arm4: 22 and 12 impacts)
    res = cr.simulate(scene, 5.0, x0=x0, chi=1.0)
    assert len(res.impacts) >= 10
    assert _energy_error(res) < 1e-9
    for im in res.impacts:
        assert im.v_after == pytest.approx(-im.v_before, rel=1e-12, abs=1e-12)
    if x0 is not None:
        assert {im.contact for im in res.impacts} == {"elbow", "wrist"}


# --- 2. the mechanics ------------------------------------------------------------------------------------------


def _project(scene):
    from selfimpact.runtime import Model

    m = Model.load(scene)
    p = list(m.parameters({}).vector)
    uargs = [[0.0] * len(m.inputs)] if m.inputs else []
    return m, p, uargs


@pytest.mark.parametrize("scene", ["leg3", "arm4", "paper"])
def test_mass_matrix_and_free_acceleration_match_the_emitted_ones(scene):
    # measured: M within 4e-16, a within 3e-15 of the scale
    m, p, uargs = _project(scene)
    chain = _chain(scene)
    assert m.nq == chain.n
    rng = _rng("mass", scene)
    for _ in range(50):
        x = np.concatenate([rng.uniform(-3, 3, chain.n), rng.uniform(-6, 6, chain.n)])
        mass = np.array(m.function("mass_matrix")(x, p)).reshape(chain.n, chain.n)
        mine = chain.mass_matrix(x[:chain.n])
        assert np.max(np.abs(mine - mass)) <= 1e-12 * np.max(np.abs(mass))
        forcing = np.array(m.function("forcing")(x, *uargs, p)).ravel()
        want = np.linalg.solve(mass, forcing)
        got = chain.free_acceleration(x)
        assert np.max(np.abs(got - want)) <= 1e-12 * max(np.max(np.abs(want)), 1.0)


@pytest.mark.parametrize("scene", ["leg3", "arm4"])
def test_the_velocity_terms_are_the_christoffel_symbols_of_m(scene):
    # f(q, v) - f(q, 0) = -sum_jk Gamma_ijk v_j v_k, f(q, 0) = -dV/dq, the derivatives by central differences
    # (step 1e-6: truncation and rounding ~1e-9 of the scale; measured 6e-10)
    chain = _chain(scene)
    n, h = chain.n, 1e-6
    rng = _rng("christoffel", scene)
    for _ in range(10):
        q, v = rng.uniform(-3, 3, n), rng.uniform(-6, 6, n)
        dM = np.array([(chain.mass_matrix(q + h * ek) - chain.mass_matrix(q - h * ek)) / (2 * h) for ek in np.eye(n)])
        # dM[k, i, j] = dM_ij / dq_k; Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2
        gamma = 0.5 * (dM.transpose(1, 2, 0) + dM.transpose(1, 0, 2) - dM)
        want = -np.einsum("ijk,j,k->i", gamma, v, v)
        got = chain.forces(q, v) - chain.forces(q, np.zeros(n))
        assert np.max(np.abs(got - want)) <= 1e-8 * np.max(np.abs(want))
        pot = [(chain.potential(np.r_[q + h * ek, v]) - chain.potential(np.r_[q - h * ek, v])) / (2 * h)
               for ek in np.eye(n)]
        assert chain.forces(q, np.zeros(n)) == pytest.approx(-np.array(pot), rel=1e-8, abs=1e-8)


# --- 3. the paper's scene against the project's rigid mode -----------------------------------------------------


def _pair(ref_impacts, impacts, v_min):
    """(reference, project) impacts paired by contact and nearest time, for the project's impacts closing faster
    than v_min [rad/s] (the last bounces of a cascade are below what either integrator resolves)."""
    out = []
    for b in impacts:
        if b.v_before > v_min:
            a = min((a for a in ref_impacts if a.contact == b.contact), key=lambda a: abs(a.t - b.t))
            out.append((a, b))
    return out


def _single_samples(t):
    """The samples not at an event (the project samples both sides of each event)."""
    _, index, counts = np.unique(t, return_index=True, return_counts=True)
    return np.sort(index[counts == 1])


def _rigid(chi, **options):
    from selfimpact.runtime import SolverOptions, simulate

    run = simulate("paper", {"chi": chi}, t_end=2.0, mode="rigid",
                   options=SolverOptions(**options) if options else None)
    ref = cr.simulate("paper", 2.0, chi={"knee": chi}, t_eval=run.trajectory.t)
    return run, ref


# the project at its defaults (rtol 1e-10) and at rtol 1e-12: the differences shrink with the project's tolerance
# (measured below), so they are the project's integration error
@pytest.mark.parametrize("options, dt_max, dx_max", [
    ({}, 1e-8, 1e-6),                            # measured 1.9e-9 s, 2.0e-7
    ({"rtol": 1e-12, "atol": 1e-12}, 5e-10, 5e-8),   # measured 8.4e-11 s, 9.1e-9
])
def test_the_paper_rigid_run_at_chi_08(options, dt_max, dx_max):
    run, ref = _rigid(0.8, **options)
    assert len(ref.impacts) == len(run.impacts) == 13
    for a, b in zip(ref.impacts, run.impacts):
        assert a.contact == b.contact == "knee"
        assert abs(a.t - b.t) < dt_max
        assert a.v_before == pytest.approx(b.v_before, rel=1e-6)
        assert a.impulse == pytest.approx(b.impulse, rel=1e-6)
        assert -a.v_after / a.v_before == pytest.approx(0.8, rel=1e-12)
    keep = _single_samples(run.trajectory.t)
    assert len(keep) >= 2000
    assert np.max(np.abs(ref.x[keep] - run.trajectory.x[keep])) < dx_max
    assert all(ph.mode == "free" for ph in ref.phases)


@pytest.mark.parametrize("options, dt_max, dv_max, dt_stick, dx_max", [
    # measured: bounces 6.6e-9 s, 3.6e-6 relative; stick starts 2.1e-6 s later; samples 3.2e-6
    ({}, 2e-8, 2e-5, 5e-6, 2e-5),
    # measured 1.1e-10 s, 4e-8; 2.9e-7 s; 4.7e-8
    ({"rtol": 1e-12, "atol": 1e-12}, 1e-9, 1e-6, 1e-6, 2e-7),
])
def test_the_paper_rigid_run_sticks_at_chi_03(options, dt_max, dv_max, dt_stick, dx_max):
    run, ref = _rigid(0.3, **options)
    # the bounces closing faster than 0.1 rad/s at the same times and speeds. Slower ones drift apart: the
    # project's event is located to its integration error in the gap (~1e-10 rad at rtol 1e-10), which is no
    # longer small against a bounce's excursion v^2 / (2 a) (4e-5 rad at 0.1 rad/s, 4e-7 at 0.01)
    pairs = _pair(ref.impacts, run.impacts, 0.1)
    assert len(pairs) >= 15
    for a, b in pairs:
        assert abs(a.t - b.t) < dt_max
        assert a.v_before == pytest.approx(b.v_before, rel=dv_max)
    # the cascades end in sticking (one per swing) where the project's phases switch to "stick", and the
    # knee separates at the same times (measured 1e-9 s: the held motion is one body in both)
    sticks = [(p.t0, p.t1) for p in run.phases if p.mode == "stick"]
    locked = [(p.t0, p.t1) for p in ref.phases if p.mode == "locked"]
    assert len(sticks) == len(locked) == 3
    for (s0, s1), (l0, l1) in zip(sticks, locked):
        assert abs(s0 - l0) < dt_stick
        assert abs(s1 - l1) < 1e-8
    assert ref.phases[-1].mode == "locked" and ref.phases[-1].locked == ("knee",)
    assert run.phases[-1].mode == "stick"
    keep = _single_samples(run.trajectory.t)
    assert np.max(np.abs(ref.x[keep] - run.trajectory.x[keep])) < dx_max


# --- 3b. the chains against the project's rigid mode with several stoppers (runtime/mechanics.py) -------------


ARM_RAISED = [-1.5, -1.5, -0.6, -1.2, 0.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("scene, settings, x0, t_end", [
    ("leg3", {}, None, 3.0),                       # knee and plantarflexion bounces, four plantar sticking phases
    ("arm4", {"wrist.chi": 0.3}, ARM_RAISED, 2.0),  # elbow and wrist bounces
], ids=["leg3", "arm4"])
@pytest.mark.parametrize("options, bounds", [
    # measured: leg3 2.3e-8 s, 1.4e-6, 9.4e-6, stick starts 8.8e-6 s, ends 6e-9 s; arm4 9.2e-8 s, 1.2e-5, 8.6e-6
    ({}, (3e-7, 5e-5, 5e-5, 3e-5, 1e-7)),
    # measured: leg3 8.2e-10 s, 5.3e-8, 3.2e-7, 1.2e-6 s, 9e-11 s; arm4 2.8e-9 s, 3.3e-7, 2.6e-7
    ({"rtol": 1e-12, "atol": 1e-12}, (1e-8, 2e-6, 2e-6, 5e-6, 1e-9)),
], ids=["defaults", "rtol1e-12"])
def test_the_chain_rigid_runs(scene, settings, x0, t_end, options, bounds):
    from selfimpact.runtime import SolverOptions, simulate

    dt_max, dv_max, dx_max, dt_stick, dt_release = bounds
    run = simulate(scene, settings, t_end=t_end, x0=x0, mode="rigid",
                   options=SolverOptions(**options) if options else None)
    ref = cr.simulate(scene, t_end, x0=x0, chi={k.split(".")[0]: v for k, v in settings.items()},
                      t_eval=run.trajectory.t)
    pairs = _pair(ref.impacts, run.impacts, 0.1)
    assert len(pairs) >= 10 and len({b.contact for _, b in pairs}) == 2
    for a, b in pairs:
        assert abs(a.t - b.t) < dt_max
        assert a.v_before == pytest.approx(b.v_before, rel=dv_max)
    keep = _single_samples(run.trajectory.t)
    assert np.max(np.abs(ref.x[keep] - run.trajectory.x[keep])) < dx_max
    # the sticking phases longer than 1 ms: the same contacts held, from about the same time (the end of a
    # cascade), released at the same time
    sticks = [p for p in run.phases if p.mode == "stick" and p.t1 - p.t0 > 1e-3]
    locked = [p for p in ref.phases if p.mode == "locked" and p.t1 - p.t0 > 1e-3]
    assert [p.locked for p in sticks] == [p.locked for p in locked]
    for a, b in zip(sticks, locked):
        assert abs(a.t0 - b.t0) < dt_stick
        assert abs(a.t1 - b.t1) < dt_release or a.t1 == b.t1 == t_end


# --- 4. the LCP ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_the_enumerated_lcp_is_the_qp_solution(n):
    # for W symmetric positive definite the LCP is min z^T W z / 2 + q^T z over z >= 0, i.e. with W = L L^T
    # the non-negative least squares min |L^T z + L^-1 q|; measured agreement 7e-15
    rng = _rng("lcp", n)
    for _ in range(200):
        a = rng.normal(size=(n, n))
        W = a @ a.T + 0.05 * np.eye(n)
        q = rng.normal(size=n)
        z, w = cr.solve_lcp(W, q)
        L = np.linalg.cholesky(W)
        z_qp, _ = nnls(L.T, -np.linalg.solve(L, q))
        assert np.max(np.abs(z - z_qp)) <= 1e-10 * max(1.0, np.max(np.abs(z_qp)))
        assert np.all(z >= 0) and np.all(w >= -1e-12) and abs(z @ w) <= 1e-12
        np.testing.assert_allclose(w, W @ z + q, atol=1e-15)


def test_the_lcp_of_an_opening_system_is_zero():
    z, w = cr.solve_lcp(np.array([[2.0, 0.5], [0.5, 1.0]]), np.array([1.0, 3.0]))
    assert z.tolist() == [0.0, 0.0] and w.tolist() == [1.0, 3.0]


# --- the simultaneous impact and the locked phases -------------------------------------------------------------


def _double_impact_state(chain):
    """leg3 with the knee and the plantarflexion stop both touching (gap 0), both closing."""
    q = np.array([0.4, 0.4, 0.4 + 0.6981])
    v = np.array([1.0, 3.0, 0.5])          # knee rate 2 rad/s closing, ankle angle rate -2.5: plantar closing
    x = np.concatenate([q, v])
    assert chain.gaps(x)[[1, 3]] == pytest.approx([0.0, 0.0], abs=1e-15)
    return x


@pytest.mark.parametrize("chi, pushed", [
    ({"knee": 0.8, "ankle_plantar": 0.6}, 1),      # the knee's impulse alone opens the ankle too
    (1.0, 2),
    ({"knee": 0.2, "ankle_plantar": 0.9}, 2),
])
def test_a_simultaneous_impact_follows_newton_per_contact(chi, pushed):
    chain = _chain("leg3", chi)
    sim = cr.Simulator(chain)
    x = _double_impact_state(chain)
    xp, locked = sim.impact(0.0, x, ())
    assert locked == ()
    names = [im.contact for im in sim.impacts]
    assert names == ["knee", "ankle_plantar"]
    active = [chain.names.index(s) for s in names]
    P = np.array([im.impulse for im in sim.impacts])
    v_minus = chain.gap_rates(x)[active]
    v_plus = chain.gap_rates(xp)[active]
    # the impulses act along E: qdot+ = qdot- - M^-1 E P; the positions do not jump
    q = x[:3]
    dv = -np.linalg.solve(chain.mass_matrix(q), chain.E[:, active] @ P)
    np.testing.assert_allclose(xp[3:] - x[3:], dv, rtol=1e-13, atol=1e-14)
    np.testing.assert_array_equal(xp[:3], q)
    # complementarity: P >= 0, opening at least chi v-, exactly chi v- where P > 0
    c = chain.chi[active]
    w = -v_plus - c * v_minus
    assert np.all(P >= 0) and np.all(w >= -1e-12) and abs(P @ w) < 1e-14
    assert np.count_nonzero(P > 0) == pushed
    # the energy lost: sum P_i (1 - chi_i) v-_i / 2 (zero at chi = 1)
    lost = chain.energy(x) - chain.energy(xp)
    assert lost == pytest.approx(0.5 * np.sum(P * (1 - c) * v_minus), rel=1e-10, abs=1e-13)


def test_an_impact_while_locked_takes_the_locked_contact_in():
    # the knee held (gap 0, rate 0) when the plantarflexion stop is hit: both in the LCP, the knee's v- = 0
    chain = _chain("leg3")
    sim = cr.Simulator(chain)
    x = _double_impact_state(chain)
    x[3:] = [1.0, 1.0, -1.5]                   # knee rate 0, plantar closing at 2.5 rad/s
    knee, plantar = chain.names.index("knee"), chain.names.index("ankle_plantar")
    xp, locked = sim.impact(0.0, x, (knee,))
    active = [knee, plantar]
    e = chain.E[:, active]
    W = e.T @ np.linalg.solve(chain.mass_matrix(x[:3]), e)
    P = np.linalg.solve(W, e.T @ (x[3:] - xp[3:]))    # qdot- - qdot+ = M^-1 E P, read back
    v_minus, v_plus = chain.gap_rates(x)[active], chain.gap_rates(xp)[active]
    w = -v_plus - chain.chi[active] * np.maximum(v_minus, 0)
    assert np.all(P >= -1e-15) and np.all(w >= -1e-12) and abs(P @ w) < 1e-14
    assert v_plus[1] == pytest.approx(-0.6 * 2.5, rel=1e-12) and P[1] > 0
    # here W_12 > 0: the ankle's impulse alone opens the knee (at -W_12 P_2), so the knee takes none and is let go
    assert W[0, 1] > 0 and P[0] == pytest.approx(0, abs=1e-15)
    assert v_plus[0] == pytest.approx(-W[0, 1] * P[1], rel=1e-12)
    assert locked == () and [im.contact for im in sim.impacts] == ["ankle_plantar"]


def test_the_locked_phases_hold_their_contacts_and_release_at_zero_load():
    # leg3 at its scene's restitutions: the foot's plantarflexion cascades end locked, and the locked phases
    # end with the multiplier at zero; measured gap drift 4e-15 rad, rate 4e-15 rad/s
    chain = _chain("leg3")
    t = np.linspace(0, 3, 3001)
    res = cr.Simulator(chain).run(chain.scene.x0, 3.0, t)
    locked = [ph for ph in res.phases if ph.mode == "locked"]
    assert len(locked) >= 3
    for ph in locked:
        inside = (t > ph.t0) & (t < ph.t1)
        idx = [chain.names.index(s) for s in ph.locked]
        for x in res.x[inside]:
            assert np.all(np.abs(chain.gaps(x)[idx]) < 1e-10)
            assert np.all(np.abs(chain.gap_rates(x)[idx]) < 1e-9)
            assert np.all(chain.locked_acceleration(x, idx)[1] > 0)
    # the energy never rises (locked phases and impacts at chi < 1 only lose it); measured steps up to 1e-11 J
    assert np.all(np.diff(res.energy) < 1e-10)


# --- leg3 against the project's compliant mode (several stoppers, k = 1e12) ------------------------------------


def test_leg3_impacts_agree_with_the_compliant_mode():
    # k = 1e12 against k -> infinity: the impacts closing faster than 0.1 rad/s within 2e-5 s and 3e-4 relative in
    # closing speed (measured 5.3e-6 s, 6.3e-5: the compliant contacts last ~1e-5 s and shift the later ones)
    from selfimpact.runtime import simulate

    run = simulate("leg3", {"knee.chi": 0.7}, t_end=1.4)
    ref = cr.simulate("leg3", 1.4, chi={"knee": 0.7}, t_eval=run.t)
    pairs = _pair(ref.impacts, run.impacts, 0.1)
    assert len(pairs) >= 14 and {b.contact for _, b in pairs} == {"knee", "ankle_plantar"}
    for a, b in pairs:
        assert abs(a.t - b.t) < 2e-5
        assert a.v_before == pytest.approx(b.v_before, rel=3e-4)
