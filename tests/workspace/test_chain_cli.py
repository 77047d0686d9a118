"""The command line on chains: restitution at a configuration (against the emitted inertia), simulate with a
stopper's dotted settings and a state per link, and their refusals (exit 2, the key named, no traceback)."""

import json

import numpy as np
import pytest

from selfimpact.cli import main
from selfimpact.runtime import Model


def _run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:          # argparse's own refusal of a value its type rejects: exit 2, no traceback
        code = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


@pytest.mark.parametrize("at", [[-0.6, -0.6, 0.9708], [0.3, 0.1, 1.9]])
def test_restitution_at_a_configuration_is_the_emitted_inertia(at, capsys):
    code, out, _ = _run(["restitution", "--scene", "leg3", "--stopper", "knee", "--at", ",".join(map(str, at)),
                         "--json"], capsys)
    assert code == 0
    rep = json.loads(out)
    m = Model.load("leg3")
    (knee,) = [c for c in m.contacts(m.parameters()) if c.name == "knee"]
    x = np.array(at + [0.0, 0.0, 0.0])
    # the scene reader's numeric M (pure Python) against the generated <stopper>_inertia
    assert rep["inertia"] == pytest.approx(knee.inertia(x), rel=1e-13)
    assert rep["chi"] == pytest.approx(0.8, abs=1e-12) and rep["at"] == at and rep["stopper"] == "knee"
    assert rep["c"] == pytest.approx(2 * rep["xi"] * np.sqrt(1e12 * rep["inertia"]), rel=1e-14)


def test_the_paper_knee_on_and_off_its_stopper(capsys):
    code, out, _ = _run(["restitution", "--scene", "paper", "--json"], capsys)
    on = json.loads(out)
    assert code == 0 and on["inertia"] == pytest.approx(7.291666666666669e-05, rel=1e-14)   # eq 20
    code, out, _ = _run(["restitution", "--scene", "paper", "--at", "0.3,0.3", "--json"], capsys)
    assert code == 0 and json.loads(out)["inertia"] == pytest.approx(on["inertia"], rel=1e-14)   # on the stopper
    code, out, _ = _run(["restitution", "--scene", "paper", "--at", "0.3,-0.5", "--json"], capsys)
    assert json.loads(out)["inertia"] > on["inertia"]            # a bent knee: the links share less motion


@pytest.mark.parametrize("argv, words", [
    (["restitution", "--scene", "leg3"], ["--stopper", "several stoppers", "knee"]),
    (["restitution", "--scene", "leg3", "--stopper", "elbow"], ["--stopper 'elbow'", "hip_flexion, knee"]),
    (["restitution", "--scene", "leg3", "--stopper", "knee", "--at", "0,0"], ["--at", "2 angles", "allowed 3"]),
    (["restitution", "--scene", "leg3", "--stopper", "knee", "--at", "0,nan,0"], ["--at"]),
    (["simulate", "leg3", "--x0", "0,0,0,0", "--no-progress"], ["--x0", "allowed 6", "thigh, shank, foot"]),
    (["simulate", "leg3", "--set", "knee.chi=1.5", "--no-progress"], ["knee.chi", "0 < chi <= 1"]),
    (["simulate", "leg3", "--set", "chi=0.5", "--no-progress"], ["'chi'", "knee.chi"]),
])
def test_chain_refusals_exit_2_naming_the_key(argv, words, capsys):
    code, _, err = _run(argv, capsys)
    assert code == 2
    for w in words:
        assert w in err, err


def test_simulate_a_chain_by_its_stoppers_names(capsys, tmp_path):
    code, out, _ = _run(["simulate", "leg3", "--set", "knee.chi=0.7", "--t-end", "0.6", "--no-progress",
                         "--csv", str(tmp_path / "r.csv")], capsys)
    assert code == 0
    assert "stopper knee (upper limit of the shank joint at 0 rad): k = 1e+12 N m/rad, chi = 0.7" in out
    assert "ankle_plantar:" in out and "checks: pass" in out
    header = (tmp_path / "r.csv").read_text().splitlines()[0]
    assert "theta3 [rad]" in header and "contact_torque_knee [N m]" in header and "joint_angle_foot [rad]" in header


def _folder(tmp_path, edit):
    """A copy of generated/leg3's manifest (all restitution reads of a folder), edited."""
    from selfimpact.derive import emit

    data = json.loads((emit.GENERATED / "leg3" / "manifest.json").read_text())
    edit(data)
    folder = tmp_path / "leg3"
    folder.mkdir()
    (folder / "manifest.json").write_text(json.dumps(data))
    return str(folder)


def _set(path, value):
    def edit(data):
        *keys, last = path
        for key in keys:
            data = data[key]
        data[last] = value
    return edit


@pytest.mark.parametrize("edit, words", [
    (_set(("links",), ["thigh", "shank"]), "links = ['thigh', 'shank']: allowed 3 names"),
    (_set(("contacts", 1, "joint"), -1), "contacts[1].joint = -1: allowed a joint index 0 .. 2"),
    (_set(("contacts", 1, "joint"), 7), "contacts[1].joint = 7: allowed a joint index 0 .. 2"),
    (_set(("contacts", 1, "side"), 3), "contacts[1].side = 3: allowed 'upper' or 'lower'"),
    (_set(("contacts", 1, "name"), "../../etc"), "contacts[1].name = '../../etc': allowed a stopper's name"),
    (_set(("contacts",), {"name": "knee"}), "contacts = {'name': 'knee'}: allowed a list of stoppers"),
    (_set(("contacts", 0), "knee"), "contacts[0] = 'knee': allowed an object describing a stopper"),
    (_set(("initial_state",), [0, 0]), "initial_state = [0, 0]: allowed 6 finite numbers"),
    (_set(("baked", "m2"), -1.0), "does not describe a geometry (shank.mass = -1"),
])
def test_a_generated_folders_broken_manifest_is_refused_by_key(tmp_path, edit, words, capsys):
    """What restitution reads of a folder's manifest is checked key by key (it is data a user may have edited):
    a wrong joint would silently pick another stopper's inertia (-1: the last joint), a short link list a
    shorter chain."""
    code, _, err = _run(["restitution", "--scene", _folder(tmp_path, edit), "--stopper", "knee"], capsys)
    assert code == 2 and words in err


def test_a_generated_chain_folder_with_a_baked_chi(tmp_path, capsys):
    """A chain's baked chi is stored as its damping ratio: restitution of the folder reads it back (chi 0.8)."""
    from selfimpact.derive import restitution

    def bake(data):
        data["baked"]["knee.xi"] = restitution.xi_for_chi(0.8)
        del data["nominal"]["knee.chi"]
    code, out, _ = _run(["restitution", "--scene", _folder(tmp_path, bake), "--stopper", "knee", "--json"], capsys)
    assert code == 0 and json.loads(out)["chi"] == pytest.approx(0.8, abs=1e-12)
