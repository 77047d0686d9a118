"""simulate(mode="rigid") run by the generated C step (solver "cstep"): the same runs as the CVODES rigid mode,
impact records that follow Newton's law, an error that falls with the step, and refusals that name the key."""

import ctypes
import math
import shutil

import numpy as np
import pytest

from selfimpact.derive import geometry, restitution
from selfimpact.runtime import cstep
from selfimpact.runtime.cstep import CStep
from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.model import SettingError
from selfimpact.runtime.simulate import simulate

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="no C compiler")

INERTIA = restitution.inertia_of(geometry.paper_geometry())
REFERENCE = SolverOptions(rtol=1e-12, atol=1e-14)


def _cstep(step=1e-4, **kw):
    return SolverOptions(solver="cstep", step=step, **kw)


@pytest.fixture(scope="module")
def reference(paper):
    """The CVODES rigid mode at rtol 1e-12 over 2 s, chi = 0.8 and 0.01 (sticking phases)."""
    return {chi: simulate(paper, {"chi": chi}, t_end=2.0, mode="rigid", options=REFERENCE) for chi in (0.8, 0.01)}


@pytest.mark.parametrize("chi", [0.8, 0.01])
def test_cstep_runs_the_rigid_mode_of_cvodes(paper, reference, chi):
    # Measured at h = 1e-4 s over 2 s: impact times within 6.3e-11 s (a slow impact's time is as good as the gap
    # over its closing speed: 1.5e-8 s at 4e-5 rad/s, chi 0.01; bound 1e-9 s + 1e-10 rad / v), closing speeds
    # within 3e-10 relative
    # (chi 0.8; at chi 0.01 1.2e-7 relative above 0.01 rad/s; a re-closing after a separation at 4e-5 rad/s, whose
    # speed is ill-conditioned in the gap, within 5.5e-7 rad/s: bound 2e-6 rad/s), state at 2 s within 9e-10,
    # energy within 2e-12 J, the stick phases' ends (separations) within 2e-11 s. Bounds 5-100x above.
    ref = reference[chi]
    run = simulate(paper, {"chi": chi}, t_end=2.0, mode="rigid", options=_cstep())
    assert run.verdict.status == "pass", run.verdict.findings
    assert [p.mode for p in run.phases] == [p.mode for p in ref.phases]
    assert len(run.impacts) == len(ref.impacts) == {0.8: 13, 0.01: 12}[chi]
    for a, b in zip(run.impacts, ref.impacts):
        assert abs(a.t - b.t) < 1e-9 + 1e-10 / b.v_before
        assert a.v_before == pytest.approx(b.v_before, rel=1e-6, abs=2e-6)
        assert a.v_after == pytest.approx(b.v_after, rel=1e-6, abs=2e-6)
    for a, b in zip(run.phases, ref.phases):
        # the boundaries are the impacts above (the slow one: 1.5e-8 s) and the separations (2e-11 s)
        assert abs(a.t0 - b.t0) < 5e-8 and abs(a.t1 - b.t1) < 5e-8
        assert a.energy0 == pytest.approx(b.energy0, abs=1e-10)
    assert np.max(np.abs(run.trajectory.x[-1] - ref.trajectory.x[-1])) < 1e-8
    assert run.series["energy"][-1] == pytest.approx(ref.series["energy"][-1], abs=1e-10)
    # samples every dt_out plus both sides of every event, in time order
    assert len(run.trajectory.t) == 2001 + 2 * run.trajectory.stats["events"]
    assert np.all(np.diff(run.trajectory.t) >= 0)


def test_error_falls_with_the_step(paper, reference):
    # RK4 with the crossing on the step's cubic: measured state error at 2 s 3.7e-8 (h = 1 ms), 1.1e-9 (0.5 ms),
    # 2.7e-10 (0.1 ms, the reference's floor); at least 8x (h^3) per halving is asserted, and the floor
    errors = []
    for h in (1e-3, 5e-4):
        run = simulate(paper, {"chi": 0.8}, t_end=2.0, mode="rigid", options=_cstep(h))
        errors.append(np.max(np.abs(run.trajectory.x[-1] - reference[0.8].trajectory.x[-1])))
    assert errors[0] < 1e-7
    assert errors[0] / errors[1] > 8


