"""Compliant runs of chains (the shipped leg3 and arm4, and a three-link chain with one stopper written here):
energy conservation, the restitution of each impact wherever the chain is, convergence in k, and the modes
that handle one stopper on a chain of three links.

Measured (this machine, rtol 1e-10): elastic 2 s runs keep E to 1.1e-8 (leg3) and 2.8e-8 (arm4) relative; the
knee's chi_eff within 8e-7 of eq 17 at three ankle angles; the state at 0.5 s moves by 1.1e-4, 4.4e-4, 1.5e-3
from k = 1e12 at k = 1e11, 1e10, 1e9 (a factor ~sqrt(10) per decade: penetration and impact duration scale as
k^-1/2).
"""

import math

import numpy as np
import pytest

from selfimpact.derive import emit, scene
from selfimpact.runtime import Model, SettingError, SolverOptions, simulate
from tests.chains import knee3 as knee3_scene


@pytest.fixture(scope="module")
def leg3():
    return Model.load("leg3")


def _every(model: Model, role: str, value: float) -> dict:
    return {f"{s['name']}.{role}": value for s in model.contact_specs if f"{s['name']}.{role}" in model.settable}


@pytest.mark.parametrize("name, bound", [("leg3", 1e-6), ("arm4", 1e-6)])
def test_energy_is_conserved_with_every_stopper_elastic(name, bound):
    model = Model.load(name)
    run = simulate(model, _every(model, "chi", 1.0), t_end=2.0)
    e = run.series["energy"]
    assert run.verdict.status == "pass" and len(run.impacts) >= 8
    assert np.max(np.abs(e - e[0])) <= bound * abs(e[0])      # measured 1.1e-8 / 2.8e-8: a leak would show
    assert all(abs(im.chi - 1.0) < 1e-3 for im in run.impacts if abs(im.v_before) >= 1.0)


@pytest.mark.parametrize("ankle", [1.0, 1.4, 1.8])
def test_knee_impacts_restitute_the_nominal_chi_whatever_the_ankle(leg3, ankle):
    """The knee's effective inertia changes with the ankle (0.088 .. 0.090 kg m^2 here): c = 2 xi sqrt(k I(q))
    at the impact's configuration keeps chi_eff at the nominal 0.8 (within 1e-5; measured <= 8e-7)."""
    x0 = [-0.6, -0.95, -0.95 + ankle, 0.0, 0.0, 0.0]
    run = simulate(leg3, {"knee.chi": 0.8}, x0=x0, t_end=1.0)
    knee = [im for im in run.impacts if im.contact == "knee" and abs(im.v_before) >= 1.0]
    assert len(knee) >= 3 and run.verdict.status == "pass"
    for im in knee:
        assert im.chi == pytest.approx(0.8, abs=1e-5), (im.t, im.chi, im.angles)
    inertias = [im.inertia for im in knee]
    assert max(inertias) > min(inertias)            # the configurations differ, and so do the inertias


def test_compliant_runs_converge_in_k(leg3):
    """Every stopper's k from 1e12 down to 1e9: the state at 0.5 s moves away from the stiffest run by a factor of
    at least 2 per decade (measured ~3.2, sqrt(10)), and the energy with it."""
    names = [s["name"] for s in leg3.contact_specs]
    runs = {k: simulate(leg3, {f"{n}.k": k for n in names}, t_end=0.5) for k in (1e12, 1e11, 1e10, 1e9)}
    ref = runs[1e12]
    assert all(r.verdict.status == "pass" for r in runs.values())
    err = {k: float(np.max(np.abs(r.trajectory.x[-1] - ref.trajectory.x[-1]))) for k, r in runs.items() if k < 1e12}
    de = {k: abs(float(r.series["energy"][-1] - ref.series["energy"][-1])) for k, r in runs.items() if k < 1e12}
    assert err[1e11] < 1e-3 and de[1e11] < 1e-5
    for stiff, soft in ((1e11, 1e10), (1e10, 1e9)):
        assert err[soft] > 2 * err[stiff] and de[soft] > 2 * de[stiff]


