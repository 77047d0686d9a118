"""generate --check, the round trip on a changed geometry, and bad scene files."""

import shutil

import pytest

from selfimpact import cli
from selfimpact.derive import emit, scene

PAPER = (scene.SCENES_DIR / "paper-elastic.toml").read_text()


def test_committed_generated_is_current():
    for name in scene.shipped():
        assert emit.stale(scene.load(name)) == [], name


def test_round_trip_changed_geometry_is_noticed(tmp_path):
    """Regenerate from a changed geometry: the outputs change, and --check on the old files fails."""
    src = tmp_path / "paper-elastic.toml"
    src.write_text(PAPER)
    sc = scene.load(src)
    emit.write(sc, tmp_path / "gen")
    assert emit.stale(sc, tmp_path / "gen") == []
    changed = tmp_path / "changed" / "paper-elastic.toml"
    changed.parent.mkdir()
    changed.write_text(PAPER.replace("lower = { mass = 0.1, length = 0.1 }", "lower = { mass = 0.2, length = 0.1 }"))
    sc2 = scene.load(changed)
    diffs = emit.stale(sc2, tmp_path / "gen")
    assert diffs and any("0.2" in d for d in diffs)
    before = emit.render(sc)["paper_elastic.c"]
    after = emit.render(sc2)["paper_elastic.c"]
    assert before != after


def test_cli_check_fails_on_a_stale_file(tmp_path, monkeypatch, capsys):
    copy = tmp_path / "generated"
    shutil.copytree(emit.GENERATED, copy)
    (copy / "paper" / "paper.c").write_text("/* edited by hand */\n")
    monkeypatch.setattr(emit, "GENERATED", copy)
    monkeypatch.setattr(emit, "stale", lambda sc, out_root=copy, _f=emit.stale: _f(sc, out_root))
    assert cli.main(["generate", "--check", "paper"]) == 1
    assert "edited by hand" in capsys.readouterr().out


BASE = """name = "t"
free = []
[geometry]
upper = { mass = 0.1, length = 0.1 }
lower = { mass = 0.1, length = 0.1 }
[contact]
k = 1e12
chi = 0.8
"""


def _bad(replace_from, replace_to):
    return BASE.replace(replace_from, replace_to)


BAD_SCENES = [
    ("not toml", "name = ", "not valid TOML"),
    ("unknown top key", "colour = 'red'\n" + BASE, "unknown key 'colour'"),
    ("unknown contact key", _bad("k = 1e12", "k = 1e12\nstiff = 1"), "unknown key 'contact.stiff'"),
    ("unknown link key", _bad("upper = { mass = 0.1, length = 0.1 }",
                              "upper = { mass = 0.1, length = 0.1, colour = 1 }"), "geometry.upper.colour"),
    ("chi above 1", _bad("chi = 0.8", "chi = 1.5"), "contact.chi = 1.5"),
    ("chi zero", _bad("chi = 0.8", "chi = 0.0"), "chi = 0 needs infinite damping"),
    ("k zero", _bad("k = 1e12", "k = 0"), "contact.k = 0: allowed: k > 0"),
    ("k negative", _bad("k = 1e12", "k = -1e3"), "contact.k = -1000.0"),
    ("r zero", _bad("k = 1e12", "k = 1e12\nr = 0.0"), "contact.r = 0.0"),
    ("negative mass", _bad("upper = { mass = 0.1", "upper = { mass = -0.1"), "geometry.upper.mass = -0.1"),
    ("nan mass", _bad("upper = { mass = 0.1", "upper = { mass = nan"), "geometry.upper.mass = nan"),
    ("inf length", _bad("lower = { mass = 0.1, length = 0.1", "lower = { mass = 0.1, length = inf"),
     "geometry.lower.length = inf"),
    ("com outside", _bad("upper = { mass = 0.1, length = 0.1 }", "upper = { mass = 0.1, length = 0.1, com = 0.2 }"),
     "0 <= com <= length"),
    ("unknown free parameter", _bad("free = []", "free = ['q9']"), "free = 'q9'"),
    ("mass as string", _bad("upper = { mass = 0.1", "upper = { mass = 'heavy'"), "geometry.upper.mass = 'heavy'"),
    ("both c and chi", _bad("chi = 0.8", "chi = 0.8\nc = 3.0"), "either contact.c or contact.chi"),
    ("contact free without stopper",
     _bad("k = 1e12\nchi = 0.8", "stopper = false").replace("free = []", "free = ['k']"),
     "no contact parameter when contact.stopper = false"),
    ("bad target", BASE.replace("free = []", "free = []\ntargets = ['fortran']"), "targets = 'fortran'"),
    ("bad output", BASE.replace("free = []", "free = []\noutputs = ['heat']"), "outputs = 'heat'"),
    ("bad initial state", BASE + "[initial]\nstate = [1, 2]\n", "initial.state"),
    ("t_end negative", BASE + "[initial]\nt_end = -1.0\n", "initial.t_end = -1.0"),
    ("missing geometry", "name = 't'\n[contact]\nchi = 0.5\n", "missing table 'geometry'"),
    ("bad name", BASE.replace('name = "t"', 'name = "9 lives"'), "name = '9 lives'"),
    ("stopper angle out of range", _bad("[contact]", "stopper_angle = 4.0\n[contact]"), "geometry.stopper_angle = 4.0"),
    ("damping unset", _bad("chi = 0.8\n", ""), "contact needs 'c' or 'chi'"),
    ("unknown c type", BASE.replace("free = []", "free = []\nc_types = ['half']"),
     "c_types = 'half': allowed: double, float"),
    ("c types empty", BASE.replace("free = []", "free = []\nc_types = []"), "c_types = []: allowed: at least one"),
    ("c types twice", BASE.replace("free = []", "free = []\nc_types = ['float', 'float']"), "each entry once"),
    ("c types not a list", BASE.replace("free = []", "free = []\nc_types = 'float'"), "c_types = 'float'"),
    ("c types without c", BASE.replace("free = []", "free = []\ntargets = ['casadi']\nc_types = ['float']"),
     "allowed only when 'c' is among the targets"),
]