def test_impacts_follow_newtons_law(paper):
    run = simulate(paper, {"chi": 0.3}, t_end=2.0, mode="rigid", options=_cstep())
    bounces = [im for im in run.impacts if im.v_after < 0]
    plastic = [im for im in run.impacts if im.v_after == 0]
    assert len(bounces) >= 30 and len(plastic) >= 2       # accumulations ended in sticking
    for im in bounces:
        # -v_after / v_before: v_after = v_before - p / I cancels digits at slow impacts (measured 1.5e-12)
        assert im.chi == pytest.approx(0.3, abs=1e-9)
        assert im.impulse == pytest.approx((1 + 0.3) * INERTIA * im.v_before, rel=1e-9)
        lost = 0.5 * INERTIA * (1 - 0.3**2) * im.v_before**2
        assert im.energy_lost == pytest.approx(lost, rel=1e-6, abs=1e-15)   # T + V in double: ~1e-17 J
        assert abs(im.momentum_change) < 1e-12 and im.theta2 - im.theta1 == pytest.approx(0.0, abs=1e-12)
    for im in plastic:
        assert im.impulse == pytest.approx(INERTIA * im.v_before, rel=1e-9)
    sticks = [p for p in run.phases if p.mode == "stick"]
    assert len(sticks) == len(plastic)


def test_a_full_event_log_grows_without_losing_an_event(paper):
    cs = CStep(paper.where.parent, trace=True)
    cs.set(chi=0.3)
    big = cs.trace(paper.initial_state, 2.0, 1e-4, 10)
    small = cs.trace(paper.initial_state, 2.0, 1e-4, 10, capacity=1, block=977)
    assert len(big.events) == len(small.events) > 40
    assert np.array_equal(big.events, small.events) and np.array_equal(big.x, small.x)
    assert big.t[-1] == pytest.approx(2.0, abs=1e-12) and len(big.t) == 2001


def test_the_embedded_build_leaves_the_trace_out(paper):
    plain = CStep(paper.where.parent)
    assert not hasattr(plain.lib, "paper_step_run")
    with pytest.raises(SettingError, match="host build"):
        plain.trace(paper.initial_state, 1.0, 1e-3, 1)
    assert hasattr(CStep(paper.where.parent, trace=True).lib, "paper_step_run")


def test_event_cap_is_reported(paper):
    # h = 10 ms at chi = 0.3: an accumulation of more than 8 impacts in one step is ended at the cap
    run = simulate(paper, {"chi": 0.3}, t_end=2.0, mode="rigid", options=_cstep(1e-2, dt_out=1e-2))
    found = {f.check: f for f in run.verdict.findings}
    assert "event_cap" in found and found["event_cap"].severity == "warn"
    assert found["event_cap"].value == run.trajectory.stats["capped"] >= 1


@pytest.mark.parametrize("options, mode, match", [
    (dict(solver="cstep"), "compliant", "solver = 'cstep': allowed only in the rigid mode"),
    (dict(solver="cstep", step=3e-4), "rigid", r"solver option step = 0.0003: allowed 0 < step <= dt_out"),
    (dict(solver="cstep", step=-1.0), "rigid", r"solver option step = -1.0"),
    (dict(solver="cstep", step=math.nan), "rigid", r"solver option step = nan"),
    (dict(solver="cstep", step=1e-320), "rigid", r"solver option step = 1e-320"),
    (dict(solver="cstep", step="1e-4"), "rigid", r"solver option step = '1e-4': allowed a real number"),
])
def test_bad_cstep_options_are_refused(paper, options, mode, match):
    with pytest.raises(SettingError, match=match):
        simulate(paper, {"chi": 0.8}, t_end=0.1, mode=mode, options=SolverOptions(**options))


def test_a_scene_without_a_c_step_and_too_many_steps_are_refused(paper):
    with pytest.raises(SettingError, match="scene 'stress': solver option solver = 'cstep' needs the scene's "
                                           "generated C step"):
        simulate("stress", t_end=0.1, mode="rigid", options=_cstep())
    with pytest.raises(SettingError, match=r"step = 1e-09: 1e\+06 steps per output interval .* at most "
                                           r"max_num_steps = 200000"):
        simulate(paper, {"chi": 0.8}, t_end=0.1, mode="rigid", options=_cstep(1e-9))


