"""The active-set rigid model (``runtime.mechanics``): the LCP solvers against each other, Newton's law over
simultaneous impacts, locked contacts, and the rigid mode with several stoppers (leg3, arm4)."""

import numpy as np
import pytest

from selfimpact.runtime import Model, simulate
from selfimpact.runtime.mechanics import ENUMERATION_MAX, lcp_enumerate, lcp_lemke, solve_lcp
from selfimpact.runtime.plant import Plant

# leg3 exactly at its knee limit (theta2 = theta1) and its plantarflexion limit (theta3 - theta2 = 0.6981), both
# closing (knee rate omega2 - omega1 = 1, plantar rate -(omega3 - omega2) = 2 rad/s): both take impulses
BOTH_LIMITS = np.array([-0.3, -0.3, -0.3 + 0.6981, 0.0, 1.0, -1.0])


@pytest.fixture(scope="module")
def leg3():
    return Model.load("leg3")


def _complementary(W, q, z, tol):
    w = W @ z + q
    return np.all(z >= 0) and np.all(w >= -tol) and abs(float(z @ w)) <= tol


def test_enumeration_and_lemke_agree_on_random_problems():
    """Random SPD W (a P-matrix: the LCP has one solution) of sizes 1..7 with q of either sign: both solvers
    satisfy the conditions to 1e-10 (the entries are O(1): round-off ~1e-15) and agree to 1e-9."""
    rng = np.random.default_rng(25)
    for n in range(1, 8):
        for _ in range(40):
            A = rng.normal(size=(n, n))
            W = A @ A.T + 0.1 * np.eye(n)
            q = rng.normal(size=n)
            z1, z2 = lcp_enumerate(W, q), lcp_lemke(W, q)
            assert _complementary(W, q, z1, 1e-10) and _complementary(W, q, z2, 1e-10)
            assert np.allclose(z1, z2, rtol=1e-9, atol=1e-12)
    # the dispatch: enumeration up to ENUMERATION_MAX unknowns (documented), Lemke above
    W, q = np.eye(ENUMERATION_MAX + 1), -np.ones(ENUMERATION_MAX + 1)
    assert np.allclose(solve_lcp(W, q), 1.0)


def test_a_tiny_closing_speed_still_gets_its_impulse():
    """No absolute slack: a closing speed of 2e-11 rad/s is an impact like any other (an absolute 1e-12 slack
    once let it through unresolved, leaving the contact closing after the 'impact')."""
    W, q = np.array([[20.0]]), np.array([-2.8e-11])
    for solve in (lcp_enumerate, lcp_lemke):
        assert solve(W, q)[0] == pytest.approx(1.4e-12, rel=1e-12)


def test_simultaneous_impact_follows_newton_per_contact(leg3):
    """At both limits, both closing: each contact that takes an impulse leaves at exactly chi times its closing
    speed (1e-12 relative), H about the hip is unchanged (internal impulses; 1e-13 of its scale), the kinetic energy
    lost equals sum P_i (v-_i + v+_i) / 2 (1e-12) and vanishes at chi = 1 (1e-12 of T)."""
    mech = Plant(leg3, leg3.parameters()).mechanics
    names = mech.names
    both = [names.index("knee"), names.index("ankle_plantar")]
    x = BOTH_LIMITS
    _, v_before = mech.at(x)[:2]
    for chi in (0.0, 0.3, 0.8, 1.0):
        chis = np.full(len(names), chi)
        xp, P = mech.impact(x, both, chis)
        v_after = mech.at(xp)[1]
        assert np.all(P[both] > 0) and np.all(np.delete(P, both) == 0)
        assert np.allclose(v_after[both], -chi * v_before[both], rtol=1e-12, atol=1e-14)
        assert mech.momentum(xp) == pytest.approx(mech.momentum(x), abs=1e-13 * (1 + abs(mech.momentum(x))))
        lost = mech.energy(x) - mech.energy(xp)
        assert lost == pytest.approx(float(P @ (v_before + v_after)) / 2, rel=1e-10, abs=1e-13)
        if chi == 1.0:
            assert abs(lost) < 1e-12 * abs(mech.energy(x))


