"""The workspace (issue 17 item 1): ``generate SCENE.toml`` writes beside the user, scene files are generated
on demand into a private per-user cache keyed by their content, and an external scene never replaces a
shipped scene's folder."""

import json
import os
import stat
import subprocess

import pytest

from selfimpact import cli
from selfimpact.derive import emit, scene
from selfimpact.runtime import model as runtime_model
from selfimpact.runtime.model import Model, SettingError

ROOT = emit.ROOT
LEG = ROOT / "scenes" / "examples" / "leg.toml"

#: no stopper: generated in well under a second
FREE = """name = "{name}"
description = "a free double pendulum for the workspace tests"
targets = {targets}
[geometry]
upper = {{ mass = 0.2, length = 0.3 }}
lower = {{ mass = 0.1, length = 0.2 }}
[contact]
stopper = false
[initial]
state = [0.5, 0.2, 0.0, 0.0]
t_end = 0.1
"""


def _scene(folder, name="mine", targets='["casadi"]'):
    path = folder / f"{name}.toml"
    path.write_text(FREE.format(name=name, targets=targets))
    return path


def _snapshot(folder):
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*") if "__pycache__" not in p.parts}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache" / "scenes"
    monkeypatch.setattr(runtime_model, "SCENE_CACHE", folder)
    return folder


