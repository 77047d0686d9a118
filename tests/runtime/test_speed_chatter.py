"""A chatter cascade is handed to the rigid mode before its impacts close below the handover speed, found by the
free-flight look-ahead with no failed call. Where the look-ahead misses one (here: switched off), the cascade the
compliant integrator cannot afford is handed over from where the failed call got to (SUNDIALS' own words), without
replaying the chunk interval by interval; without those words the replay still finds it."""

from __future__ import annotations

import numpy as np
import pytest

from selfimpact.runtime import integrate, simulate
from selfimpact.runtime.integrate import Integrator, SolverFailure
from selfimpact.runtime.simulators import sticking

T_END = 1.0


def _counting(monkeypatch):
    calls = {"replay": 0}
    replay = Integrator.replay

    def counted(self, *args, **kwargs):
        calls["replay"] += 1
        return replay(self, *args, **kwargs)

    monkeypatch.setattr(Integrator, "replay", counted)
    return calls


@pytest.fixture(scope="module")
def rigid(paper):
    return simulate(paper, {"chi": 0.6}, t_end=T_END, mode="rigid")


def _no_lookahead(monkeypatch):
    monkeypatch.setattr(sticking.StickingSimulator, "_plan", lambda self, x: (None, self.options.chunk))


def test_a_cascade_is_handed_over_before_its_slow_impacts(paper, rigid, monkeypatch):
    calls = _counting(monkeypatch)
    failed = []
    sample = Integrator.sample

    def counted(self, *args, **kwargs):
        try:
            return sample(self, *args, **kwargs)
        except SolverFailure as exc:
            failed.append(exc)
            raise

    monkeypatch.setattr(Integrator, "sample", counted)
    run = simulate(paper, {"chi": 0.6}, t_end=T_END)
    assert run.ok and len(run.handovers) == 1 and not failed and calls["replay"] == 0
    (s,) = run.handovers
    assert s.reason.startswith("a chatter cascade: the knee stopper") and "below its handover speed 0.117" in s.reason
    # the compliant model measured every impact down to the handover speed 10 omega0 / r = 0.117 rad/s and none
    # slower (measured: 2.1, 1.24, 0.73, 0.43, 0.26, 0.153 rad/s); the rigid mode took the rest
    compliant = [im for im in run.impacts if im.duration > 0]
    assert min(im.v_before for im in compliant) >= 0.117
    assert all(im.t >= s.t for im in run.impacts if im.duration == 0)
    # measured |E - E_rigid| at 1 s: 2.4e-9 J
    assert abs(run.series["energy"][-1] - rigid.series["energy"][-1]) < 2e-6


def test_a_cascade_is_handed_over_without_a_replay(paper, rigid, monkeypatch):
    _no_lookahead(monkeypatch)
    calls = _counting(monkeypatch)
    run = simulate(paper, {"chi": 0.6}, t_end=T_END)
    assert run.ok and len(run.handovers) >= 1
    assert calls["replay"] == 0
    # measured |E - E_rigid| at 1 s: 2.8e-9 J (one handover, at 0.49 s); the bound of test_sticking.py at 3 s, 2e-6 J
    assert abs(run.series["energy"][-1] - rigid.series["energy"][-1]) < 2e-6
    for s in run.handovers:     # the handover says why: the solver's flag, where it stopped
        assert s.reason.startswith("CV_TOO_MUCH_WORK") and "solver stopped at t = " in s.reason


def test_without_the_solvers_words_the_replay_finds_the_cascade(paper, rigid, monkeypatch):
    _no_lookahead(monkeypatch)
    calls = _counting(monkeypatch)
    reason = integrate._reason
    monkeypatch.setattr(integrate, "_reason", lambda exc, printed, span: (reason(exc, "", span)[0], None))
    run = simulate(paper, {"chi": 0.6}, t_end=T_END)
    assert run.ok and len(run.handovers) >= 1
    assert calls["replay"] >= len(run.handovers)
    assert abs(run.series["energy"][-1] - rigid.series["energy"][-1]) < 2e-6
    default = simulate(paper, {"chi": 0.6}, t_end=T_END)
    # the two paths hand over at the same output sample (the interval the budget ran out in)
    assert [round(s.t, 9) for s in run.handovers] == [round(s.t, 9) for s in default.handovers]
    assert np.all(np.isfinite(run.x))
