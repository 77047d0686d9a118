"""Untrusted scene text (issue 14 item 5): every string of a scene that reaches generated code is validated
or escaped for its target language; degenerate geometry is refused at scene validation."""

import importlib.util
import json
import shutil
import subprocess

import pytest

from selfimpact import cli
from selfimpact.derive import emit, scene

from .conftest import STRICT

#: no stopper: rendering takes a fraction of a second, and the description still reaches the
#: Python module's docstring and the C header's comment
FREE = """name = {name}
description = {description}
targets = ["casadi", "c"]
[geometry]
upper = {{ mass = 0.1, length = 0.1 }}
lower = {{ mass = 0.1, length = 0.1 }}
[contact]
stopper = false
"""

PAYLOAD = 'import pathlib; pathlib.Path("PWNED").write_text("x")'
HOSTILE = [
    ("double quotes", 'say "hi" ""'),
    ("triple quotes", f'"""\n{PAYLOAD}\n"""'),
    ("triple quotes at the end", 'ends in a quote"""'),
    ("single triple quotes", "'''\n" + PAYLOAD + "\n'''"),
    ("comment terminator", f"*/ int pwned = 1; /* {PAYLOAD}"),
    ("nested comment opener", "/* /* */ */ */*/"),
    ("backslashes", "C:\\temp\\ and a final backslash \\"),
    ("named escape", "\\N{BULLET} \\N{NO SUCH NAME} \\x4 \\u12"),
    ("newlines", f"line one\n{PAYLOAD}\n#endif\n*/\n#define X"),
    ("non-ASCII", "Kniegelenk: χ = 0.8, θ₂ − θ₁ ≥ φₛ, 膝, emoji 🦵"),
    ("trigraph and line splice", "??/\nsplice \\\n#include <stdio.h>"),
    ("tabs", "a\tb"),
    ("long", "x" * scene.DESCRIPTION_MAX),
]


def _toml(name: str, description: str) -> str:
    # TOML basic strings take JSON's escapes, but not its surrogate pairs: non-ASCII stays as it is
    return FREE.format(name=json.dumps(name, ensure_ascii=False),
                       description=json.dumps(description, ensure_ascii=False))


