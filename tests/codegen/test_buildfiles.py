"""The build files beside a scene's generated C (derive/buildfiles.py): CMakeLists.txt and <scene>.mk.

Rendered by ``selfimpact generate SCENE --out DIR``, then used as a user would: a CMake project that
``add_subdirectory``s the scene's folder and links its targets, and a Makefile that ``include``s the snippet;
each builds a small C program that calls the model and the step and prints the results as hex floats (exact).

References, and why the tolerances:
- the model (``<prefix>_energy``, ``<prefix>_ode``) against SymPy lambdify of the derivation, in
  max|a - b| / max(1, max|b|) <= 1e-12 for double (as tests/codegen/test_cbuild.py: the same expressions,
  CSE'd in C and not in numpy; measured ~1e-16) and 1e-5 for float (its reasoning there: a few dozen float
  roundings on a dependency chain, measured ~3e-7);
- the step (``<prefix>_step``, ``<prefix>_step_energy``) against the Python side's build of the same source
  (runtime/cstep.py through runtime/cbuild.py, -std=c99 -O2): to 2 ulps of each value. Both are ISO C99
  builds of one file (no GNU extensions, so no fused multiply-add contraction, and no -ffast-math), so IEEE
  arithmetic gives the same bits whatever the optimisation level; measured: bitwise equal. The return code
  and the impact count must be equal.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from selfimpact import cli
from selfimpact.derive import emit, model, scene
from selfimpact.runtime.cstep import CStep

from .conftest import ROOT, reference

#: the state of the test calls: knee gap -1e-4 rad closing at 3 rad/s, so a 1 ms step has an impact in it
STATE = (-0.5, -0.5001, 0.0, 3.0)
H = 1e-3
INPUTS = (0.1, -0.05)                 # N m, when the scene has inputs
PARAMS = {"c": 2.0, "k": 1e6, "r": 1e8}   # a scene's free model parameters, by name (paper: c, k, r)
TOL = {"double": 1e-12, "float": 1e-5}
ULPS = 2


def _compiler() -> None:
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    """``selfimpact generate embedded paper --out DIR``: embedded has a double and a float build, a step for
    each and inputs; paper a double and a float build and steps without inputs, and free parameters."""
    folder = tmp_path_factory.mktemp("gen")
    assert cli.main(["generate", "embedded", "paper", "--out", str(folder)]) == 0
    return folder


# --- the files ---------------------------------------------------------------------------------------------

def test_files_are_listed_and_name_only_what_the_scene_has():
    files = emit.render(scene.load("embedded"))
    manifest = json.loads(files["manifest.json"])
    assert {"CMakeLists.txt", "embedded.mk"} <= set(manifest["files"]) <= set(files)
    assert manifest["build_files"] == {"cmake": "CMakeLists.txt", "make": "embedded.mk", "targets": [
        "embedded", "embedded_f32", "embedded_step", "embedded_f32_step"]}
    for target in manifest["build_files"]["targets"]:
        assert f"add_library({target} STATIC {target}.c {target}.h)" in files["CMakeLists.txt"]
        assert f"{target.upper()}_C := $(EMBEDDED_DIR)/{target}.c" in files["embedded.mk"]
    # free: one double build and no step (no stopper): one target, no float or step names anywhere
    free = emit.render(scene.load("free"))
    assert json.loads(free["manifest.json"])["build_files"]["targets"] == ["free"]
    for name in ("CMakeLists.txt", "free.mk"):
        assert "free.c" in free[name] and "_f32" not in free[name] and "_step" not in free[name], name
    # stress: CasADi only, so no build file and no build_files entry
    stress = emit.render(scene.load("stress"))
    assert "CMakeLists.txt" not in stress and "stress.mk" not in stress
    assert "build_files" not in json.loads(stress["manifest.json"])


def test_files_are_deterministic_and_hold_no_absolute_path():
    first, second = emit.render(scene.load("embedded")), emit.render(scene.load("embedded"))
    for name, template in (("CMakeLists.txt", "CMakeLists.txt.jinja"), ("embedded.mk", "scene.mk.jinja")):
        assert first[name] == second[name]
        assert str(ROOT) not in first[name] and "/tmp" not in first[name] and "/home" not in first[name]
        assert first[name].startswith(f"# {emit.preamble(template, scene.load('embedded'))}\n")


# --- building them ------------------------------------------------------------------------------------------

def _values(arg: dict) -> list[float]:
    """The values of one argument of a model function (manifest signature: x, u or p)."""
    if arg["name"] == "x":
        return list(STATE)
    if arg["name"] == "u":
        return list(INPUTS)
    return [PARAMS[e] for e in arg["entries"]]


def _main_c(folder: Path, c_types: list[str]) -> tuple[str, list[str]]:
    """A C program calling <prefix>_energy and <prefix>_ode of every model build and <prefix>_step,
    <prefix>_step_energy of every step build at STATE, printing ``name value value ...`` in hex floats;
    and the headers it includes (the libraries it needs)."""
    manifest = json.loads((folder / "manifest.json").read_text())
    sigs = manifest["signatures"]["c"]
    body, headers = [], []
    for ctype in c_types:
        build = manifest["c_builds"][ctype]
        prefix, scalar = build["prefix"], build["scalar"]
        headers.append(build["header"])
        for fn in ("energy", "ode"):
            args = []
            for k, arg in enumerate(sigs[fn]["args"]):
                values = _values(arg)
                body.append(f"    const {scalar} a_{prefix}_{fn}_{k}[{arg['size']}] = "
                            f"{{{', '.join(repr(float(v)) for v in values)}}};")
                args.append(f"a_{prefix}_{fn}_{k}")
            size = sigs[fn]["outputs"][0]["size"]
            body.append(f"    {{ {scalar} o[{size}]; int i; {prefix}_{fn}({', '.join(args)}, o);")
            body.append(f'      printf("{prefix}_{fn}"); for (i = 0; i < {size}; ++i) printf(" %a", (double)o[i]);'
                        ' printf("\\n"); }')
    step = manifest.get("step")
    for ctype in (c_types if step else []):
        build = step["builds"][ctype]
        prefix, scalar, nx = build["prefix"], manifest["c_builds"][ctype]["scalar"], step["nx"]
        headers.append(build["header"])
        u = f"const {scalar} u[{len(step['inputs'])}] = {{{', '.join(repr(v) for v in INPUTS)}}}; " \
            if step["inputs"] else ""
        impacts = 'printf("%s_impacts %d\\n", "' + prefix + '", info.impacts); ' if "impacts" in step["info"] else ""
        body.append(f"    {{ {prefix}_params p; {prefix}_info info; {u}"
                    f"const {scalar} x[{nx}] = {{{', '.join(repr(v) for v in STATE)}}}; {scalar} xn[{nx}]; int i, rc;")
        body.append(f"      {prefix}_params_default(&p);")
        body.append(f"      rc = {prefix}(&p, x, {'u, ' if step['inputs'] else ''}({scalar}){H!r}, xn, &info);")
        body.append(f'      printf("{prefix}_rc %d\\n", rc); {impacts}')
        body.append(f'      printf("{prefix}"); for (i = 0; i < {nx}; ++i) printf(" %a", (double)xn[i]);'
                    ' printf("\\n");')
        body.append(f'      printf("{prefix}_energy %a\\n", (double){prefix}_energy(&p, x)); }}')
    includes = "".join(f'#include "{h}"\n' for h in headers)
    lines = ["#include <stdio.h>", includes, "int main(void)", "{", *body, "    return 0;", "}", ""]
    return "\n".join(lines), headers


def _parse(text: str) -> dict[str, list[float]]:
    out = {}
    for line in text.splitlines():
        name, *values = line.split()
        out[name] = [float.fromhex(v) if "0x" in v else float(v) for v in values]
    return out


def _check(folder: Path, printed: dict[str, list[float]], c_types: list[str]) -> None:
    """Every printed value against its Python reference (the tolerances of the module docstring)."""
    sc = scene.load(json.loads((folder / "manifest.json").read_text())["scene"])
    manifest = json.loads((folder / "manifest.json").read_text())
    specs = {f.name: f for f in model.functions(sc)}
    for ctype in c_types:
        prefix = manifest["c_builds"][ctype]["prefix"]
        for fn in ("energy", "ode"):
            flat = []
            for arg in manifest["signatures"]["c"][fn]["args"]:
                flat += _values(arg)
            want = np.array(reference(specs[fn])(*flat), dtype=float).ravel()
            got = np.array(printed[f"{prefix}_{fn}"])
            assert got.shape == want.shape and np.max(np.abs(got - want)) / max(1.0, np.max(np.abs(want))) <= \
                TOL[ctype], (prefix, fn, got, want)
    if "step" not in manifest:
        return
    for ctype in c_types:
        prefix = manifest["step"]["builds"][ctype]["prefix"]
        cs = CStep(sc.name, c_type=ctype, root=folder.parent)
        x_next, rc = cs.step(STATE, H, INPUTS if manifest["step"]["inputs"] else None)
        scalar = np.float32 if ctype == "float" else np.float64
        assert printed[f"{prefix}_rc"] == [rc] and rc >= 0, (prefix, printed[f"{prefix}_rc"], rc)
        if f"{prefix}_impacts" in printed:
            assert printed[f"{prefix}_impacts"] == [cs.info.impacts] and cs.info.impacts >= 1, prefix
        ulp = ULPS * np.spacing(np.abs(x_next).astype(scalar)).astype(float)
        assert np.all(np.abs(np.array(printed[prefix]) - x_next) <= ulp), (prefix, printed[prefix], x_next)
        energy = cs.energy(STATE)
        assert abs(printed[f"{prefix}_energy"][0] - energy) <= ULPS * float(np.spacing(scalar(abs(energy)))), prefix


def _run(cmd: list[str], cwd: Path) -> str:
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(cmd)}:\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.mark.parametrize("name", ["embedded", "paper"])
def test_cmake_add_subdirectory_builds_and_matches_python(out, tmp_path, name):
    """A project of the user's: add_subdirectory(<scene folder>), one executable linking every target
    (through the selfimpact:: aliases), built in Release with warnings as errors on its own file."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (apt-get install -y cmake)")
    _compiler()
    folder = out / name
    c_types = json.loads((folder / "manifest.json").read_text())["c_types"]
    source, _ = _main_c(folder, c_types)
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(source)
    targets = json.loads((folder / "manifest.json").read_text())["build_files"]["targets"]
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\nproject(app C)\n"
        f"add_subdirectory({folder.as_posix()} scene)\nadd_executable(check main.c)\n"
        "target_compile_options(check PRIVATE -Wall -Wextra -Werror)\n"
        f"target_link_libraries(check PRIVATE {' '.join('selfimpact::' + t for t in targets)})\n")
    _run(["cmake", "-S", str(app), "-B", str(tmp_path / "build"), "-DCMAKE_BUILD_TYPE=Release"], tmp_path)
    log = _run(["cmake", "--build", str(tmp_path / "build")], tmp_path)
    assert all(f"{t}.c" in log or f"lib{t}.a" in log for t in targets), log   # every library was built
    printed = _parse(_run([str(tmp_path / "build" / "check")], tmp_path))
    _check(folder, printed, c_types)
    # a sub-project installs nothing of its own (its install option is off below the top level)
    _run(["cmake", "--install", str(tmp_path / "build"), "--prefix", str(tmp_path / "prefix")], tmp_path)
    assert not (tmp_path / "prefix").exists() or not list((tmp_path / "prefix").rglob("*.h"))