def test_a_contact_opened_by_the_others_takes_no_impulse(leg3):
    """Complementarity: at both limits with the plantar stop closing slowly, the knee's impulse opens it faster
    than chi times its closing speed, so it takes none and records no impact (it would read chi_eff > 1)."""
    x0 = np.array([-0.3, -0.3, -0.3 + 0.6981, 0.0, 1.0, 0.0])
    run = simulate(leg3, t_end=0.01, x0=x0, mode="rigid")
    first = [im for im in run.impacts if im.t < 1e-9]
    assert [im.contact for im in first] == ["knee"]
    mech = Plant(leg3, leg3.parameters()).mechanics
    _, P = mech.impact(x0, [mech.names.index("knee"), mech.names.index("ankle_plantar")], np.full(4, 0.6))
    assert P[mech.names.index("ankle_plantar")] == 0.0


def test_the_rigid_mode_resolves_both_limits_at_once(leg3):
    """The run starting at both limits: one event with an impact per contact at the same time, Newton's law on
    each (leg3's knee chi 0.8, plantar 0.6), and every later impact following its stopper's chi, but for the
    last of an accumulation, made plastic (chi 0) where its contact then locks (a 'stick' phase naming it)."""
    run = simulate(leg3, t_end=0.3, x0=BOTH_LIMITS, mode="rigid")
    first = [im for im in run.impacts if im.t < 1e-9]
    assert sorted(im.contact for im in first) == ["ankle_plantar", "knee"]
    chi = {"knee": 0.8, "ankle_plantar": 0.6, "ankle_dorsi": 0.6, "hip_flexion": 0.5}
    locks = {(p.t0, name) for p in run.phases if p.mode == "stick" for name in p.locked}
    for im in run.impacts:
        want = 0.0 if (im.t, im.contact) in locks else chi[im.contact]
        assert im.chi == pytest.approx(want, abs=1e-9)
        assert im.energy_lost >= 0
    assert any(im.chi == 0 for im in run.impacts)     # the plantar stop's chatter ends locked
    assert run.verdict.status == "pass"


def test_energy_is_conserved_at_chi_one_through_simultaneous_impacts(leg3):
    """Every stopper elastic, starting at both limits: 2 s with the simultaneous impact and ~15 more; T + V holds to
    5e-10 of |E| (measured 2.6e-10: CVODES at rtol 1e-10 between events, each event exact)."""
    names = [s["name"] for s in leg3.contact_specs]
    run = simulate(leg3, {f"{n}.chi": 1.0 for n in names}, t_end=2.0, x0=BOTH_LIMITS, mode="rigid")
    e = run.series["energy"]
    assert len(run.impacts) >= 10
    assert sum(im.t < 1e-9 for im in run.impacts) == 2
    assert np.max(np.abs(e - e[0])) < 5e-10 * abs(e[0])


def test_a_locked_set_holds_its_gaps_and_carries_its_torques(leg3):
    """With the knee and the plantar stop locked: the locked gaps do not accelerate (1e-12 rad/s^2), and the
    torques lambda solve M a = f - E_S lambda with the accelerations (checked in numpy from the emitted M, f)."""
    plant = Plant(leg3, leg3.parameters())
    mech = plant.mechanics
    S = tuple(sorted((mech.names.index("knee"), mech.names.index("ankle_plantar"))))
    locked = mech.locked(S)
    rng = np.random.default_rng(7)
    p = list(plant.params.vector)
    uargs = [np.zeros(len(leg3.inputs))] if leg3.inputs else []
    for _ in range(10):
        x = BOTH_LIMITS.copy()
        x[:3] += rng.uniform(-0.5, 0.5)          # the whole chain turned: both still on their limits
        x[3:] = rng.uniform(-2, 2)                # and moving as one
        a = np.array(locked.rhs(x)).ravel()[3:]
        lam = np.array(locked.multipliers(x)).ravel()
        E = np.column_stack([np.array(plant.contacts[i].direction(x)) for i in S])
        assert np.allclose(E.T @ a, 0.0, atol=1e-12)
        M = np.array(leg3.function("mass_matrix")(x, p)).reshape(3, 3)
        f = np.array(leg3.function("forcing")(x, *uargs, p)).ravel()
        assert np.allclose(M @ a, f - E @ lam, rtol=1e-12, atol=1e-12)


