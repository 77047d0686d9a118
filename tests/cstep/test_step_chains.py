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

import shutil
import subprocess
from pathlib import Path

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


#: leg3 2 s from its start in the double and the float step, the same calls: fast impacts (stopper, time) and the
#: end energy; argv[1] = h
FLOAT_DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "leg3f_step.h"
#include "leg3f_f32_step.h"
int main(int argc, char **argv)
{
    const double h = argc > 1 ? atof(argv[1]) : 1e-3;
    leg3f_step_params pd;
    leg3f_f32_step_params pf;
    leg3f_step_info id;
    leg3f_f32_step_info inf;
    double xd[6] = {-0.6, -0.6, 0.9708, 0, 0, 0}, ud[1] = {0}, td[512], tf[512], worst = 0;
    float xf[6] = {-0.6f, -0.6f, 0.9708f, 0, 0, 0}, uf[1] = {0};
    long k, n = lround(2.0 / h);
    int nd = 0, nf = 0, errors = 0, same, i, sd[512], sf[512];
    leg3f_step_params_default(&pd);
    leg3f_f32_step_params_default(&pf);
    for (k = 0; k < n; ++k) {
        if (leg3f_step(&pd, xd, ud, h, xd, &id) < 0) errors++;
        if (leg3f_f32_step(&pf, xf, uf, (float)h, xf, &inf) < 0) errors++;
        for (i = 0; i < id.impacts && i < 8; ++i)
            if (id.v_before[i] > 1e-2 && nd < 512) { td[nd] = k * h + id.t_impact[i]; sd[nd++] = id.stopper[i]; }
        for (i = 0; i < inf.impacts && i < 8; ++i)
            if (inf.v_before[i] > 1e-2f && nf < 512) {
                tf[nf] = k * h + (double)inf.t_impact[i];
                sf[nf++] = inf.stopper[i];
            }
    }
    same = nd == nf;
    for (i = 0; i < nd && i < nf; ++i) {
        if (sd[i] != sf[i]) same = 0;
        if (fabs(td[i] - tf[i]) > worst) worst = fabs(td[i] - tf[i]);
    }
    printf("%d %d %d %d %.17g %.17g %.17g\n", errors, nd, nf, same, worst, leg3f_step_energy(&pd, xd),
           (double)leg3f_f32_step_energy(&pf, xf));
    return 0;
}
"""


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_the_float_step_of_a_chain_follows_the_double_one(tmp_path, h):
    # leg3 with a float build (its scene file with c_types = ["double", "float"], generated into tmp_path):
    # measured at h = 1 ms 30 fast impacts in both, the same stoppers, |dt| <= 1.1e-5 s, end energies 1.2e-5 J
    # apart (of 39 J); at 0.1 ms 6.9e-5 s and 1.5e-5 J (20000 float roundings of the angles). Tolerances 2e-4 s and
    # 1e-4 J.
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    root = Path(__file__).resolve().parents[2]
    text = (root / "scenes" / "leg3.toml").read_text()
    text = text.replace('name = "leg3"', 'name = "leg3f"', 1).replace(
        'targets = ["casadi", "c"]', 'targets = ["casadi", "c"]\nc_types = ["double", "float"]', 1)
    scene = tmp_path / "leg3f.toml"
    scene.write_text(text)
    done = subprocess.run(["selfimpact", "generate", str(scene), "--out", str(tmp_path / "gen")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    gen = tmp_path / "gen" / "leg3f"
    (tmp_path / "drive.c").write_text(FLOAT_DRIVER)
    exe = tmp_path / "drive"
    cmd = ["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{gen}", str(tmp_path / "drive.c"),
           str(gen / "leg3f_step.c"), str(gen / "leg3f_f32_step.c"), "-lm", "-o", str(exe)]
    built = subprocess.run(cmd, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    out = subprocess.run([str(exe), repr(h)], capture_output=True, text=True).stdout.split()
    errors, nd, nf, same = (int(v) for v in out[:4])
    worst, e_double, e_float = (float(v) for v in out[4:])
    assert errors == 0 and nd == nf == 30 and same == 1
    assert worst <= 2e-4
    assert abs(e_double - e_float) <= 1e-4


@pytest.mark.parametrize("rates", [(2.0, 1.5), (2.0, 0.0), (0.0, 2.0), (2.0, -0.05), (3.0, 0.2)])
def test_simultaneous_impacts_are_the_mechanics_lcp(rates):
    # arm4 on both its stoppers (elbow and wrist), each closing at the given rate (or at rest, or opening): one
    # call of h = 1e-10 s is the impact (its flight moves the rates by ~4e-9 rad/s) and must leave the rates of
    # runtime/mechanics.py's staged LCP (Mechanics.impact) to 1e-7 rad/s, naming the stoppers that took an impulse
    from selfimpact.runtime.plant import Plant

    model = Model.load("arm4")
    plant = Plant(model, model.parameters())
    contacts = plant.contacts
    x = np.array(model.initial_state, dtype=float)
    nq = len(x) // 2

    def turning(contact):   # the joint's links turned together: the gap's direction, moving it by +1
        g0 = contact.gap(x)[0]
        for j in range(nq):
            d = np.array([1.0 if j <= k < nq else 0.0 for k in range(2 * nq)])
            moved = contact.gap(x + d)[0] - g0
            if abs(abs(moved) - 1.0) < 1e-9:
                return d / moved
        raise AssertionError(contact.name)

    dirs = [turning(c) for c in contacts]
    for c, d in zip(contacts, dirs):
        x = x - c.gap(x)[0] * d
    x[nq:] = rates[0] * dirs[0][:nq] + rates[1] * dirs[1][:nq]
    assert [c.gap(x)[1] for c in contacts] == pytest.approx(list(rates), abs=1e-12)
    jump = plant.mechanics.impact(x, [0, 1], plant.restitutions())
    cs = CStep(model.where.parent)
    xn, rc = cs.step(x, 1e-10)
    assert rc == 0
    assert float(np.max(np.abs(xn[nq:] - jump.x[nq:]))) <= 1e-7
    took = [i for i in range(2) if jump.impulse[i] > 0]
    assert list(cs.info.stopper[:cs.info.impacts]) == took
    assert list(cs.info.v_before[:cs.info.impacts]) == pytest.approx([rates[i] for i in took], rel=1e-12)


def test_a_step_table_on_a_chain_with_several_stoppers_is_read():
    # the scene reader refused [step] on a scene with more than one stopper; a chain's options now reach its step
    from selfimpact.derive import scene, step

    root = Path(__file__).resolve().parents[2]
    text = (root / "scenes" / "leg3.toml").read_text() + "\n[step]\nsubsteps = 2\nmax_events = 4\n"
    sc = scene.parse(text, "leg3+step")
    assert (sc.step.substeps, sc.step.max_events) == (2, 4) and step.wanted(sc)
    bound = step.max_evaluations(sc)
    # 4 + 5 (substeps + 1) and 3 + 2 x 5 per event
    assert bound == {"base": 19, "per_event": 13, "max_events": 4, "total": 19 + 4 * 13}


STICKY = {"leg3": {f"{s}.chi": 0.05 for s in ("hip_flexion", "knee", "ankle_dorsi", "ankle_plantar")},
          "arm4": {"elbow.chi": 0.05, "wrist.chi": 0.05}}


@pytest.mark.parametrize("scene", sorted(STICKY))
def test_locking_and_release_match_the_python_rigid_mode(scene):
    # every stopper at chi = 0.05: impacts end in locked stretches that release again. Measured (h = 1 ms): the same
    # impacts (leg3 15, arm4 17; of them 9 and 10 faster than 1e-2 rad/s, within 2.5e-8 s and 1.9e-7 s), the same
    # phases longer than 1 ms (leg3 three locked stretches from 0.2313 s, arm4 three from 0.5226 s) starting within
    # 1e-6 s, end energy within 3.8e-8 J and 1.4e-6 J. Tolerances: counts exact, phase starts 1e-5 s, end energy 1e-5 J.
    model = Model.load(scene)
    ref = simulate(model, STICKY[scene], t_end=2.0, mode="rigid")
    run = simulate(model, STICKY[scene], t_end=2.0, mode="rigid", options=SolverOptions(solver="cstep", step=1e-3))
    assert len(run.impacts) == len(ref.impacts)
    long_ref = [p for p in ref.phases if p.t1 - p.t0 > 1e-3]
    long_c = [p for p in run.phases if p.t1 - p.t0 > 1e-3]
    assert [p.mode for p in long_c] == [p.mode for p in long_ref] and [p.mode for p in long_c].count("stick") == 3
    assert max(abs(a.t0 - b.t0) for a, b in zip(long_ref, long_c)) <= 1e-5
    assert abs(ref.series["energy"][-1] - run.series["energy"][-1]) <= 1e-5
