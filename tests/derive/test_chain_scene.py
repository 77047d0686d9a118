"""The chain scene format: what it reads (links, parts, stoppers, free names, inputs) and what it refuses, each
refusal naming the key, the value and what is allowed."""

import pytest

from selfimpact.derive import emit, model, scene
from selfimpact.derive.geometry import Link, Part

BASE = """name = "c3"
targets = ["casadi"]
{top}
[geometry]
gravity = 9.81
[[geometry.links]]
name = "thigh"
mass = 7.0
length = 0.45
[[geometry.links]]
name = "shank"
mass = 3.5
length = 0.43
[[geometry.links]]
name = "foot"
{foot}
{stoppers}
[initial]
state = [-0.5, -0.5, 1.0, 0.0, 0.0, 0.0]
"""
FOOT = "mass = 1.0\nlength = 0.25"
KNEE = """[[stoppers]]
name = "knee"
joint = "shank"
side = "upper"
angle = 0.0
chi = 0.8
"""
ANKLE = """[[stoppers]]
name = "ankle"
joint = "foot"
side = "lower"
angle = 0.7
c = 10.0
"""


def _parse(top="", foot=FOOT, stoppers=KNEE + ANKLE):
    return scene.parse(BASE.format(top=top, foot=foot, stoppers=stoppers), "c3.toml")


def test_a_chain_reads_its_links_stoppers_and_names():
    sc = _parse('free = ["knee.chi", "ankle.k", "m3"]\ninputs = ["thigh", "foot"]')
    assert not sc.legacy and sc.n == 3 and [lk.name for lk in sc.chain.links] == ["thigh", "shank", "foot"]
    thigh = sc.chain.links[0]
    assert thigh.com == pytest.approx(0.225) and thigh.inertia == pytest.approx(7 * 0.45**2 / 12)
    knee, ankle = sc.stoppers
    assert (knee.joint, knee.side, knee.damping) == (1, "upper", "xi")
    assert (ankle.joint, ankle.side, ankle.damping, ankle.c) == (2, "lower", "c", 10.0)
    assert sc.free == ("knee.chi", "ankle.k", "m3") and sc.input_joints == (0, 2)
    # the functions take the knee's damping ratio for its chi
    assert [s.name for s in model.free_symbols_of(sc)] == ["knee.xi", "ankle.k", "m3"]


def test_one_stopper_keeps_the_bare_names():
    sc = _parse('free = ["chi", "k"]', stoppers=KNEE)
    assert sc.free == ("knee.chi", "knee.k")
    with pytest.raises(scene.SceneError, match="free"):
        _parse('free = ["chi"]')                          # two stoppers: whose chi?


def test_parts_give_mass_centre_and_inertia_by_the_parallel_axis_theorem():
    sc = _parse(foot='length = 0.25\nparts = [{ kind = "rod", mass = 0.8, start = 0.0, end = 0.25 }, '
                     '{ kind = "point", mass = 0.2, at = 0.25 }, { kind = "cylinder", mass = 0.5, start = 0.05, '
                     'end = 0.15, radius = 0.04 }]')
    foot = sc.chain.links[2]
    parts = [(0.8, 0.125, 0.8 * 0.25**2 / 12), (0.2, 0.25, 0.0), (0.5, 0.10, 0.5 * (3 * 0.04**2 + 0.1**2) / 12)]
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(j + m * (c - com) ** 2 for m, c, j in parts)
    assert foot.mass == pytest.approx(mass) and foot.com == pytest.approx(com)
    assert foot.inertia == pytest.approx(inertia, rel=1e-14)
    assert Link.from_parts((Part("point", 1.0, 0.3, 0.3),), 0.3).inertia == 0.0


