"""The generated C step on chains with several stoppers against the Python rigid mode (CVODES, the active-set
model of runtime/mechanics.py): leg3 (three links, four stoppers, a hip torque) and arm4 (four links, two
stoppers), 2 s from each scene's start, ``simulate(..., mode="rigid")`` against the same with
``SolverOptions(solver="cstep", step=h)``.

Compared: every impact closing faster than VMIN = 1e-2 rad/s, in order (the same stopper, its time, its closing
speed), the end energy and the end state. Below VMIN the runs differ by design: the reference follows leg3's
ankle chatter at 1.25 s down to 7e-6 rad/s before it sticks; the C step at h = 1 ms ends it at its event cap of
8 per call with a plastic impact at ~3e-4 rad/s (53 impacts against 45; at h = 0.25 ms 54). Measured (h = 1 ms):
leg3 |dt| <= 1.2e-7 s, closing speeds within 1.4e-4 (relative), end energy within 3.3e-8 J, end state 2.6e-8;
arm4 1.9e-8 s, 5.7e-7, 1.3e-6 J, 3.2e-6 (its flail is chaotic: at h = 0.25 ms 5.8e-8 J and 2.1e-7, the RK4
error falling as h^4 to the reference's). Tolerances: about ten times those.
"""

from __future__ import annotations

import numpy as np
import pytest

from selfimpact.runtime import simulate
from selfimpact.runtime.cstep import CStep
from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.model import Model

VMIN = 1e-2
#: scene -> (h [s], |dt| [s], closing speed (relative), end energy [J], end state [rad, rad/s], fast impacts)
CASES = {"leg3": (1e-3, 1e-6, 2e-3, 5e-7, 5e-7, 30), "arm4": (1e-3, 2e-7, 1e-5, 2e-5, 5e-5, 8)}


@pytest.fixture(scope="module", params=sorted(CASES))
def runs(request):
    scene = request.param
    model = Model.load(scene)
    h = CASES[scene][0]
    ref = simulate(model, t_end=2.0, mode="rigid")
    run = simulate(model, t_end=2.0, mode="rigid", options=SolverOptions(solver="cstep", step=h))
    return scene, ref, run


def test_the_c_step_runs_every_stopper(runs):
    scene, ref, run = runs
    assert run.status == "ok" and run.simulator["solver"] == "cstep"
    assert run.simulator["contacts"] == ref.simulator["contacts"] == len(Model.load(scene).contact_specs)


def test_impacts_match_the_python_rigid_mode(runs):
    scene, ref, run = runs
    _, tol_t, tol_v, _, _, count = CASES[scene]
    fast_ref = [i for i in ref.impacts if i.v_before > VMIN]
    fast_c = [i for i in run.impacts if i.v_before > VMIN]
    assert len(fast_ref) == len(fast_c) == count
    assert [i.contact for i in fast_c] == [i.contact for i in fast_ref]
    assert max(abs(a.t - b.t) for a, b in zip(fast_ref, fast_c)) <= tol_t
    assert max(abs(a.v_before - b.v_before) / a.v_before for a, b in zip(fast_ref, fast_c)) <= tol_v
    # Newton's law per stopper: a lone impact leaves at its own stopper's chi times its closing speed (the step's
    # <stopper>_chi field, the scene's chi); rounding of the rates ~1e-12 relative
    cs = CStep(Model.load(scene).where.parent)
    for b in fast_c:
        assert b.chi == pytest.approx(getattr(cs.params, f"{b.contact}_chi"), rel=1e-9), b


def test_end_energy_and_state_match(runs):
    scene, ref, run = runs
    _, _, _, tol_e, tol_x, _ = CASES[scene]
    assert abs(ref.series["energy"][-1] - run.series["energy"][-1]) <= tol_e
    assert float(np.max(np.abs(ref.trajectory.x[-1] - run.trajectory.x[-1]))) <= tol_x