def test_several_stoppers_run_every_mode_and_the_c_step(leg3):
    """The compliant run (with and without the sticking mode), the rigid mode and the generated C step run leg3's
    four stoppers, and say which simulator ran."""
    for kwargs, ran in (({}, "sticking"), ({"sticking": False}, "compliant"), ({"mode": "rigid"}, "rigid")):
        run = simulate(leg3, t_end=0.2, **kwargs)
        assert run.status == "ok" and run.verdict.status == "pass"
        assert run.simulator == {"simulator": ran, "solver": "cvodes", "contacts": 4}
        assert run.metadata()["simulator"]["simulator"] == ran
    run = simulate(leg3, t_end=0.2, mode="rigid", options=SolverOptions(solver="cstep", step=1e-3))
    ref = simulate(leg3, t_end=0.2, mode="rigid")
    assert run.status == "ok" and run.verdict.status == "pass"
    assert run.simulator == {"simulator": "cstep", "solver": "cstep", "step": 1e-3, "contacts": 4}
    # free flight over 0.2 s (no impact yet): RK4 at 1 ms against CVODES at rtol 1e-10, measured 5.3e-9 J
    assert len(run.impacts) == len(ref.impacts) == 0
    assert abs(run.energy[-1] - ref.energy[-1]) < 1e-7


def test_a_chain_stopper_is_set_by_its_dotted_names_and_chi_becomes_xi(leg3):
    p = leg3.parameters({"knee.chi": 0.5, "ankle_dorsi.k": 1e9})
    xi = p.vector[leg3.free.index("knee.xi")]
    assert float(leg3.function("restitution")(xi)) == pytest.approx(0.5, abs=1e-14)
    assert p.values["knee.chi"] == 0.5 and p.values["ankle_dorsi.k"] == 1e9
    for bad, words in (({"chi": 0.5}, "has free parameters"), ({"knee.chi": 2.0}, "0 < chi <= 1"),
                       ({"knee.chi": 0.5, "knee.xi": 0.1}, "give one of them"), ({"knee.k": -1.0}, "k > 0")):
        with pytest.raises(SettingError, match=words):
            leg3.parameters(bad)




@pytest.fixture(scope="module")
def knee3(tmp_path_factory):
    root = tmp_path_factory.mktemp("knee3")
    (root / "knee3.toml").write_text(knee3_scene(targets=("casadi", "c"), t_end=1.0))
    return Model.load(emit.write(scene.load(root / "knee3.toml"), root / "generated"))


def test_one_stopper_on_three_links_runs_every_mode(knee3):
    """The bare names are the stopper's; the compliant run (with the sticking mode at chi 0.3), the rigid mode on
    CVODES and on the generated C step agree: chi 0.8, 1 s, the end energy within 2e-6 of |E| of each other
    (compliant against rigid, the k = 1e12 limit: measured 8e-7, 5.6e-6 J of 6.86 J; the paper's scene: 5e-6)
    and 2e-9 J (the C step against CVODES at rtol 1e-12), every rigid impact at exactly chi."""
    assert knee3.free == ("knee.xi", "knee.k") and set(knee3.settable) >= {"chi", "xi", "k"}
    compliant = simulate(knee3, {"chi": 0.8}, t_end=1.0)
    rigid = simulate(knee3, {"chi": 0.8}, t_end=1.0, mode="rigid")
    assert compliant.verdict.status == rigid.verdict.status == "pass"
    assert len(compliant.impacts) == len(rigid.impacts) >= 2
    e_end = rigid.series["energy"][-1]
    assert abs(compliant.series["energy"][-1] - e_end) < 2e-6 * abs(e_end)
    for a, b in zip(compliant.impacts, rigid.impacts):
        # a compliant impact lasts ~1e-6 s here (k = 1e12, I ~ 0.1 kg m^2) where the rigid one takes none, and
        # shifts the later ones by about that (measured 2e-6 s by the third impact, 1.1e-5 s by the sixth): the same
        # impacts, one to one, well inside the ~0.1 s between them
        assert a.t == pytest.approx(b.t, abs=1e-4) and a.chi == pytest.approx(0.8, abs=1e-5)
        assert b.chi == pytest.approx(0.8, abs=1e-12)
    # the C step at h = 1e-4 s against the rigid mode on CVODES at rtol 1e-12: measured 2.4e-10 J (and CVODES at its
    # default rtol 1e-10 is 4.4e-8 J off that reference)
    tight = simulate(knee3, {"chi": 0.8}, t_end=1.0, mode="rigid", options=SolverOptions(rtol=1e-12, atol=1e-14))
    cstep = simulate(knee3, {"chi": 0.8}, t_end=1.0, mode="rigid", options=SolverOptions(solver="cstep", step=1e-4))
    assert cstep.verdict.status == "pass" and len(cstep.impacts) == len(rigid.impacts)
    assert abs(cstep.series["energy"][-1] - tight.series["energy"][-1]) < 2e-9
    assert np.max(np.abs(cstep.trajectory.x[-1] - tight.trajectory.x[-1])) < 1e-6
    sticky = simulate(knee3, {"chi": 0.3}, t_end=1.0)
    assert sticky.verdict.status == "pass" and sticky.stick_switches
    assert math.isfinite(sticky.series["energy"][-1])