def test_generate_a_scene_file_writes_beside_the_user(tmp_path, monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    path = _scene(tmp_path)
    monkeypatch.chdir(work)
    before = _snapshot(emit.GENERATED)
    assert cli.main(["generate", str(path)]) == 0
    assert capsys.readouterr().out.startswith(f"mine: wrote generated{os.sep}mine{os.sep} in ")
    assert sorted(p.name for p in (work / "generated" / "mine").iterdir()) == ["manifest.json", "mine_casadi.py"]
    assert _snapshot(emit.GENERATED) == before and not (emit.GENERATED / "mine").exists()
    assert cli.main(["generate", str(path), "--check"]) == 0   # --check compares with the same folder
    assert cli.main(["generate", str(path), "--out", str(tmp_path / "models")]) == 0
    assert (tmp_path / "models" / "mine" / "mine_casadi.py").is_file()
    m = Model.load(work / "generated" / "mine")
    assert m.scene == "mine" and m.initial_state.tolist() == [0.5, 0.2, 0.0, 0.0]


def test_shipped_scenes_still_go_to_the_toolkits_generated(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["generate", "--check", "paper-elastic", "free"]) == 0
    assert cli.main(["generate", "--check", str(ROOT / "scenes" / "free.toml")]) == 0
    assert not (tmp_path / "generated").exists()


def test_an_external_scene_never_replaces_a_shipped_scenes_folder(tmp_path, monkeypatch, capsys):
    path = _scene(tmp_path, "paper")
    before = _snapshot(emit.GENERATED / "paper")
    assert cli.main(["generate", str(path), "--out", str(emit.GENERATED)]) == 2
    err = capsys.readouterr().err
    assert "paper.toml: name = 'paper'" in err and "never replaced" in err and "--out DIR" in err
    with pytest.raises(scene.SceneError):
        emit.write(scene.load(path), emit.GENERATED)
    monkeypatch.chdir(tmp_path)      # by default it goes beside the user, whatever its name
    assert cli.main(["generate", str(path)]) == 0
    assert (tmp_path / "generated" / "paper" / "paper_casadi.py").is_file()
    assert _snapshot(emit.GENERATED / "paper") == before
    assert Model.load("paper").free == ("c", "k", "r")   # a bare name is still the shipped scene


def test_a_scene_file_is_generated_once_into_the_private_cache(tmp_path, cache, monkeypatch):
    path = _scene(tmp_path)
    m = Model.load(str(path))
    key = runtime_model.scene_key(path.read_bytes())
    assert len(key) == 32
    assert m.where == cache / key / "mine" / "mine_casadi.py"
    for folder in (cache, cache / key, cache.parent):
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700, folder
    assert (cache / key / "mine.toml").read_bytes() == path.read_bytes()   # what was generated
    assert not [p for p in cache.iterdir() if p.name.startswith(".")]      # no staging left

    def no_generation(*args, **kwargs):
        raise AssertionError("generated again")

    monkeypatch.setattr(subprocess, "run", no_generation)
    again = Model.load(path)                     # a Path works too; reused from the cache
    assert again.where == m.where
    path.write_text(path.read_text().replace("mass = 0.2", "mass = 0.25"))
    with pytest.raises(AssertionError, match="generated again"):  # new content, new key
        Model.load(path)


def test_a_bad_scene_file_is_refused_with_the_generators_message(tmp_path, cache, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(FREE.format(name="bad", targets='["casadi"]').replace("mass = 0.1", "mass = -1.0"))
    with pytest.raises(SettingError, match=r"bad.toml: geometry.lower.mass = -1.0: allowed: mass > 0 kg"):
        Model.load(path)
    assert cli.main(["simulate", str(path)]) == 2
    assert "geometry.lower.mass = -1.0" in capsys.readouterr().err
    assert not [p for p in cache.iterdir()]
    with pytest.raises(SettingError, match="cannot read it"):
        Model.load(tmp_path / "missing.toml")


def test_a_c_only_scene_file_says_so(tmp_path, cache):
    path = _scene(tmp_path, "conly", '["c"]')
    with pytest.raises(SettingError, match="targets do not include casadi") as err:
        Model.load(path)
    assert "conly" not in str(err.value).split("with a casadi target:")[1]


def test_simulate_lists_only_scenes_with_a_casadi_target(capsys):
    assert cli.main(["simulate", "embedded"]) == 2
    err = capsys.readouterr().err
    assert "a C-only scene" in err
    listed = err.split("generated scenes with a casadi target: ")[1].rstrip(")\n").split(", ")
    assert "embedded" not in listed and {"paper", "swing", "free"} <= set(listed)


def test_the_cache_must_be_private_and_ours(tmp_path, monkeypatch):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    monkeypatch.setattr(runtime_model, "SCENE_CACHE", link)
    with pytest.raises(SettingError, match="symbolic link"):
        runtime_model.scene_cache_dir()
    loose = tmp_path / "loose"
    loose.mkdir(mode=0o777)
    os.chmod(loose, 0o777)
    monkeypatch.setattr(runtime_model, "SCENE_CACHE", loose)
    assert stat.S_IMODE(runtime_model.scene_cache_dir().stat().st_mode) == 0o700
    monkeypatch.setattr(runtime_model, "SCENE_CACHE", None)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert runtime_model.scene_cache_dir() == tmp_path / "xdg" / "selfimpact" / "scenes"


def test_simulate_a_scene_file(tmp_path, cache, capsys):
    path = _scene(tmp_path)
    out = tmp_path / "run.npz"
    assert cli.main(["simulate", str(path), "--t-end", "0.05", "--out", str(out)]) == 0
    side = json.loads((tmp_path / "run.json").read_text())
    assert side["scene"] == "mine"


def _restitution(capsys, *argv):
    assert cli.main(["restitution", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_restitution_uses_the_scenes_k_and_chi(capsys):
    rep = _restitution(capsys, "--scene", str(LEG))
    assert rep["from_scene"] == ["k", "chi"]
    assert rep["k"] == 1e6 and rep["chi"] == pytest.approx(0.7, abs=1e-14)
    assert rep["inertia"] == pytest.approx(0.0705264, rel=1e-5)
    same = _restitution(capsys, "--k", "1e6", "--chi", "0.7", "--scene", str(LEG))
    assert same["from_scene"] == [] and same["c"] == pytest.approx(rep["c"], rel=1e-14)
    over = _restitution(capsys, "--scene", str(LEG), "--k", "4e6")
    assert over["from_scene"] == ["chi"] and over["c"] == pytest.approx(2 * rep["c"], rel=1e-12)
    damp = _restitution(capsys, "--scene", str(LEG), "--c", "10")
    assert damp["from_scene"] == ["k"] and damp["c"] == 10.0
    paper = _restitution(capsys, "--scene", "paper")
    assert paper["k"] == 1e12 and paper["chi"] == pytest.approx(0.8, abs=1e-14)
    from selfimpact.derive import geometry, restitution

    ref = restitution.report(geometry.paper_geometry(), 1e12, chi=0.8)
    assert paper["duration"] == pytest.approx(ref.duration, rel=1e-14) and paper["c"] == pytest.approx(ref.c, rel=1e-14)


def test_restitution_of_a_generated_folder_reads_its_manifest(tmp_path, capsys):
    rep = _restitution(capsys, "--scene", str(emit.GENERATED / "swing"))
    ref = _restitution(capsys, "--scene", "swing")
    assert rep["from_scene"] == ref["from_scene"] == ["k", "chi"]
    for key in ("inertia", "k", "c", "chi", "duration"):
        assert rep[key] == pytest.approx(ref[key], rel=1e-14), key


def test_restitution_needs_k_and_damping_without_a_scene(tmp_path, capsys):
    assert cli.main(["restitution", "--chi", "0.8"]) == 2
    assert "--k: required without --scene" in capsys.readouterr().err
    assert cli.main(["restitution", "--scene", "free"]) == 2
    assert "the scene has no stopper stiffness" in capsys.readouterr().err
    assert cli.main(["restitution", "--scene", str(tmp_path / "nothing")]) == 2
    assert "no generated folder" in capsys.readouterr().err


def test_a_scene_files_warnings_reach_the_caller(tmp_path, cache):
    """The generator's warning on a known trap (here: r = 1e9 is soft for k = 1e12) is not swallowed by
    the on-demand generation."""
    path = tmp_path / "elastic.toml"
    text = (ROOT / "scenes" / "paper-elastic.toml").read_text().replace('name = "paper-elastic"', 'name = "elastic"')
    path.write_text(text.replace('targets = ["casadi", "c"]', 'targets = ["casadi"]').replace("r = 1e10", "r = 1e9"))
    with pytest.warns(runtime_model.SceneFileWarning, match=r"elastic.toml: r = 1e\+09 is soft for k = 1e\+12"):
        m = Model.load(path)
    assert m.scene == "elastic" and m.free == ()


def test_generate_replaces_only_a_folder_it_wrote(tmp_path, capsys):
    """A folder in the way that the generator did not write (a user's files, a file, no manifest) is refused by
    name and left as it was; a generated folder is replaced whole (a file its manifest lists that the new
    generation does not write goes too; a file it does not list is a user's and refused by name, kept); two scenes
    of one call with the same name are refused before anything is written."""
    path = _scene(tmp_path)
    out = tmp_path / "out"
    (out / "mine").mkdir(parents=True)
    (out / "mine" / "thesis.txt").write_text("four years")
    assert cli.main(["generate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds what the generator did not write (no manifest.json)" in err and "Traceback" not in err
    assert (out / "mine" / "thesis.txt").read_text() == "four years"
    (out / "mine" / "thesis.txt").unlink()
    (out / "mine").rmdir()
    assert cli.main(["generate", str(path), "--out", str(out)]) == 0
    (out / "mine" / "mine_old.c").write_text("/* named like the generator's, but not in its manifest */")
    assert cli.main(["generate", str(path), "--out", str(out)]) == 2
    assert "(mine_old.c)" in capsys.readouterr().err and (out / "mine" / "mine_old.c").is_file()
    (out / "mine" / "mine_old.c").unlink()
    (tmp_path / "c").mkdir()
    with_c = _scene(tmp_path / "c", targets='["casadi", "c"]')
    assert cli.main(["generate", str(with_c), "--out", str(out)]) == 0
    assert {"mine.c", "mine.h"} <= {p.name for p in (out / "mine").iterdir()}
    assert cli.main(["generate", str(path), "--out", str(out)]) == 0      # casadi only: the old C files go
    assert sorted(p.name for p in (out / "mine").iterdir()) == ["manifest.json", "mine_casadi.py"]
    (out / "mine" / "notes.md").write_text("mine")
    assert cli.main(["generate", str(path), "--out", str(out)]) == 2
    assert "(notes.md)" in capsys.readouterr().err and (out / "mine" / "notes.md").is_file()
    twin = tmp_path / "twin"
    twin.mkdir()
    _scene(twin)
    assert cli.main(["generate", str(path), str(twin / "mine.toml"), "--out", str(tmp_path / "two")]) == 2
    assert "both are scene 'mine'" in capsys.readouterr().err and not (tmp_path / "two").exists()


def test_the_cache_key_follows_the_generator(tmp_path, monkeypatch):
    """An editable install whose derivation changed must not serve a scene file's code from the cache made by the
    older derivation: the key covers the derivation's and the templates' files (read as files), not only the
    version and the scene's bytes."""
    (tmp_path / "derive").mkdir()
    (tmp_path / "templates").mkdir()
    (tmp_path / "derive" / "lagrange.py").write_text("M = 1\n")
    (tmp_path / "templates" / "step.c.jinja").write_text("int x;\n")
    monkeypatch.setattr(runtime_model, "GENERATED", tmp_path / "generated")

    def key():
        runtime_model._generator_digest.cache_clear()
        return runtime_model.scene_key(b"name = 'mine'\n")

    try:
        first = key()
        assert key() == first                                      # deterministic
        (tmp_path / "derive" / "lagrange.py").write_text("M = 2\n")
        second = key()
        (tmp_path / "templates" / "step.c.jinja").write_text("int y;\n")
        third = key()
        (tmp_path / "derive" / "notes.txt").write_text("not code\n")  # neither a module nor a template
        assert len({first, second, third}) == 3 and key() == third
        assert runtime_model.scene_key(b"name = 'other'\n") != third
    finally:
        runtime_model._generator_digest.cache_clear()
