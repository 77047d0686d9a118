"""The swing problem in the default suite (control/ocp.py): its arguments refused by name before anything is
built, every node's rates and every interval's torque bounded in the NLP as built, one tuned solve with its
constraints holding, the open-loop check on the scene's own contact and on a stiff one, and one short
identification.

About 6 s: two IPOPT solves on the shipped ``swing`` scene at N = 25 (~1.5 s each), four open-loop runs and
0.3 s of data identified (~1.5 s).
"""

import casadi as ca
import numpy as np
import pytest

from selfimpact.control import ocp
from selfimpact.runtime import Model, SettingError


@pytest.fixture(scope="module")
def swing_model():
    return Model.load("swing")


@pytest.fixture(scope="module")
def soft(swing_model):
    """The tuned problem with the NLP's k at 5 N m/rad, half the scene's 10: the open-loop check below can then
    tell the scene's contact from the NLP's. Measured: Solve_Succeeded, cost 1.307e-3 N^2 m^2 s."""
    return ocp.swing(swing_model, N=25, k=5.0)


def test_the_tuned_swing_solves_within_its_constraints(soft):
    # each bound below is 1e-8 (IPOPT tol 1e-10 on a problem of O(1) terms): a dropped or shifted end
    # condition misses by O(0.1 rad), a dropped torque bound by the 0.5 N m scale
    assert soft.success and soft.status == "Solve_Succeeded" and soft.binding is None
    assert soft.defect < 1e-8 and max(soft.violations.values()) < 1e-8
    assert np.max(np.abs(soft.u)) <= soft.settings["u_max"] + 1e-8
    xT = soft.x[-1]
    assert abs(xT[0] - 0.8) < 1e-8 and abs(xT[1] - xT[0]) < 1e-8 and np.max(np.abs(xT[2:])) < 1e-8
    assert np.max(np.abs(soft.x[0] - [-1.0, -1.0, 0.0, 0.0])) < 1e-12 and soft.contact_nodes >= 1
    # the effort is int u^2 dt of the returned torques; pinned within 2 % of the measured optimum
    assert soft.cost == pytest.approx(np.sum(soft.u**2) * 0.5 / 25, rel=1e-12)
    assert soft.cost == pytest.approx(1.307e-3, rel=0.02)
    assert soft.settings["k"] == 5.0 and soft.settings["T"] == pytest.approx(0.5, rel=1e-12)


def test_resimulate_runs_the_scenes_own_contact_unless_told(swing_model, soft):
    # the scene's [contact] says k = 10 N m/rad, r = 1e3 (not the NLP's 5, and not a fixed 1e12 / 1e10)
    nominal = swing_model.parameters().values
    scene = ocp.resimulate(swing_model, soft, dt_out=0.01)
    assert scene.settings == {"chi": 0.8, "k": nominal["k"], "r": nominal["r"]} == {"chi": 0.8, "k": 10.0, "r": 1e3}
    assert scene.impacts >= 1 and np.all(np.isfinite(scene.x)) and scene.t[-1] == pytest.approx(0.5, abs=1e-12)
    # the NLP's own contact, adaptive CVODES: only the RK4 discretisation differs (measured 0.0079 rad; on the
    # scene's stiffer contact 0.042 rad), so the bound 0.03 rad also tells the two models apart
    same = ocp.resimulate(swing_model, soft, k=5.0, r=1e3, dt_out=0.01)
    assert same.settings["k"] == 5.0 and abs(same.miss_theta1) < 0.03 < abs(scene.miss_theta1)


def _problem(model, omega_max, N=4, substeps=2):
    params = model.parameters(ocp.contact_settings(model, 0.8, 10.0, 1e3))
    knee = ocp._stopper(model, params, None)
    problem = ocp._Problem(ocp._with_hip(model, 0), ca.DM(list(params.vector)), knee, model.initial_state, 0.5, N,
                           substeps, 0.8, "stopper", 0.5, omega_max, 1.0)
    opti = problem.build(soft=False)
    g = ca.Function("g", [problem.X, problem.U], [opti.g])
    lo, hi = opti.value(opti.lbg), opti.value(opti.ubg)
    return problem, g, lo < hi, lo, hi


def test_every_rate_and_torque_of_the_nlp_is_bounded(swing_model):
    """Structural, no solve: each rate of each link at each node, and each interval's torque, moved beyond its
    bound breaks exactly one inequality of the NLP as built (so no link's rate bound and no interval's torque
    bound can be missing)."""
    N, nq = 4, swing_model.nq
    _, g, ineq, lo, hi = _problem(swing_model, 6.0, N)
    assert ineq.sum() == N + nq * (N + 1)                  # 4 torques, 2 rates at 5 nodes
    X, U = np.zeros((swing_model.nx, N + 1)), np.zeros((1, N))

    def broken(X, U):
        v = np.array(g(X, U)).ravel()[ineq]
        return int(np.sum((v > hi[ineq]) | (v < lo[ineq])))

    assert broken(X, U) == 0
    for link in range(nq):
        for node in range(N + 1):
            for sign in (1, -1):
                Xp = X.copy()
                Xp[nq + link, node] = sign * 6.5
                assert broken(Xp, U) == 1, (link, node, sign)
    for interval in range(N):
        Up = U.copy()
        Up[0, interval] = -0.6
        assert broken(X, Up) == 1, interval
    # without omega_max the rates are free
    _, _, ineq_free, _, _ = _problem(swing_model, None, N)
    assert ineq_free.sum() == N