def test_idas_is_honoured_in_the_rigid_mode():
    """The caller's solver runs the rigid mode's phases (it was once replaced by CVODES while the metadata said
    IDAS): the run says so, and agrees with CVODES (impact times within 1e-7 s at rtol 1e-10)."""
    from selfimpact.runtime import SolverOptions

    a = simulate("paper", {"chi": 0.8}, t_end=1.0, mode="rigid")
    b = simulate("paper", {"chi": 0.8}, t_end=1.0, mode="rigid", options=SolverOptions(solver="idas"))
    assert a.simulator["solver"] == "cvodes" and b.simulator["solver"] == "idas"
    assert b.metadata()["simulator"] == {"simulator": "rigid", "solver": "idas", "contacts": 1}
    assert len(a.impacts) == len(b.impacts) > 3
    assert max(abs(x.t - y.t) for x, y in zip(a.impacts, b.impacts)) < 1e-7


def test_the_registry_refuses_what_no_simulator_honours():
    from selfimpact.runtime import SettingError, SolverOptions
    from selfimpact.runtime.simulators import REGISTRY, select

    assert set(REGISTRY) == {("compliant", "cvodes"), ("compliant", "idas"), ("sticking", "cvodes"),
                             ("sticking", "idas"), ("rigid", "cvodes"), ("rigid", "idas"), ("rigid", "cstep")}
    with pytest.raises(SettingError, match="the compliant mode runs with cvodes | idas"):
        select("compliant", "cstep")
    with pytest.raises(SettingError, match="solver option solver = 'cstep'"):
        simulate("paper", t_end=0.1, options=SolverOptions(solver="cstep", step=1e-3))


#: a start per leg3 stopper that closes it first (within 0.15 s), the others open
FIRST_HITS = {"hip_flexion": [1.9, 0.9, 0.9 + np.pi / 2, 6, 6, 6], "knee": [0, -0.4, -0.4 + np.pi / 2, 0, 4, 4],
              "ankle_dorsi": [0, -0.3, 1.4, 0, 0, 6], "ankle_plantar": [0, -0.3, 0.6, 0, 0, -3]}


@pytest.mark.parametrize("stopper", sorted(FIRST_HITS))
def test_the_compliant_runs_converge_to_the_rigid_one_per_stopper(leg3, stopper):
    """That stopper's k from 1e9 to 1e12 (the others at the scene's 1e12): the state at 0.15 s approaches the rigid
    mode's by about sqrt(10) per decade (the impact's duration ~ 1/sqrt(k); measured 3.16 .. 3.4), within 1.5e-4
    at 1e12 (measured 1.6e-5 .. 1.1e-4)."""
    x0 = FIRST_HITS[stopper]
    rigid = simulate(leg3, t_end=0.15, x0=x0, mode="rigid")
    assert rigid.impacts[0].contact == stopper
    err = [float(np.max(np.abs(simulate(leg3, {f"{stopper}.k": k}, t_end=0.15, x0=x0).trajectory.x[-1]
                               - rigid.trajectory.x[-1]))) for k in (1e9, 1e10, 1e11, 1e12)]
    assert all(soft > 2.5 * stiff for soft, stiff in zip(err, err[1:])), err
    assert err[-1] < 1.5e-4


def test_a_touching_contact_turned_round_takes_the_next_stage_and_nothing_is_gained(leg3):
    """The hip closing at 3.7 rad/s while the knee touches and opens at 8 rad/s: the hip's impulse turns the knee
    round to closing. Held at zero rate in one LCP (the opening knee taking an impulse), the chain gained
    13.4 J at chi = 1 (27.70 -> 41.15 J, found by the independent reference's author); in stages the knee takes
    its own impact: at chi = 1 the energy holds to 1e-12 relative, below it every stage loses >= 0, and no
    touching contact is left closing."""
    mech = Plant(leg3, leg3.parameters()).mechanics
    hip, knee = mech.names.index("hip_flexion"), mech.names.index("knee")
    th = 2.0944
    x = np.array([th, th, th + np.pi / 2, 3.7, -4.3, -4.3])
    for chi in (1.0, 0.8, 0.5, 0.0):
        jump = mech.impact(x, [hip, knee], np.full(4, chi))
        lost = mech.energy(x) - mech.energy(jump.x)
        assert lost >= -1e-12 * abs(mech.energy(x)) and np.all(jump.lost >= -1e-12)
        assert lost == pytest.approx(float(np.sum(jump.lost)), abs=1e-10)
        if chi == 1.0:
            assert abs(lost) < 1e-12 * abs(mech.energy(x))
        rate = mech.at(jump.x)[1]
        assert rate[hip] <= 1e-12 and rate[knee] <= 1e-12
        assert jump.impulse[knee] > 0 and jump.closing[knee] > 0     # the knee's own impact, from closing