@pytest.mark.parametrize("label, text", HOSTILE, ids=[h[0] for h in HOSTILE])
def test_hostile_descriptions_are_inert_in_python_and_c(tmp_path, monkeypatch, label, text):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "hostile.toml"
    path.write_text(_toml("hostile", text))
    sc = scene.load(path)
    assert sc.description == text
    folder = emit.write(sc, tmp_path / "gen")
    module_path = folder / "hostile_casadi.py"
    spec = importlib.util.spec_from_file_location("hostile_mod", module_path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)           # imports: no syntax error, nothing executed
    assert module.__doc__.startswith(text + "\n\n")   # the docstring reads back as the scene's text
    assert set(module.build()) >= {"ode", "mass_matrix"}
    assert not (tmp_path / "PWNED").exists()
    public = {n for n in vars(module) if not n.startswith("_")}
    assert public == {"ca", "SCENE", "STATE", "INPUTS", "PARAMETERS", "BAKED", "NOMINAL", "CONTACT_BLOCKS",
                      "INITIAL_STATE", "T_END", "NQ", "NX", "CONTACTS", "OUTPUTS", "SIGNATURES", "build", "LINKS"}
    header = (folder / "hostile.h").read_text()
    comment = header[:header.index("*/")]        # the first comment ends after the description
    assert "#ifndef SELFIMPACT_HOSTILE_H" not in comment
    assert "#ifndef SELFIMPACT_HOSTILE_H" in header[header.index("*/"):]
    json.loads((folder / "manifest.json").read_text())
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    done = subprocess.run([cc, "-std=c99", "-fsyntax-only", *STRICT, "-I", str(folder), str(folder / "hostile.c")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    # the preprocessed header defines nothing beyond the generated model's own macros
    done = subprocess.run([cc, "-std=c99", "-E", "-dM", str(folder / "hostile.h")], capture_output=True, text=True)
    defined = {line.split()[1] for line in done.stdout.splitlines() if line.startswith("#define ")}
    assert {n for n in defined if "HOSTILE" in n} == {"SELFIMPACT_HOSTILE_H", "HOSTILE_NX", "HOSTILE_NU",
                                                       "HOSTILE_NP", "HOSTILE_NQ"}
    assert not {"X", "pwned"} & defined


BAD_TEXT = [
    ("NUL in description", "hostile", "a\0b", "description", "control character '\\x00'"),
    ("carriage return", "hostile", "a\rb", "description", "control character '\\r'"),
    ("escape sequence", "hostile", "a\x1b[2Jb", "description", "control character '\\x1b'"),
    ("C1 control", "hostile", "a\x85b", "description", "control character '\\x85'"),
    ("line separator", "hostile", "a\u2028b", "description", "control character '\\u2028'"),
    ("too long", "hostile", "x" * (scene.DESCRIPTION_MAX + 1), "description", f"at most {scene.DESCRIPTION_MAX}"),
    ("quote in name", 'a"b', "", "name", "ASCII letters"),
    ("comment in name", "a*/b", "", "name", "ASCII letters"),
    ("newline in name", "a\nb", "", "name", "ASCII letters"),
    ("NUL in name", "a\0b", "", "name", "ASCII letters"),
    ("non-ASCII name", "kné", "", "name", "ASCII letters"),
    ("non-ASCII digit", "a٣", "", "name", "ASCII letters"),
    ("very long name", "a" * (scene.NAME_MAX + 1), "", "name", f"at most {scene.NAME_MAX} characters"),
    ("leading digit", "1leg", "", "name", "starting with a letter"),
    ("dots", "..", "", "name", "ASCII letters"),
    ("slash", "a/b", "", "name", "ASCII letters"),
]


@pytest.mark.parametrize("label, name, description, key, allowed", BAD_TEXT, ids=[b[0] for b in BAD_TEXT])
def test_bad_text_is_refused_with_file_key_and_allowed(tmp_path, capsys, label, name, description, key, allowed):
    path = tmp_path / "bad.toml"
    path.write_text(_toml(name, description))
    with pytest.raises(scene.SceneError) as err:
        scene.load(path)
    message = str(err.value)
    assert message.startswith(f"bad.toml: {key} = ") and allowed in message
    assert len(message) < 400   # a long value is clipped in the message
    assert cli.main(["generate", str(path), "--out", str(tmp_path / "gen")]) == 2
    stderr = capsys.readouterr().err
    assert "Traceback" not in stderr and f"{key} = " in stderr
    assert not (tmp_path / "gen").exists()


def test_a_name_of_the_longest_allowed_length_generates(tmp_path):
    name = "a" * scene.NAME_MAX
    path = tmp_path / "long.toml"
    path.write_text(_toml(name, ""))
    folder = emit.write(scene.load(path), tmp_path / "gen")
    assert (folder / f"{name}_casadi.py").is_file()


GEOMETRY = """name = "degenerate"
targets = ["casadi"]
[geometry]
upper = {upper}
lower = {lower}
stopper_angle = {phi}
[contact]
k = 1e12
chi = 0.8
"""

DEGENERATE = [
    ("lower link without inertia about the knee", "{ mass = 0.1, length = 0.1 }",
     "{ mass = 0.1, length = 0.1, com = 0.0, inertia = 0.0 }", 0.0,
     "geometry.lower.inertia = 0.0 with geometry.lower.com = 0.0", "lower.inertia > 0 kg m^2 or lower.com > 0 m"),
    ("one point mass on two links", "{ mass = 0.1, length = 0.1, com = 0.0, inertia = 0.0 }",
     "{ mass = 0.1, length = 0.1, com = 0.1, inertia = 0.0 }", 0.0,
     "geometry.upper.inertia = 0.0, geometry.upper.com = 0.0, geometry.lower.inertia = 0.0", "allowed >= 1e-12"),
    ("the same with the stopper elsewhere", "{ mass = 0.1, length = 0.1, com = 0.0, inertia = 0.0 }",
     "{ mass = 0.1, length = 0.1, com = 0.05, inertia = 0.0 }", 1.0,
     "mass matrix is singular with the links aligned", "upper.inertia > 0 or upper.com > 0"),
    ("underflow", "{ mass = 1e-200, length = 1e-100 }", "{ mass = 1e-200, length = 1e-100 }", 0.0,
     "geometry.lower.inertia", "finite positive"),
    ("overflow of the default inertia", "{ mass = 1e300, length = 1e300 }", "{ mass = 1e300, length = 1e300 }",
     0.0, "geometry.upper.inertia = inf", "overflows; allowed: a finite inertia"),
    ("overflow", "{ mass = 1e300, length = 1e5, inertia = 1.0 }", "{ mass = 1e300, length = 1e5, inertia = 1.0 }",
     0.0, "geometry.lower.inertia = 1.0", "finite positive"),
]


@pytest.mark.parametrize("label, upper, lower, phi, says, allowed", DEGENERATE, ids=[d[0] for d in DEGENERATE])
def test_degenerate_geometry_is_refused_at_validation(tmp_path, capsys, label, upper, lower, phi, says, allowed):
    path = tmp_path / "degenerate.toml"
    path.write_text(GEOMETRY.format(upper=upper, lower=lower, phi=phi))
    with pytest.raises(scene.SceneError) as err:
        scene.load(path)
    assert str(err.value).startswith("degenerate.toml: ") and says in str(err.value) and allowed in str(err.value)
    assert cli.main(["generate", str(path), "--out", str(tmp_path / "gen")]) == 2
    assert cli.main(["restitution", "--scene", str(path)]) == 2
    err_text = capsys.readouterr().err
    assert "Traceback" not in err_text and says in err_text
    assert not (tmp_path / "gen").exists()


@pytest.mark.filterwarnings("ignore::selfimpact.derive.scene.SceneWarning")
def test_nearly_degenerate_but_regular_geometry_is_accepted():
    """Point masses at the link ends (the stress suite's case) and a point mass at the knee on a massive
    upper link are regular: det M > 0 at every knee angle."""
    for upper, lower in (("{ mass = 0.1, length = 0.1, com = 0.1, inertia = 0.0 }",
                          "{ mass = 0.1, length = 0.1, com = 0.1, inertia = 0.0 }"),
                         ("{ mass = 0.1, length = 0.1 }", "{ mass = 0.1, length = 0.1, com = 0.0, inertia = 1e-9 }")):
        sc = scene.parse(GEOMETRY.format(upper=upper, lower=lower, phi=0.0))
        assert sc.geometry.lower.inertia in (0.0, 1e-9)