def test_a_start_inside_the_stopper_is_refused(paper):
    """simulate refuses it before any engine runs (as for every mode); the C step's engine refuses it too."""
    x0 = np.array([0.0, 1e-6, 0.0, 0.0])
    with pytest.raises(SettingError, match="1e-06 rad penetration of the knee stopper"):
        simulate(paper, {"chi": 0.8}, t_end=0.1, x0=x0, mode="rigid", options=_cstep())
    from selfimpact.runtime.plant import Plant
    from selfimpact.runtime.simulators.cstep import CStepSimulator

    engine = CStepSimulator(Plant(paper, paper.parameters({"chi": 0.8})), _cstep())
    with pytest.raises(SettingError, match="penetration of the knee stopper"):
        engine.run(x0, 0.1)


def test_event_layout_matches_the_header(paper):
    cs = CStep(paper.where.parent, trace=True)
    dtype = cstep._dtype_of(cs.Event)
    assert dtype.itemsize == ctypes.sizeof(cs.Event)
    assert dtype.fields["x_after"][1] == cs.Event.x_after.offset
    header = (paper.where.parent / "paper_step.h").read_text()
    for name, _ in cs.Event._fields_:
        assert f" {name}" in header.split("paper_step_event;")[0].rsplit("typedef struct", 1)[1]


def test_an_interrupt_keeps_the_run_so_far_and_says_so(paper, monkeypatch):
    # the progress callback asks to stop after the first block of 5000 steps, as SIGINT does through the handler
    from selfimpact.runtime import interrupt
    from selfimpact.runtime.simulate import SimulationError

    real = cstep.CStep.trace
    monkeypatch.setattr(cstep.CStep, "trace", lambda self, *a, **k: real(self, *a, **{**k, "block": 5000}))
    monkeypatch.setattr(interrupt, "_requested", None)
    try:
        with pytest.raises(SimulationError) as err:
            simulate(paper, {"chi": 0.8}, t_end=2.0, mode="rigid", options=_cstep(),
                     progress=lambda t: interrupt.request("SIGINT"))
    finally:
        monkeypatch.setattr(interrupt, "_requested", None)
    run = err.value.run
    tr = run.trajectory
    assert tr.failure is not None and tr.failure.reason == "interrupted by SIGINT"
    assert tr.t[-1] == pytest.approx(0.5, abs=1e-12) and len(tr.t) == 501 + 2 * len(run.impacts)
    assert [im.t < 0.5 for im in run.impacts] == [True] * 4     # the 4 impacts before 0.5 s, kept
    assert [f.check for f in run.verdict.findings] == ["solver"] and run.verdict.status == "fail"


@pytest.mark.parametrize("t_end", [0.3899, 1.0005])
def test_a_horizon_off_the_grid_ends_exactly_there(paper, t_end):
    # the CVODES rigid mode's last sample is t_end itself; the C step ends with one shorter step
    run = simulate(paper, {"chi": 0.8}, t_end=t_end, mode="rigid", options=_cstep())
    ref = simulate(paper, {"chi": 0.8}, t_end=t_end, mode="rigid", options=REFERENCE)
    assert run.trajectory.t[-1] == pytest.approx(t_end, abs=1e-15)
    assert run.phases[-1].t1 == pytest.approx(t_end, abs=1e-15)
    assert all(p.t1 >= p.t0 for p in run.phases)
    assert np.max(np.abs(run.trajectory.x[-1] - ref.trajectory.x[-1])) < 1e-8
    assert len(run.impacts) == len(ref.impacts)


def test_a_state_beyond_the_step_s_range_stops_the_run_at_the_last_good_state(paper):
    # 1e5 rad/s: beyond the step's stated range |omega| <= 1e4 rad/s (RK4 at h = 1e-4 s overflowed there): the
    # step refuses it with its return code, and the run stops at the last good state, here the start
    from selfimpact.runtime.simulate import SimulationError

    with pytest.raises(SimulationError) as err:
        simulate(paper, {"chi": 0.8}, t_end=0.01, x0=[-1.0, -1.5, 1e5, 0.0], mode="rigid", options=_cstep())
    tr = err.value.run.trajectory
    assert np.all(np.isfinite(tr.x)) and np.all(np.isfinite(err.value.run.series["energy"]))
    assert tr.failure.x.tolist() == [-1.0, -1.5, 1e5, 0.0] and "return code -3" in tr.failure.reason
    assert "|omega| <= 10000 rad/s" in tr.failure.reason
    assert tr.failure.t_next - tr.failure.t == pytest.approx(1e-4)