@pytest.mark.parametrize("name", ["embedded", "paper"])
def test_make_snippet_builds_and_matches_python(out, tmp_path, name):
    """A Makefile of the user's that includes <scene>.mk from another folder and uses its variables only."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    _compiler()
    folder = out / name
    manifest = json.loads((folder / "manifest.json").read_text())
    macro = name.replace("-", "_").upper()
    source, _ = _main_c(folder, manifest["c_types"])
    (tmp_path / "main.c").write_text(source)
    (tmp_path / "Makefile").write_text(
        f"include {folder.as_posix()}/{manifest['build_files']['make']}\n"
        f"check: main.c $({macro}_SOURCES) $({macro}_HEADERS)\n"
        f"\t$(CC) $({macro}_CFLAGS) -O2 -Wall -Wextra -Werror $({macro}_CPPFLAGS) main.c $({macro}_SOURCES) "
        f"$({macro}_LDLIBS) -o $@\n"
        f"show:\n\t@echo dir=$({macro}_DIR) include=$({macro}_INCLUDE)\n")
    shown = _run(["make", "-s", "show"], tmp_path)
    assert f"dir={folder.as_posix()} include={folder.as_posix()}" in shown   # found from the include's path
    _run(["make", "-s", "check"], tmp_path)
    printed = _parse(_run([str(tmp_path / "check")], tmp_path))
    _check(folder, printed, manifest["c_types"])


def test_cmake_standalone_build_installs_libraries_and_headers(out, tmp_path):
    """The scene's folder as the top-level project: built, installed under a prefix (lib/, and the headers in
    include/selfimpact/<ident>/), and a program compiled against the installed files only matches Python."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (apt-get install -y cmake)")
    _compiler()
    folder = out / "embedded"
    manifest = json.loads((folder / "manifest.json").read_text())
    build, prefix = tmp_path / "build", tmp_path / "prefix"
    _run(["cmake", "-S", str(folder), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
          "-DCMAKE_INSTALL_LIBDIR=lib"], tmp_path)
    _run(["cmake", "--build", str(build)], tmp_path)
    _run(["cmake", "--install", str(build), "--prefix", str(prefix)], tmp_path)
    targets = manifest["build_files"]["targets"]
    include = prefix / "include" / "selfimpact" / "embedded"
    assert sorted(p.name for p in (prefix / "lib").iterdir()) == sorted(f"lib{t}.a" for t in targets)
    assert sorted(p.name for p in include.iterdir()) == sorted(f"{t}.h" for t in targets)
    source, _ = _main_c(folder, manifest["c_types"])
    (tmp_path / "main.c").write_text(source)
    _run(["cc", "-std=c99", "-O2", f"-I{include}", "main.c", *(str(prefix / "lib" / f"lib{t}.a") for t in targets),
          "-lm", "-o", "check"], tmp_path)
    _check(folder, _parse(_run([str(tmp_path / "check")], tmp_path)), manifest["c_types"])