@pytest.mark.parametrize("label, text, message", BAD_SCENES, ids=[b[0] for b in BAD_SCENES])
def test_bad_scene_is_rejected_and_nothing_is_written(tmp_path, label, text, message):
    path = tmp_path / "t.toml"
    path.write_text(text)
    out = tmp_path / "gen"
    with pytest.raises(scene.SceneError) as err:
        emit.write(scene.load(path), out)
    assert message in str(err.value) and "t.toml" in str(err.value)
    assert not out.exists()


def test_cli_rejects_bad_scene_with_exit_code_2(tmp_path, capsys):
    path = tmp_path / "t.toml"
    path.write_text(_bad("chi = 0.8", "chi = 1.5"))
    assert cli.main(["generate", str(path)]) == 2
    assert "contact.chi = 1.5" in capsys.readouterr().err


def test_float_build_files_and_names():
    """c_types = ["double", "float"]: <ident>_f32.c/.h with <ident>_f32_<quantity> and <IDENT>_F32_ macros,
    float everywhere, f-suffixed literals and math functions; the manifest lists both builds."""
    import json
    import re

    files = emit.render(scene.load("paper"))
    manifest = json.loads(files["manifest.json"])
    assert manifest["c_types"] == ["double", "float"]
    assert manifest["c_builds"]["float"] == {"source": "paper_f32.c", "header": "paper_f32.h", "prefix": "paper_f32",
                                             "macro": "PAPER_F32", "scalar": "float"}
    src, hdr = files["paper_f32.c"], files["paper_f32.h"]
    assert "double" not in src and "double" not in hdr.split("*/", 1)[1]
    assert "void paper_f32_ode(const float x[4], const float p[3], float xdot[4])" in src
    assert "#define PAPER_F32_NP 3" in hdr and "SELFIMPACT_PAPER_F32_H" in hdr
    body = src.split("*/", 1)[1]
    assert not re.search(r"\b(sin|cos|tanh|sqrt|exp|fabs|pow)\(", body)  # only the f variants
    assert "tanhf(" in body and "cosf(" in body
    literals = re.findall(r"(?<![\w.\[])(\d+\.\d*(?:e[+-]?\d+)?|\d+e[+-]?\d+)(f?)(?![\w.\]])", body)
    assert literals and all(suffix == "f" for _, suffix in literals), [lit for lit in literals if not lit[1]][:5]
    assert "paper_f32.c" not in emit.render(scene.load("paper-elastic")).get("manifest.json", "")


def test_stated_versions_are_the_installed_distributions():
    """The versions the files state (the modules' ``__version__``) are those of the installed distributions."""
    from importlib import metadata

    assert emit.tool_version() == metadata.version("selfimpact")
    assert emit.tool_versions() == {name: metadata.version(name) for name in ("sympy", "jinja2")}


def test_header_states_hash_and_version_and_is_cplusplus_safe():
    for name in scene.shipped():
        sc = scene.load(name)
        files = emit.render(sc)
        for fname, text in files.items():
            if fname.endswith(".h"):
                assert f"input sha256 {emit.input_hash(sc)}; selfimpact {emit.tool_version()}" in text, fname
                assert '#ifdef __cplusplus\nextern "C" {\n#endif' in text, fname
