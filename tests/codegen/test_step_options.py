"""The scene's [step] table: validated like the other keys (file, key, value, what is allowed)."""

import pytest

from selfimpact.derive import scene, step
from selfimpact.derive.stepspec import StepOptions

BASE = """name = "s"
targets = ["c"]
[geometry]
upper = { mass = 0.1, length = 0.1 }
lower = { mass = 0.1, length = 0.1 }
[contact]
k = 1e6
chi = 0.8
r = 1e8
"""


def test_defaults_and_values():
    sc = scene.parse(BASE, "s.toml")
    assert sc.step == StepOptions() and step.wanted(sc)
    sc = scene.parse(BASE + "[step]\nsubsteps = 4\nmax_events = 16\nresting_speed = 1e-4\n", "s.toml")
    assert (sc.step.substeps, sc.step.max_events, sc.step.resting_speed) == (4, 16, 1e-4)
    assert not step.wanted(scene.parse(BASE + "[step]\nenabled = false\n", "s.toml"))


@pytest.mark.parametrize("table, words", [
    ("[step]\nmax_events = 0\n", "step.max_events = 0"),
    ("[step]\nsubsteps = 1.5\n", "step.substeps = 1.5"),
    ("[step]\nresting_speed = -1\n", "step.resting_speed"),
    ("[step]\nsubstep = 2\n", "unknown key 'step.substep'"),
])
def test_bad_values_are_refused(table, words):
    with pytest.raises(scene.SceneError, match=words.replace(".", r"\.")):
        scene.parse(BASE + table, "s.toml")


def test_step_needs_the_c_target():
    text = BASE.replace('targets = ["c"]', 'targets = ["casadi"]') + "[step]\nsubsteps = 2\n"
    with pytest.raises(scene.SceneError, match="allowed only when 'c' is among the targets"):
        scene.parse(text, "s.toml")