def test_the_sticking_mode_locks_a_chain_stopper_where_the_rigid_mode_does(leg3):
    """leg3 from its start, 3 s: the compliant run (k = 1e12, the sticking mode on) and the rigid mode lock the
    plantar stop in the same four phases, released at the same times (within 1e-3 s: measured 1e-5 s), and end
    within 2e-5 J of each other (measured 5.7e-6 J of 40 J: the compliant impacts' k = 1e12 residue)."""
    compliant = simulate(leg3, t_end=3.0)
    rigid = simulate(leg3, t_end=3.0, mode="rigid")
    assert compliant.verdict.status == rigid.verdict.status == "pass"
    a = [p for p in compliant.phases if p.mode.endswith("stick")]
    b = [p for p in rigid.phases if p.mode == "stick" and p.t1 - p.t0 > 1e-3]
    assert [p.locked for p in a] == [p.locked for p in b] == [("ankle_plantar",)] * 4
    for x, y in zip(a, b):
        assert abs(x.t1 - y.t1) < 1e-3
    assert abs(compliant.series["energy"][-1] - rigid.series["energy"][-1]) < 2e-5
    # three cascades end in the compliant model's own sticking switch; the one at 2.555 s, with more bounces left
    # below the handover speed, is handed to the rigid mode before them (pinned, measured)
    assert [(s.kind, s.contact) for s in compliant.switches] == [("stick", "ankle_plantar")] * 2 + [
        ("handover", "ankle_plantar"), ("stick", "ankle_plantar")]


@pytest.mark.parametrize("rate", [9e-6, -9e-6])
def test_a_start_resting_on_a_stopper_is_locked_without_its_residual_rate(leg3, rate):
    """leg3 hanging on its plantar stop with a gap rate below resting_speed: locked at the start with that rate
    removed (it once kept it, and over 20 s the stop was 1.8e-4 rad inside, verdict pass). Over 5 s the plantar gap
    stays within 1e-13 rad of zero (measured 7e-15) and the end energy within 1e-9 of |E| of the run without the
    rate (measured 2e-10: the swings after the release, at rtol 1e-10)."""
    base = simulate(leg3, t_end=5.0, x0=[0.0, -0.3, -0.3 + 0.6981, 0.0, 0.0, 0.0], mode="rigid")
    run = simulate(leg3, t_end=5.0, x0=[0.0, -0.3, -0.3 + 0.6981, 0.0, 0.0, rate], mode="rigid")
    assert run.phases[0].mode == "stick" and run.phases[0].locked == ("ankle_plantar",)
    assert float(np.max(run.series["penetration"][:, 3])) < 1e-13
    assert abs(run.series["energy"][-1] - base.series["energy"][-1]) < 1e-9 * abs(base.series["energy"][-1])


def test_a_compliant_start_on_a_stopper_measures_its_first_impact(leg3):
    """A start 1e-15 rad inside the dorsiflexion stop (within the start's tolerance), closing at 2 rad/s: its impact
    starts at t = 0 and is measured (it was in no list: neither impacts nor unresolved, with 0.11 N m s of impulse).
    The start is moved onto the stop first, and says so: the impact then starts a few ulps after t = 0 (the gap
    left, ~1e-15 rad, over the closing speed, 2 rad/s)."""
    run = simulate(leg3, t_end=0.01, x0=[-0.6, -0.7, -0.7 + 1.9199 + 1e-15, 0.0, 0.0, 2.0])
    assert list(run.start_projected) == ["ankle_dorsi"] and 0 < run.start_projected["ankle_dorsi"] < 2e-15
    assert [im.contact for im in run.impacts] == ["ankle_dorsi"]
    assert 0 <= run.impacts[0].t < 1e-14 and run.impacts[0].chi == pytest.approx(0.6, abs=0.01)


