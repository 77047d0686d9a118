"""One Model used from several threads: every run bit for bit the serial one.

A Model keeps its simulators (their CasADi integrators and the states they last asked about) per thread; four
threads sharing one simulator crashed CVODES (CV_ILL_INPUT, SIGSEGV) or drifted 3.7e-9 off the serial run.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from selfimpact.runtime import Model, SolverOptions, simulate

CASES = {
    "rigid": dict(mode="rigid"),
    "compliant": dict(mode="compliant"),
    "cstep": dict(mode="rigid", options=SolverOptions(solver="cstep")),
}


def _in_threads(model, settings, kwargs, t_end):
    runs, errors = [None] * len(settings), []

    def work(i):
        try:
            runs[i] = simulate(model, settings[i], t_end=t_end, **kwargs)
        except Exception as exc:   # noqa: BLE001 - the test reports whatever escaped
            errors.append(repr(exc))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(settings))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    return runs


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("same", [True, False], ids=["same-settings", "different-settings"])
def test_threads_match_the_serial_runs(case, same):
    settings = [{"chi": 0.8}] * 4 if same else [{"chi": c} for c in (0.8, 0.6, 0.9, 0.7)]
    kwargs, t_end = CASES[case], 0.6
    serial = [simulate(Model.load("paper"), s, t_end=t_end, **kwargs) for s in settings]
    shared = Model.load("paper")
    for _ in range(2):      # the second round reuses each thread's cached simulators
        for got, want in zip(_in_threads(shared, settings, kwargs, t_end), serial):
            assert np.array_equal(got.t, want.t) and np.array_equal(got.x, want.x)
            assert [im.t for im in got.impacts] == [im.t for im in want.impacts] and len(want.impacts) > 0
            assert got.verdict.as_dict() == want.verdict.as_dict()


def test_threads_on_a_chain():
    settings = [None] * 4
    serial = simulate(Model.load("leg3"), None, t_end=0.5, mode="rigid")
    for got in _in_threads(Model.load("leg3"), settings, dict(mode="rigid"), 0.5):
        assert np.array_equal(got.x, serial.x)
