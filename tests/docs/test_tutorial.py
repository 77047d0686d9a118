"""The tutorial's Python steps (docs/tutorial.rst) run as doctests on the scene the tutorial writes.

The scene is generated into a temporary folder with ``derive.emit.write`` -- what ``selfimpact generate
leg.toml --out generated`` does -- so that this test does not depend on the command line's workspace."""

import doctest
import re
from pathlib import Path

import pytest

from selfimpact.derive import emit, scene

TUTORIAL = Path(__file__).resolve().parents[2] / "docs" / "tutorial.rst"


def _toml(text: str) -> str:
    block = re.search(r"\.\. code-block:: toml\n\n((?:   .*\n|\n)+)", text).group(1)
    return "\n".join(line[3:] for line in block.splitlines()) + "\n"


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    root = tmp_path_factory.mktemp("tutorial")
    (root / "leg.toml").write_text(_toml(TUTORIAL.read_text()))
    emit.write(scene.load(root / "leg.toml"), out_root=root / "generated")
    return root


def test_the_scene_is_the_issue_leg():
    text = _toml(TUTORIAL.read_text())
    assert "upper = { mass = 7.0, length = 0.43 }" in text and "lower = { mass = 3.5, length = 0.45 }" in text
    assert "stopper_angle = 0.05" in text


def test_tutorial_python_steps(workspace, monkeypatch):
    monkeypatch.chdir(workspace)
    text = TUTORIAL.read_text()
    test = doctest.DocTestParser().get_doctest(text, {}, "tutorial", str(TUTORIAL), 0)
    assert len(test.examples) >= 20
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    out = []
    runner.run(test, out=out.append)
    assert runner.failures == 0, "".join(out)
    # what the tutorial wrote, in the workspace
    assert (workspace / "leg.csv").stat().st_size > 10_000 and (workspace / "leg_impacts.csv").exists()
    assert (workspace / "leg.gif").stat().st_size > 10_000