def test_coupled_compliant_impacts_are_judged_together(leg3):
    """Knee and dorsiflexion stops closing together, every chi 1, compliant: coupled through M, the knee leaves
    faster than it came (chi_eff 1.49) while the ankle takes less (0.83); energy is conserved to 1e-7 J, and the run
    passes (judged one stopper at a time, it failed as 'unphysical'). The rigid mode's LCP gives 1 and 1: the two
    models differ on a simultaneous impact (the compliant contacts overlap for a microsecond, not an instant)."""
    names = [s["name"] for s in leg3.contact_specs]
    x0 = [-0.6, -0.6, -0.6 + 1.9199, 0.0, 1.0, 3.0]
    run = simulate(leg3, {f"{n}.chi": 1.0 for n in names}, t_end=0.05, x0=x0)
    chis = {im.contact: im.chi for im in run.impacts}
    assert chis["knee"] > 1.2 and chis["ankle_dorsi"] < 0.9
    assert abs(sum(im.energy_lost for im in run.impacts)) < 1e-7
    assert run.verdict.status == "pass"
    rigid = simulate(leg3, {f"{n}.chi": 1.0 for n in names}, t_end=0.05, x0=x0, mode="rigid")
    assert [round(im.chi, 12) for im in rigid.impacts] == [1.0, 1.0]


def test_a_non_finite_lcp_is_refused():
    for W, q in ((np.eye(1), np.array([np.nan])), (np.eye(3), np.array([np.inf, -1.0, -1.0])),
                 (np.array([[np.nan, 0.0], [0.0, 1.0]]), np.array([-1.0, -1.0]))):
        with pytest.raises(ValueError, match="non-finite"):
            solve_lcp(W, q)


def test_the_locked_law_holds_a_curved_gap():
    """``locked_acceleration`` with its curvature term on a gap nonlinear in q (every shipped gap is linear, so the
    runs never exercise it): g(q) = sin(q1) + q2^2 - q1 q3 on 3 coordinates with an SPD M(q) and a forcing f(q, v);
    the locked accelerations keep g'' = e^T a + (de^T/dt) v at 0 and solve M a = f - e lambda (1e-12)."""
    import casadi as ca

    from selfimpact.runtime.mechanics import lock_impulse, locked_acceleration

    q, v = ca.SX.sym("q", 3), ca.SX.sym("v", 3)
    g = ca.sin(q[0]) + q[1] ** 2 - q[0] * q[2]
    e = ca.gradient(g, q)
    A = ca.vertcat(ca.horzcat(2 + ca.cos(q[1]), 0.3, 0.1), ca.horzcat(0.3, 1.5, 0.2 * q[0]),
                   ca.horzcat(0.1, 0.2 * q[0], 1))
    M = A @ A.T
    f = ca.vertcat(-ca.sin(q[0]) + v[1] ** 2, q[2] * v[0], -0.5 * v[2])
    a_free, minv_e = ca.solve(M, f), ca.solve(M, e)
    rate = ca.dot(e, v)
    bias = ca.dot(ca.jacobian(rate, q).T, v)
    a, lam = locked_acceleration(a_free, [e], [minv_e], [bias])
    check = ca.Function("check", [q, v], [ca.dot(e, a) + bias, M @ a - f + e * lam,
                                          rate - lock_impulse([e], [minv_e], [rate]) * ca.dot(e, minv_e)])
    rng = np.random.default_rng(3)
    for _ in range(20):
        gdd, res, after = (np.array(o).ravel() for o in check(rng.normal(size=3), rng.normal(size=3)))
        assert np.allclose(gdd, 0, atol=1e-12) and np.allclose(res, 0, atol=1e-12) and np.allclose(after, 0, atol=1e-12)


def test_lemke_answers_above_the_enumeration_limit(monkeypatch):
    """solve_lcp hands a problem of ENUMERATION_MAX + 1 unknowns to Lemke (and one of ENUMERATION_MAX to the
    enumeration), and both answers satisfy the LCP."""
    from selfimpact.runtime import mechanics

    called = []
    for name in ("lcp_lemke", "lcp_enumerate"):
        real = getattr(mechanics, name)
        monkeypatch.setattr(mechanics, name, lambda W, q, _real=real, _name=name: called.append(_name) or _real(W, q))
    rng = np.random.default_rng(11)
    for n, solver in ((ENUMERATION_MAX + 1, "lcp_lemke"), (ENUMERATION_MAX, "lcp_enumerate")):
        A = rng.normal(size=(n, n))
        W, q = A @ A.T + 0.1 * np.eye(n), rng.normal(size=n)
        called.clear()
        z = mechanics.solve_lcp(W, q)
        assert called == [solver] and _complementary(W, q, z, 1e-10)