# --- the C API page's worked example -----------------------------------------------------------------------

def _block(text: str, language: str) -> str:
    """The page's first ``.. code-block:: <language>``, unindented."""
    found = re.search(rf"\.\. code-block:: {language}\n\n((?:   .*\n|\n)+)", text)
    assert found, f"docs/c_api.rst has no {language} block"
    return "\n".join(line[3:] for line in found[1].splitlines()).strip() + "\n"


def test_c_api_page_example_builds_and_prints_what_the_page_says(tmp_path):
    """docs/c_api.rst's program and CMakeLists.txt, beside ``selfimpact generate embedded --out generated``,
    built and run: its output is the page's text block, character for character (the program prints to 4 and
    6 digits, the impact count and the capped step: the float step's outcome on this machine's libm)."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (apt-get install -y cmake)")
    _compiler()
    page = (ROOT / "docs" / "c_api.rst").read_text()
    assert cli.main(["generate", "embedded", "--out", str(tmp_path / "generated")]) == 0
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(_block(page, "c"))
    (app / "CMakeLists.txt").write_text(_block(page, "cmake"))
    _run(["cmake", "-S", str(app), "-B", str(app / "build")], app)
    _run(["cmake", "--build", str(app / "build")], app)
    assert _run([str(app / "build" / "leg")], app) == _block(page, "text")
