"""The bifurcation page's Python steps (docs/bifurcation.rst) run as doctests, in a folder holding the scene file
and the sweep spec the page writes (the scene is generated on first use into the private cache, by content).

The whole page takes ~20 s (a local cluster, a sweep with refinement, figures, twelve 20 s runs): it is marked
slow; the fast test checks that the page's scene and spec are what it says and that its commands parse."""

import doctest
import re
import shlex
from pathlib import Path

import pytest

from selfimpact.derive import scene
from selfimpact.sweep import spec as sp

PAGE = Path(__file__).resolve().parents[2] / "docs" / "bifurcation.rst"


def _toml(text: str, name: str) -> str:
    """The page's ``.. code-block:: toml`` whose ``name`` is ``name``."""
    for block in re.findall(r"\.\. code-block:: toml\n\n((?:   .*\n|\n)+)", text):
        body = "\n".join(line[3:] for line in block.splitlines()) + "\n"
        if body.startswith(f'name = "{name}"\n'):
            return body
    raise AssertionError(f"docs/bifurcation.rst has no toml block named {name!r}")


@pytest.fixture
def workspace(tmp_path, monkeypatch):
    text = PAGE.read_text()
    (tmp_path / "knee.toml").write_text(_toml(text, "knee"))
    (tmp_path / "knee-chi.toml").write_text(_toml(text, "knee-chi"))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_page_s_scene_spec_and_commands_are_what_it_says(workspace):
    text = PAGE.read_text()
    sc = scene.parse(_toml(text, "knee"), "knee.toml")
    assert sc.free == ("chi", "k", "r") and "angular_momentum" in [o.value for o in sc.outputs]
    s = sp.load(workspace / "knee-chi.toml")
    assert s.scene == str(workspace / "knee.toml") and s.grid[0].values == (0.7, 0.8, 0.9, 1.0)
    assert s.analysis.transient == 0.25 and s.t_end == 12.0
    from selfimpact.cli import build_parser

    parser = build_parser()
    for line in re.findall(r"^   (selfimpact sweep .*)$", text, flags=re.M):
        parser.parse_args(shlex.split(line)[1:])
    test = doctest.DocTestParser().get_doctest(text, {}, "bifurcation", str(PAGE), 0)
    assert len(test.examples) >= 25


@pytest.mark.slow
def test_the_page_s_python_steps(workspace):
    text = PAGE.read_text()
    test = doctest.DocTestParser().get_doctest(text, {}, "bifurcation", str(PAGE), 0)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    out = []
    runner.run(test, out=out.append)
    assert runner.failures == 0, "".join(out)
    figures = workspace / "sweep-knee-chi" / "figures"
    assert {p.name for p in figures.iterdir()} == {"bifurcation.png", "bifurcation.svg", "bifurcation.pdf"}
    assert (workspace / "row5.npz").exists()
