"""The chains page's Python steps (docs/chains.rst) run as doctests: the shipped chains leg3 and arm4, and the
one-stopper chain the page writes (knee3).

knee3 is generated into a temporary folder with ``derive.emit.write`` -- what ``selfimpact generate knee3.toml``
does -- and the examples run with that folder as the current directory, so that the files they write (CSV, npz
and sidecar, GIF) go there; the C step's build cache is kept there too (XDG_CACHE_HOME)."""

import doctest
import re
from pathlib import Path

import pytest

from selfimpact.derive import emit, scene

PAGE = Path(__file__).resolve().parents[2] / "docs" / "chains.rst"


def _toml(text: str, name: str) -> str:
    """The page's ``.. code-block:: toml`` whose scene is ``name``."""
    for block in re.findall(r"\.\. code-block:: toml\n\n((?:   .*\n|\n)+)", text):
        body = "\n".join(line[3:] for line in block.splitlines()) + "\n"
        if body.startswith(f'name = "{name}"\n'):
            return body
    raise AssertionError(f"docs/chains.rst has no toml block of the scene {name!r}")


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    root = tmp_path_factory.mktemp("chains")
    (root / "knee3.toml").write_text(_toml(PAGE.read_text(), "knee3"))
    emit.write(scene.load(root / "knee3.toml"), out_root=root / "generated")
    return root


def test_the_one_stopper_scene_is_a_chain_with_bare_names():
    sc = scene.parse(_toml(PAGE.read_text(), "knee3"), "knee3.toml")
    assert not sc.legacy and sc.n == 3 and [sp.name for sp in sc.stoppers] == ["knee"]
    assert sc.free == ("knee.k", "knee.chi")      # the bare names are the single stopper's


def test_chains_python_steps(workspace, monkeypatch):
    monkeypatch.chdir(workspace)
    monkeypatch.setenv("XDG_CACHE_HOME", str(workspace / "cache"))   # the C step's build, here
    text = PAGE.read_text()
    test = doctest.DocTestParser().get_doctest(text, {}, "chains", str(PAGE), 0)
    assert len(test.examples) >= 10
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    out = []
    runner.run(test, out=out.append)
    assert runner.failures == 0, "".join(out)
    # what the page wrote, in the workspace
    assert (workspace / "leg3.csv").stat().st_size > 10_000 and (workspace / "leg3_impacts.csv").exists()
    assert (workspace / "leg3.npz").exists() and (workspace / "leg3.json").exists()
    assert (workspace / "arm4.gif").stat().st_size > 10_000