def test_energy_bound_of_the_c_step_ignores_rtol(paper):
    # a start too fast for h = 1e-4 s: its energy rises; rtol (which the C step does not use) must not hide it
    x0 = [-1.0, -1.5, 1e3, 0.0]
    tight = simulate(paper, {"chi": 0.8}, t_end=0.5, x0=x0, mode="rigid", options=_cstep())
    loose = simulate(paper, {"chi": 0.8}, t_end=0.5, x0=x0, mode="rigid", options=_cstep(rtol=0.5))
    for run in (tight, loose):
        found = {f.check: f for f in run.verdict.findings}
        assert found["energy_rise"].severity == "fail" and "lower the step" in found["energy_rise"].message
    assert found["energy_rise"].bound == {f.check: f for f in tight.verdict.findings}["energy_rise"].bound


@pytest.mark.parametrize("kw, match", [
    (dict(h=0.0), "h = 0.0: allowed h > 0 s"), (dict(h=math.nan), "h = nan"), (dict(every=0), "every = 0"),
    (dict(every=1.5), "every = 1.5"), (dict(t_end=-1.0), "t_end = -1.0"),
])
def test_trace_refuses_bad_arguments(paper, kw, match):
    cs = CStep(paper.where.parent, trace=True)
    args = {"t_end": 1.0, "h": 1e-3, "every": 1, **kw}
    with pytest.raises(SettingError, match=match):
        cs.trace(paper.initial_state, args["t_end"], args["h"], args["every"])


def test_step_run_refuses_bad_arguments_without_writing(paper):
    # the host loop checks its arguments before touching the log: a negative or too large event count, a step
    # h <= 0 and a NULL stats pointer return -1 and leave the log as it was
    cs = CStep(paper.where.parent, trace=True)
    ev = (cs.Event * 16)()
    xs = (ctypes.c_double * 40)()
    x = (ctypes.c_double * 4)(*paper.initial_state)
    p = ctypes.byref(cs.params)
    for events, h, stats in ((-1, 1e-3, True), (17, 1e-3, True), (0, 0.0, True), (0, math.nan, True),
                             (0, 1e-3, False)):
        st = cstep.RunStats(events=events)
        out = cs._run(p, x, ctypes.c_double(h), 0, 10, 1, xs, ev, 16, ctypes.byref(st) if stats else None)
        assert out == -1 and st.events == events
        assert list(x) == list(paper.initial_state) and not any(e.kind for e in ev)
    st = cstep.RunStats()
    assert cs._run(p, x, ctypes.c_double(1e-3), 0, 10, 1, xs, ev, 8, ctypes.byref(st)) == 0   # no room: no step


def test_runs_in_threads_match_the_same_runs_in_sequence(paper):
    # simulate reuses one simulator per parameter set (Model.memo); each cstep simulator owns its C parameters,
    # so runs of different chi side by side on one Model give the same numbers as one after the other
    from concurrent.futures import ThreadPoolExecutor

    chis = [0.8, 0.3, 0.8, 0.3, 0.5, 0.5]
    alone = {c: simulate(paper, {"chi": c}, t_end=1.0, mode="rigid", options=_cstep()) for c in set(chis)}
    with ThreadPoolExecutor(max_workers=3) as pool:
        runs = list(pool.map(lambda c: simulate(paper, {"chi": c}, t_end=1.0, mode="rigid", options=_cstep()),
                             chis))
    for c, run in zip(chis, runs):
        assert np.array_equal(run.trajectory.x, alone[c].trajectory.x)
        assert [im.t for im in run.impacts] == [im.t for im in alone[c].impacts]


@pytest.mark.parametrize("t_end", [1.00037, 1.0003])
def test_a_horizon_off_the_grid_adds_only_its_end_sample(paper, t_end):
    # samples at t0 + i dt_out and at t_end, as the CVODES rigid mode (not also at the last whole step)
    run = simulate(paper, {"chi": 0.8}, t_end=t_end, mode="rigid", options=_cstep())
    ref = simulate(paper, {"chi": 0.8}, t_end=t_end, mode="rigid", options=REFERENCE)
    grid = lambda tr: np.unique(tr.t)
    assert np.allclose(grid(run.trajectory)[-3:], grid(ref.trajectory)[-3:], atol=1e-12)
    assert run.trajectory.stats["nsteps"] == math.ceil(t_end / 1e-4 - 1e-9)   # whole steps and a shorter last one
