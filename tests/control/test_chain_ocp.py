"""The swing problem on chains: a hip torque on three links (the other joints free), the NLP's contact on every
free stopper, a stopper the NLP's RK4 cannot follow refused by name."""

import numpy as np
import pytest

from selfimpact.control import ocp
from selfimpact.derive import emit, scene
from selfimpact.runtime import Model
from tests.chains import knee3


def _model(tmp_path, name: str, free: tuple[str, ...]) -> Model:
    path = tmp_path / f"{name}.toml"
    path.write_text(knee3(name, free=free, inputs=("thigh",), outputs=("energy",), r=1e10))
    return Model.load(emit.write(scene.load(path), tmp_path / "generated"))


def test_a_chain_gives_the_swing_its_hip_torque_and_its_stoppers(tmp_path):
    leg3 = Model.load("leg3")
    assert ocp.hip_input(leg3) == 0
    settings = ocp.contact_settings(leg3, 0.8, 100.0, 1e3)
    assert settings["knee.chi"] == 0.8 and settings["ankle_plantar.k"] == 100.0 and len(settings) == 12
    # the NLP's k keeps the stiffest stopper's omega0 T at the reference's: the ankle's inertia, not the knee's
    inertias = [c.inertia(leg3.initial_state) for c in leg3.contacts(leg3.parameters())]
    assert ocp.scales(leg3).inertia == pytest.approx(min(inertias))


def test_a_stopper_the_nlp_cannot_soften_is_refused_by_name(tmp_path):
    stiff = _model(tmp_path, "stiff", ("knee.chi",))           # k baked at 1e12
    with pytest.raises(ValueError, match=r"stopper knee: k = 1e\+12 N m/rad .*RK4's stability limit\): make its k "
                                         "free in the scene"):
        ocp.swing(stiff, N=5)
    leg3 = Model.load("leg3")                                  # every k free: the NLP's own k is too stiff here
    with pytest.raises(ValueError, match=r"stopper hip_flexion: .*: pass a lower k \(the NLP's one k"):
        ocp.swing(leg3, N=5, k=1e7)
    with pytest.raises(ValueError, match=r"0\.1 rad penetration of the knee stopper"):
        ocp.swing(leg3, N=5, x0=[-0.6, -0.5, 0.9708, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="needs the hip torque"):
        ocp.swing(Model.load("arm4"), N=5)
    with pytest.raises(ValueError, match="scene 'free' has no stopper"):
        ocp.defaults(Model.load("free"))


@pytest.mark.slow
def test_a_three_link_chain_swings_to_rest(tmp_path):
    """Measured (N = 50): Solve_Succeeded, ~10 s. Applied open loop to the NLP's own (soft) model by the adaptive
    integrator, theta1 lands 0.0055 rad off the target (0.089 at N = 25: the NLP's RK4 discretisation); on the
    stiff k = 1e12 model 0.094 rad (the soft contact's impacts last ~10 ms, a stiff one's ~1e-6 s). The end
    condition leaves the knee free, so its gap at the end is not judged."""
    model = _model(tmp_path, "k3", ("knee.chi", "knee.k", "knee.r"))
    res = ocp.swing(model, N=50, end="rest")
    assert res.success and res.contact_nodes > 0 and abs(res.x[-1, 0] - 0.8) < 1e-8
    assert np.max(np.abs(res.x[-1, 3:])) < 1e-8          # every link at rest
    same = ocp.resimulate(model, res, k=res.settings["k"], r=res.settings["r"])
    assert same.impacts >= 1 and abs(same.miss_theta1) < 0.02
    stiff = ocp.resimulate(model, res)
    assert stiff.impacts >= 1 and abs(stiff.miss_theta1) < 0.2