def test_a_rate_bound_binds_on_both_links(swing_model):
    # unbounded the optimum reaches |omega| = 7.4 and 10.3 rad/s; at 6 rad/s both links run along the bound
    # (measured 6 - 9e-8 and 6 - 1.2e-7), so dropping either link's bound changes the solution
    res = ocp.swing(swing_model, N=25, omega_max=6.0)
    assert res.success and res.violations["rate bound"] < 1e-8
    peaks = np.max(np.abs(res.x[:, 2:]), axis=0)
    assert np.all(peaks <= 6.0 + 1e-8) and np.all(peaks > 6.0 - 1e-5), peaks


@pytest.mark.parametrize("kwargs, words", [
    ({"x0": [float("nan"), 0, 0, 0]}, "x0 = [nan, 0, 0, 0]: allowed 4 finite numbers"),
    ({"x0": [0.0, 0.0, 0.0]}, "x0 = [0.0, 0.0, 0.0]: allowed 4 finite numbers"),
    ({"target": float("nan")}, "target = nan: allowed a finite real number [rad]"),
    ({"T": 0.0}, "T = 0.0: allowed a finite number > 0 [s]"),
    ({"N": 0}, "N = 0: allowed an integer 1 <= N <= 10000"),
    ({"N": 25.0}, "N = 25.0: allowed an integer"),
    ({"substeps": True}, "substeps = True: allowed an integer"),
    ({"u_max": float("inf")}, "u_max = inf: allowed a finite number > 0 [N m]"),
    ({"omega_max": -1}, "omega_max = -1: allowed a finite number > 0 [rad/s]"),
    ({"chi": 0.0}, "chi = 0.0: allowed 0 < chi <= 1"),
    ({"k": "10"}, "k = '10': allowed a finite number > 0 [N m/rad]"),
    ({"end": ["rest"]}, "end = ['rest']: allowed 'stopper'"),
    ({"stopper": "ankle"}, "stopper = 'ankle': allowed one of the stoppers of scene 'swing': knee"),
])
def test_bad_arguments_are_refused_by_name(swing_model, kwargs, words):
    with pytest.raises(SettingError) as info:
        ocp.swing(swing_model, **kwargs)
    assert words in str(info.value)


def test_contact_settings_leave_an_unset_k_and_r_to_the_scene():
    leg3 = Model.load("leg3")
    chi_only = ocp.contact_settings(leg3, 0.7, None, None)
    assert chi_only and all(name.endswith(".chi") for name in chi_only) and set(chi_only.values()) == {0.7}
    assert ocp.contact_settings(Model.load("swing"), 0.7, None, 2e3) == {"chi": 0.7, "r": 2e3}


def test_resimulate_records_every_sample_and_the_stiff_models_sticking(swing_model, soft):
    scene = ocp.resimulate(swing_model, soft, dt_out=0.01)
    assert len(scene.t) == len(scene.x) == 51 and np.allclose(np.diff(scene.t), 0.01, atol=1e-12)
    assert np.array_equal(scene.x[0], soft.x[0])
    # the stiff model's impacts end in sticking (measured: 14 phases, 6 contact windows, theta1 0.048 rad short)
    stiff = ocp.resimulate(swing_model, soft, k=1e12, r=1e10, dt_out=0.01)
    assert stiff.sticking_phases >= 5 and stiff.impacts >= 2 and len(stiff.t) == len(stiff.x)
    assert stiff.miss_rates == pytest.approx(np.max(np.abs(stiff.x[-1, 2:])), rel=1e-12)
    assert stiff.miss_theta1 == pytest.approx(stiff.x[-1, 0] - 0.8, rel=1e-12)


def test_identify_recovers_chi_and_k_from_the_default_rate(paper):
    """0.3 s at the default 1 kHz (measured 1.5 s): chi to 8.7e-5 (bound 1e-3), log10 k to 0.071 (bound 0.15, about
    3 sigma; a k read as 11^q instead of 10^q is 0.24 off), the residual at the noise."""
    res = ocp.identify(paper, T=0.3)
    assert abs(res.chi - res.chi_true) < 1e-3 and abs(res.xi - res.xi_true) < 10 * res.sigma_xi + 1e-6
    assert abs(res.log10_k - res.log10_k_true) < 0.15 and res.log10_k_true == 6.0
    assert res.residual_rms == pytest.approx(res.noise, rel=0.1) and 0 < res.sigma_log10_k < 0.15
    assert np.array_equal(res.t, np.arange(1, 301) / 1000.0) and res.data.shape == res.fit.shape == (300, 2)
    assert np.sqrt(np.mean((res.data - res.fit) ** 2)) == pytest.approx(res.residual_rms, rel=1e-9)


def test_identify_simulates_its_data_at_the_stated_truth(paper):
    """Without noise the data are the model at (chi_true, k_true): they match the engine's own run at those
    settings to 1e-6 rad (measured 2e-9; the same data at k = 11^6 instead of 1e6 are 6.5e-5 rad off)."""
    from selfimpact.runtime import SolverOptions, simulate

    res = ocp.identify(paper, T=0.3, noise=0.0, max_iter=3)
    run = simulate(paper, {"chi": 0.7, "k": 1e6, "r": 1e8}, t_end=0.3,
                   options=SolverOptions(rtol=1e-10, atol=1e-12, dt_out=1e-3))
    tr = run.trajectory
    reference = np.column_stack([np.interp(res.t, tr.t, tr.x[:, i]) for i in range(2)])
    assert np.max(np.abs(res.data - reference)) < 1e-6
    assert res.chi_true == 0.7 and res.log10_k_true == 6.0 and res.noise == 0.0
