"""What a scene does not need is left out, measurably."""

import re

import pytest

from selfimpact.derive import emit, model, scene

from .conftest import GENERATED


def _ops(name):
    return emit.operation_counts(scene.load(name))


def test_pruned_scenes_are_strictly_smaller_than_the_full_one(tmp_path):
    full = _ops("paper")["c"]["ode"]
    elastic = _ops("paper-elastic")["c"]["ode"]
    assert elastic < full  # c = 0: no damping; parameters baked
    # the same baked geometry without a stopper: every contact term gone
    text = (scene.SCENES_DIR / "paper-elastic.toml").read_text()
    path = tmp_path / "nostop.toml"
    path.write_text(text.replace('name = "paper-elastic"', 'name = "nostop"')
                    .replace("k = 1e12\nchi = 1.0\nr = 1e10", "stopper = false"))
    nostop = emit.operation_counts(scene.load(path))["c"]["ode"]
    assert nostop < elastic


def test_elastic_scene_drops_damping_but_keeps_the_adhesion_cut():
    # the cut also removes the switch's adhesive leak across an open gap (see model.contact_blocks)
    sc = scene.load("paper-elastic")
    blocks = model.contact_blocks(sc)
    assert blocks.stopper and blocks.switch and not blocks.damping and blocks.adhesion_cut
    c_text = (GENERATED / "paper-elastic" / "paper_elastic.c").read_text()
    elastic_ode = c_text.split("void paper_elastic_ode(")[1].split("}")[0]
    assert elastic_ode.count("tanh(") == 2  # U(delta) and U(k delta)
    assert "delta_rate" not in elastic_ode  # no damping term
    with pytest.warns(scene.SceneWarning, match="adhesive torque"):
        sc_nocut = scene.parse(scene.SCENES_DIR.joinpath("paper-elastic.toml").read_text()
                               .replace("r = 1e10", "r = 1e10\nadhesion_cut = false"))
    assert not model.contact_blocks(sc_nocut).adhesion_cut
    paper_text = (GENERATED / "paper" / "paper.c").read_text()
    ode_body = paper_text.split("void paper_ode(")[1].split("}")[0]
    assert ode_body.count("tanh(") == 2  # switch and adhesion cut


def test_free_scene_has_no_contact_terms():
    text = (GENERATED / "free" / "free.c").read_text()
    assert "tanh" not in text and "restitution" not in text


def test_outputs_and_jacobians_only_when_asked():
    elastic = (GENERATED / "paper-elastic" / "paper_elastic.h").read_text()
    assert "angular_momentum" in elastic and "ode_jac" not in elastic
    embedded = (GENERATED / "embedded" / "embedded.h").read_text()
    assert "embedded_ode_jac" in embedded and "angular_momentum" not in embedded
    assert not (GENERATED / "embedded" / "embedded_casadi.py").exists()  # C only


def test_baked_parameters_are_constant_folded():
    text = (GENERATED / "paper-elastic" / "paper_elastic.c").read_text()
    assert not re.search(r"\bp\[", text)  # nothing free (the argument p, not e.g. gap[)
    assert "PAPER_ELASTIC_NP 0" in (GENERATED / "paper-elastic" / "paper_elastic.h").read_text()
