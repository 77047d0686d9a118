"""emit.write's folder replacement: the atomic exchange, and a user's file that appears after the last check.

The corpus of ``generate --out`` is tests/hostile/test_corpus_generate.py; these are the two steps it cannot
reach through the command line.
"""

import pytest

from selfimpact.derive import emit, scene

SCENE = """name = "leg"
targets = ["casadi"]
[geometry]
upper = { mass = 0.1, length = 0.1 }
lower = { mass = 0.1, length = 0.1 }
[contact]
stopper = false
"""


@pytest.fixture
def leg(tmp_path):
    path = tmp_path / "leg.toml"
    path.write_text(SCENE)
    return scene.load(path)


def test_the_exchange_swaps_two_folders_in_one_step(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "new").write_text("new")
    (b / "old").write_text("old")
    if not emit._exchange(a, b):
        pytest.skip("no renameat2 RENAME_EXCHANGE on this system")
    assert [p.name for p in b.iterdir()] == ["new"] and [p.name for p in a.iterdir()] == ["old"]


def test_a_generation_is_replaced_by_the_exchange(tmp_path, leg, monkeypatch):
    """Over a generation the new folder comes in by one exchange (never a moment without the folder) where
    the system has it."""
    emit.write(leg, tmp_path / "out")
    used = []
    real = emit._exchange
    monkeypatch.setattr(emit, "_exchange", lambda a, b: used.append(real(a, b)) or used[-1])
    emit.write(leg, tmp_path / "out")
    if used == [False]:
        pytest.skip("no renameat2 RENAME_EXCHANGE on this file system")
    assert used == [True] and sorted(p.name for p in (tmp_path / "out").iterdir()) == ["leg"]


def test_a_file_that_appears_after_the_last_check_is_kept_and_said(tmp_path, leg, monkeypatch):
    """A user's file written into the old generation between the last check and the swap goes with the old
    folder: only the files of the old manifest are deleted, the rest is kept where the warning says."""
    out = tmp_path / "out"
    emit.write(leg, out)
    real = emit._swap

    def swap(staging, target):
        (target / "thesis.tex").write_text("four years")
        real(staging, target)
    monkeypatch.setattr(emit, "_swap", swap)
    with pytest.warns(scene.SceneWarning, match="files the generator did not write appeared in it") as caught:
        emit.write(leg, out)
    kept = [p for p in out.iterdir() if p.name.startswith(".leg-")]
    assert len(kept) == 1 and str(kept[0]) in str(caught[0].message)
    assert [p.relative_to(kept[0]).as_posix() for p in kept[0].rglob("*") if p.is_file()] == ["leg/thesis.tex"]
    assert (kept[0] / "leg" / "thesis.tex").read_text() == "four years"
    assert sorted(p.name for p in (out / "leg").iterdir()) == ["leg_casadi.py", "manifest.json"]