ONE = """name = "one"
targets = ["casadi", "c"]
free = ["chi"]
outputs = ["energy", "joint_angles"]
[[geometry.links]]
name = "arm"
mass = 1.0
length = 0.5
[[stoppers]]
name = "hip"
joint = "arm"
side = "upper"
angle = 0.5
k = 1e12
chi = 0.7
[initial]
state = [-1.0, 0.0]
t_end = 1.0
"""


def test_a_single_link_against_its_hip_stopper_loses_what_chi_says(tmp_path):
    """A chain of one link: a uniform rod (1 kg, 0.5 m) released at -1 rad meets its stopper at +0.5 rad. The
    stopper's inertia is the rod's about the hip, m l^2 / 3 (1e-14: rounding); at the first impact the kinetic
    energy E0 - V(0.5), V = -m g (l/2) cos, is multiplied by chi^2: in the rigid mode to 1e-8 relative (the impact
    map is exact; the free flights at rtol 1e-10 drift E, measured 4e-10) and in the compliant one to 2e-6 (measured
    2.4e-7: chi_eff 2.4e-7 from 0.7 at k = 1e12)."""
    (tmp_path / "one.toml").write_text(ONE)
    model = Model.load(emit.write(scene.load(tmp_path / "one.toml"), tmp_path / "generated"))
    assert model.nq == 1 and model.links == ("arm",)
    (hip,) = model.contacts(model.parameters({"chi": 0.7}))
    assert hip.inertia([0.3, 0.0]) == pytest.approx(0.5**2 / 3, rel=1e-14)
    v = lambda theta: -9.81 * 0.25 * math.cos(theta)                       # noqa: E731
    e0 = v(-1.0)
    expected = v(0.5) + 0.7**2 * (e0 - v(0.5))
    for mode, tol in (("rigid", 1e-8), ("compliant", 2e-6)):
        run = simulate(model, {"chi": 0.7}, t_end=1.0, mode=mode)
        assert run.verdict.status == "pass" and run.impacts
        first = run.impacts[0]
        after = np.searchsorted(run.t, first.t + 0.05)                        # well clear of the impact
        assert run.series["energy"][0] == pytest.approx(e0, rel=1e-9)
        assert run.series["energy"][after] == pytest.approx(expected, rel=tol)


def test_a_start_inside_a_stopper_is_refused_by_name(leg3):
    """0.1 rad into the knee (the scene reader refuses the same start in a file): compressed at k = 1e12 the knee
    would push with 1e11 N m; the run is refused before it starts, naming the stopper and the penetration. A start
    on the stopper (gap 0) runs."""
    inside = [-0.6, -0.5, 0.9708, 0.0, 0.0, 0.0]
    for mode in ("compliant", "rigid"):
        with pytest.raises(SettingError, match=r"0\.1 rad penetration of the knee stopper \(k delta\^2 / 2 = 5e\+09 J "
                                               r"stored\); allowed a start with every"):
            simulate(leg3, x0=inside, t_end=0.1, mode=mode)
    on = simulate(leg3, x0=[-0.6, -0.6, 0.9708, 0.0, 0.0, 0.0], t_end=0.05)
    assert on.verdict.status == "pass"


def test_a_contacts_functions_refuse_a_state_of_the_wrong_size(leg3):
    """A stopper's functions of a state (inertia, gap, restitution, ...) take the scene's 2N numbers; a state of
    another size (q alone, the paper's 4) is refused by name, not by a CasADi shape error. Settings by name work
    as well as a Parameters."""
    knee = leg3.contacts({"knee.chi": 0.7})[1]
    assert knee.name == "knee" and knee.restitution(leg3.initial_state) == 0.7
    for method in ("inertia", "gap", "restitution", "duration", "torque", "direction"):
        for bad in ([0.0, 0.0, 0.0], [0.0] * 4, np.zeros((2, 6)), "x"):
            with pytest.raises(SettingError, match="stopper knee: x = .*allowed a state of 6 numbers"):
                getattr(knee, method)(bad)