@pytest.mark.parametrize("kwargs, words", [
    ({"stoppers": KNEE.replace('joint = "shank"', 'joint = "tibia"')},
     ["stoppers[0].joint = 'tibia'", "thigh, shank, foot"]),
    ({"stoppers": KNEE + KNEE.replace('"knee"', '"knee2"')},
     ["joint = 'shank', side = 'upper'", "one stopper per joint"]),
    ({"stoppers": KNEE + KNEE}, ["stoppers[1].name = 'knee'", "its own name"]),
    ({"stoppers": KNEE.replace('side = "upper"', 'side = "up"')}, ["stoppers[0].side = 'up'", "upper", "lower"]),
    ({"stoppers": KNEE.replace("chi = 0.8", "chi = 0.8\nc = 3.0")}, ["stoppers[0].chi", "not both"]),
    ({"stoppers": KNEE.replace("chi = 0.8", "")}, ["'knee' needs 'c' or 'chi'"]),
    ({"stoppers": KNEE.replace("chi = 0.8", "chi = 1.5")}, ["stoppers[0].chi = 1.5", "0 < chi <= 1"]),
    ({"stoppers": KNEE.replace("angle = 0.0", "angle = 4.0")}, ["stoppers[0].angle = 4.0", "-pi < angle <= pi"]),
    ({"stoppers": KNEE.replace('name = "knee"', 'name = "knee-1"')}, ["stoppers[0].name", "letters, digits"]),
    ({"stoppers": ANKLE + ANKLE.replace('"ankle"', '"dorsi"').replace('"lower"', '"upper"')},
     ["lower limit below the upper one"]),
    ({"stoppers": KNEE.replace('"knee"', '"contact"')}, ["would emit the function 'contact_torque'"]),
    # the stoppers are read before the free list that names them: their own key is blamed, not free
    ({"top": 'free = ["knee.k"]', "stoppers": KNEE.replace('name = "knee"\n', "")}, ["stoppers[0].name: missing"]),
    ({"top": 'free = ["knee.k"]', "stoppers": KNEE.replace('name = "knee"', "name = 3")}, ["stoppers[0].name = 3"]),
    ({"top": 'free = ["knee.k"]', "stoppers": KNEE.replace("[[stoppers]]", "[stoppers]")},
     ["stoppers = {", "an array of tables ([[stoppers]])"]),
    ({"stoppers": KNEE.replace('joint = "shank"\n', "")}, ["stoppers[0].joint: missing; allowed: a string"]),
    ({"stoppers": KNEE.replace('"knee"', '"step_effective"')}, ["would emit the function 'step_effective_inertia'"]),
    ({"stoppers": KNEE + ANKLE.replace('"ankle"', '"f32_knee"')}, ["would emit the function 'f32_knee_gap'"]),
    ({"foot": "mass = 1.0\nlength = 0.0"}, ["geometry.links[2].length = 0.0", "length > 0"]),
    ({"foot": "mass = 1.0\nlength = 0.25\ncom = 0.3"}, ["geometry.links[2].com = 0.3", "0 <= com <= length"]),
    ({"foot": 'length = 0.25\nmass = 1.0\nparts = [{ kind = "point", mass = 0.2, at = 0.1 }]'},
     ["geometry.links[2].mass", "either parts or mass"]),
    ({"foot": 'length = 0.25\nparts = [{ kind = "point", mass = 0.2, at = 0.3 }]'},
     ["parts[0].at = 0.3", "0 <= at <= length"]),
    ({"foot": 'length = 0.25\nparts = [{ kind = "disc", mass = 0.2, at = 0.1 }]'}, ["parts[0].kind = 'disc'"]),
    ({"foot": "length = 0.25\nparts = []"}, ["geometry.links[2].parts = []", "at least one part"]),
    ({"foot": 'length = 0.25\nparts = [{ kind = "point", mass = 0.2, start = 0.1 }]'}, ["parts[0].start", "'at'"]),
    ({"top": 'free = ["knee.c"]'}, ["free has knee.c but the stopper gives", "chi"]),
    ({"top": 'free = ["knee.k", "knee.q"]'}, ["free"]),
    ({"top": 'inputs = ["hip"]'}, ["inputs", "thigh, shank, foot"]),
    ({"top": 'outputs = ["knee_angle"]'}, ["knee_angle", "joint_angles"]),
    ({"top": "[contact]\nk = 1.0"}, ["contact", "[[stoppers]]"]),
])
def test_bad_chains_are_refused_naming_the_key(kwargs, words):
    if "top" in kwargs and "targets" in kwargs["top"]:
        text = BASE.replace('targets = ["casadi"]\n', "").format(top="", foot=FOOT, stoppers=KNEE + ANKLE)
        text = kwargs["top"].split("\n")[0] + "\n" + text + "\n".join(kwargs["top"].split("\n")[1:]) + "\n"
        with pytest.raises(scene.SceneError) as info:
            scene.parse(text, "c3.toml")
    else:
        with pytest.raises(scene.SceneError) as info:
            _parse(**kwargs)
    for w in words:
        assert w in str(info.value), str(info.value)


def test_a_start_inside_a_stopper_is_refused_naming_it():
    text = BASE.format(top="", foot=FOOT, stoppers=KNEE + ANKLE).replace(
        "state = [-0.5, -0.5, 1.0, 0.0, 0.0, 0.0]", "state = [-0.5, -0.4, 1.0, 0.0, 0.0, 0.0]")
    with pytest.raises(scene.SceneError, match=r"0\.1 rad inside the knee stopper"):
        scene.parse(text, "c3.toml")
    with pytest.raises(scene.SceneError, match="initial.state"):
        scene.parse(text.replace("state = [-0.5, -0.4, 1.0, 0.0, 0.0, 0.0]", "state = [0.0, 0.0]"), "c3.toml")


def test_too_many_links_and_a_singular_chain_are_refused():
    link = '[[geometry.links]]\nname = "l{i}"\nmass = 1.0\nlength = 0.1\n'
    text = 'name = "long"\n[geometry]\n' + "".join(link.format(i=i) for i in range(scene.MAX_LINKS + 1))
    with pytest.raises(scene.SceneError, match=f"at most {scene.MAX_LINKS} links"):
        scene.parse(text, "long.toml")
    # a point mass at the joint of the last link: it has no inertia about its own joint
    with pytest.raises(scene.SceneError, match=r"geometry.links\[2\] \('foot'\).*singular"):
        _parse(foot="mass = 1.0\nlength = 0.25\ncom = 0.0\ninertia = 0.0")


def test_the_c_steps_names_are_reserved():
    """Every name the C step's header and source declare after the scene's prefix is in scene.STEP_NAMES (which a
    stopper's functions may not take: <scene>_step_effective_inertia is both a stopper's and the step's)."""
    import re

    step = "".join((emit.TEMPLATES / f"step.{ext}.jinja").read_text() for ext in ("h", "c"))
    declared = set(re.findall(r"\{\{ *prefix *\}\}_([A-Za-z_]+)", step))
    assert declared and declared <= set(scene.STEP_NAMES)
