"""A hostile corpus over ``generate --out`` and ``reproduce``'s files, each case with its expected outcome class.

Classes (as in test_corpus.py):
- ``refused``: exit 2 with a message holding the given words (the file or folder, what was found, what is
  allowed); nothing is written or changed anywhere;
- ``unwritable``: the place was fine but a write failed (a full disk, a rename refused): exit 4 with a message
  naming the file or folder; the old files are kept byte for byte, none is half-written;
- ``correct``: exit 0 and the expected files.
No case may end in a traceback, leave a temporary file (every name the writers use starts with '.'), change
anything outside the requested folder (``DIR/<scene>/`` for generate, the report folder for reproduce), or
touch a file of the user's.

The rule of ``generate --out DIR``: it writes ``DIR/<scene>/`` when that does not exist, is an empty folder,
or is a generation of that scene: its manifest.json is the generator's for the scene, and the folder holds
nothing but the manifest, the files it lists and Python's __pycache__ of the modules it lists. A generation is
replaced in one step (a staging folder beside it, swapped in); of the old one only what its manifest lists is
deleted.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from selfimpact.analysis import output
from selfimpact.cli import main
from selfimpact.derive import emit
from selfimpact.paper import claims, figures
from selfimpact.paper import reproduce as rp

SCENE = """name = {name}
targets = {targets}
[geometry]
upper = {{ mass = 0.1, length = 0.1 }}
lower = {{ mass = 0.1, length = 0.1 }}
[contact]
stopper = false
"""
THESIS = b"four years of work\n"


def _scene(folder: Path, name: str = "leg", file: str | None = None, targets: str = '["casadi"]') -> str:
    """A scene file without a stopper (generated in a fraction of a second); returns its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / (file or f"{name}.toml")
    path.write_text(SCENE.format(name=json.dumps(name), targets=targets))
    return str(path)


def _tree(root: Path) -> dict[str, object]:
    """Every entry under root, not following links: a file's bytes, a link's target, 'dir' for a folder."""
    out: dict[str, object] = {}
    for here, dirs, files in os.walk(root, followlinks=False):
        for name in dirs + files:
            p = Path(here) / name
            rel = p.relative_to(root).as_posix()
            out[rel] = (("link", os.readlink(p)) if p.is_symlink() else "dir" if p.is_dir() else p.read_bytes())
    return out


def _cli(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    got = capsys.readouterr()
    return code, got.out, got.err


def _generate_into(tmp: Path, out: str = "proj", name: str = "leg", targets: str = '["casadi"]') -> Path:
    """A real generation of scene ``name`` in tmp/out/name/ (made through the CLI, as a user would)."""
    src = _scene(tmp / "src", name, targets=targets)
    assert main(["generate", src, "--out", str(tmp / out)]) == 0
    return tmp / out / name


@dataclass(frozen=True)
class Case:
    id: str
    setup: Callable          # (tmp_path, monkeypatch) -> argv after "generate"
    outcome: str             # refused | unwritable | correct
    words: tuple = ()        # the message must hold each
    folder: str = "proj/leg"  # the folder the call may write (correct)
    files: tuple = ("leg_casadi.py", "manifest.json")   # what it then holds
    keep: tuple = field(default=())   # user paths (relative) that must exist with their bytes afterwards


def _own_with(extra: Callable[[Path], None]):
    """A generation in proj/leg/ with something added by ``extra(folder)``; generate the same scene again."""
    def setup(tmp, mp):
        folder = _generate_into(tmp)
        extra(folder)
        return [_scene(tmp / "src"), "--out", str(tmp / "proj")]
    return setup


def _user_folder(tmp, mp):
    (tmp / "proj" / "leg").mkdir(parents=True)
    (tmp / "proj" / "leg" / "thesis.tex").write_bytes(THESIS)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _manifest(text: str):
    def extra(folder):
        (folder / "manifest.json").write_text(text)
    return _own_with(extra)


def _other_scene(tmp, mp):
    _generate_into(tmp, name="other")
    (tmp / "proj" / "other").rename(tmp / "proj" / "leg")
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _symlinked_module(folder):
    (folder.parent.parent / "mine.py").write_bytes(THESIS)
    (folder / "leg_casadi.py").unlink()
    (folder / "leg_casadi.py").symlink_to(folder.parent.parent / "mine.py")


def _pycache_with_a_user_file(folder):
    (folder / "__pycache__").mkdir()
    (folder / "__pycache__" / "notes.txt").write_bytes(THESIS)


def _target_is_file(tmp, mp):
    (tmp / "proj").mkdir()
    (tmp / "proj" / "leg").write_bytes(THESIS)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _target_is_link(tmp, mp):
    _generate_into(tmp, out="elsewhere")
    (tmp / "proj").mkdir()
    (tmp / "proj" / "leg").symlink_to(tmp / "elsewhere" / "leg")
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _target_dangling(tmp, mp):
    (tmp / "proj").mkdir()
    (tmp / "proj" / "leg").symlink_to(tmp / "nowhere")
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _out_is_file(tmp, mp):
    (tmp / "proj").write_bytes(THESIS)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _out_below_file(tmp, mp):
    (tmp / "thesis.tex").write_bytes(THESIS)
    return [_scene(tmp / "src"), "--out", str(tmp / "thesis.tex" / "proj")]


def _out_read_only(tmp, mp):
    (tmp / "proj").mkdir()
    real = os.access
    mp.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == tmp / "proj" else real(p, mode, **kw))
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _twins(tmp, mp):
    return [_scene(tmp / "a"), _scene(tmp / "b"), "--out", str(tmp / "proj")]


def _twins_apart(tmp, mp):
    """Three scenes; the third has the first one's name: the second is not written either."""
    return [_scene(tmp / "a"), _scene(tmp / "b", "arm"), _scene(tmp / "c", "leg", "knee.toml"),
            "--out", str(tmp / "proj")]


def _same_file_twice(tmp, mp):
    src = _scene(tmp / "a")
    return [src, src, "--out", str(tmp / "proj")]


def _argument(text: str):
    def setup(tmp, mp):
        (tmp / "x.toml").write_text(SCENE.format(name='"x"', targets='["casadi"]'))
        return [text, "--out", str(tmp / "proj")]
    return setup


def _named(name: str):
    def setup(tmp, mp):
        return [_scene(tmp / "src", name, file="bad.toml"), "--out", str(tmp / "proj")]
    return setup


def _disk_full(tmp, mp):
    """The disk fills while the new generation is written (its second file): the old one stays."""
    _generate_into(tmp, targets='["casadi", "c"]')
    calls = []

    def failing_open(path, *args, **kwargs):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return open(path, *args, **kwargs)
    mp.setattr(emit, "open", failing_open, raising=False)
    return [_scene(tmp / "src", targets='["casadi", "c"]'), "--out", str(tmp / "proj")]


def _swap_fails(tmp, mp):
    """No atomic exchange on this system, and the new folder cannot take the old one's place: the old one is
    put back."""
    _generate_into(tmp)
    mp.setattr(emit, "_exchange", lambda a, b: False)
    real, calls = os.rename, []

    def rename(a, b):
        calls.append((a, b))
        if len(calls) == 3:             # 1: onto the generation (ENOTEMPTY), 2: the old one aside, 3: the new in
            raise OSError(errno.EIO, os.strerror(errno.EIO), str(b))
        return real(a, b)
    mp.setattr(emit.os, "rename", rename)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _appears_while_rendering(tmp, mp):
    """A user's file appears in the generation while the new one is rendered: the check just before the swap
    refuses."""
    _generate_into(tmp)
    real = emit.render

    def render(sc):
        files = real(sc)
        (tmp / "proj" / "leg" / "thesis.tex").write_bytes(THESIS)
        return files
    mp.setattr(emit, "render", render)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _plain(tmp, mp):
    return [_scene(tmp / "src"), "--out", str(tmp / "new" / "deeper" / "proj")]


def _empty(tmp, mp):
    (tmp / "proj" / "leg").mkdir(parents=True)
    (tmp / "proj" / "thesis.tex").write_bytes(THESIS)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _own_among_user_files(tmp, mp):
    _generate_into(tmp)
    (tmp / "proj" / "thesis.tex").write_bytes(THESIS)
    (tmp / "proj" / "other").mkdir()
    (tmp / "proj" / "other" / "leg_casadi.py").write_bytes(THESIS)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _own_with_pycache(tmp, mp):
    import importlib.util
    import py_compile

    module = _generate_into(tmp) / "leg_casadi.py"
    py_compile.compile(str(module), cfile=importlib.util.cache_from_source(str(module)))
    assert any((module.parent / "__pycache__").iterdir())
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _own_with_c_files(tmp, mp):
    """The old generation had C files (listed in its manifest); the new one has none: they go."""
    _generate_into(tmp, targets='["casadi", "c"]')
    assert (tmp / "proj" / "leg" / "leg.c").is_file()
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _out_is_link(tmp, mp):
    (tmp / "real").mkdir()
    (tmp / "proj").symlink_to(tmp / "real")
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _out_is_cwd(tmp, mp):
    return [_scene(tmp / "src"), "--out", "."]


def _longest_name(tmp, mp):
    return [_scene(tmp / "src", "L" * 64), "--out", str(tmp / "proj")]


def _two_scenes(tmp, mp):
    return [_scene(tmp / "a"), _scene(tmp / "b", "arm"), "--out", str(tmp / "proj")]


def _no_exchange(tmp, mp):
    _generate_into(tmp)
    mp.setattr(emit, "_exchange", lambda a, b: False)
    return [_scene(tmp / "src"), "--out", str(tmp / "proj")]


def _mkdir(p: Path) -> None:
    p.mkdir()
    (p / "data.csv").write_bytes(THESIS)


NAME_WORDS = ("bad.toml", "name = ", "allowed: ASCII letters")
GENERATE = [
    # a folder in the way that the generator did not write, or not only
    Case("user folder without manifest", _user_folder, "refused", ("proj/leg/", "no manifest.json", "thesis.tex")),
    Case("file named like a generated one", _own_with(lambda f: (f / "leg_thesis.tex").write_bytes(THESIS)),
         "refused", ("(leg_thesis.tex)", "not listed in its manifest.json")),
    Case("file with the scene's prefix and a dot", _own_with(lambda f: (f / "leg.bib").write_bytes(THESIS)),
         "refused", ("(leg.bib)",)),
    Case("user's notes in a generation", _own_with(lambda f: (f / "notes.md").write_bytes(THESIS)), "refused",
         ("(notes.md)", "never deletes a file of yours")),
    Case("sub-folder in a generation", _own_with(lambda f: _mkdir(f / "leg_data")), "refused", ("(leg_data/)",)),
    Case("generated module replaced by a link", _own_with(_symlinked_module), "refused", ("(leg_casadi.py)",)),
    Case("user file in __pycache__", _own_with(_pycache_with_a_user_file), "refused", ("(__pycache__/)",)),
    Case("manifest of another scene", _other_scene, "refused", ("names scene 'other'", "found: manifest.json")),
    Case("manifest not JSON", _manifest("{ not json"), "refused", ("manifest.json is not the generator's",)),
    Case("manifest a JSON list", _manifest("[1, 2]"), "refused", ("not the generator's for scene 'leg'",)),
    Case("manifest listing a path", _manifest(json.dumps({"scene": "leg", "files": ["../thesis.tex"]})),
         "refused", ("no list of file names",)),
    Case("manifest without files", _manifest(json.dumps({"scene": "leg"})), "refused", ("no list of file names",)),
    Case("manifest a folder", _own_with(lambda f: ((f / "manifest.json").unlink(), (f / "manifest.json").mkdir())),
         "refused", ("manifest.json is not the generator's",)),
    Case("target a file", _target_is_file, "refused", ("proj/leg exists and is a file, not a folder",)),
    Case("target a link to a generation", _target_is_link, "refused", ("a link, not a folder",)),
    Case("target a dangling link", _target_dangling, "refused", ("a link, not a folder",)),
    # the output folder
    Case("--out a file", _out_is_file, "refused", ("--out", "exists and is not a folder")),
    Case("--out below a file", _out_below_file, "refused", ("thesis.tex is a file, not a folder",)),
    Case("--out read-only", _out_read_only, "refused", ("--out", "not writable")),
    # scenes of one call
    Case("two files, one name", _twins, "refused", ("a/leg.toml and ", "b/leg.toml: both are scene 'leg'")),
    Case("one name, apart in the list", _twins_apart, "refused", ("a/leg.toml and ", "c/knee.toml: both are scene")),
    Case("one file twice", _same_file_twice, "refused", ("both are scene 'leg'",)),
    # scene arguments and names that become paths
    Case("argument with ..", _argument("../../x"), "refused", ("'../../x': no shipped scene",)),
    Case("argument a path without .toml", _argument("./x"), "refused", ("'./x': no shipped scene",)),
    Case("argument with NUL", _argument("paper\x00"), "refused", ("'paper\\x00': no shipped scene",)),
    Case("argument with a control character", _argument("pa\x1bper"), "refused", ("'pa\\x1bper'",)),
    Case("scene file with NUL", _argument("x\x00.toml"), "refused", ("'x\\x00.toml': no such scene file",)),
    Case("scene file missing", _argument("missing.toml"), "refused", ("'missing.toml': no such scene file",)),
    Case("name ../evil", _named("../evil"), "refused", NAME_WORDS),
    Case("name with a slash", _named("a/b"), "refused", NAME_WORDS),
    Case("name with a backslash", _named("a\\b"), "refused", NAME_WORDS),
    Case("name ..", _named(".."), "refused", NAME_WORDS),
    Case("name hidden", _named(".leg"), "refused", NAME_WORDS),
    Case("name like an option", _named("-leg"), "refused", NAME_WORDS),
    Case("name with NUL", _named("a\x00b"), "refused", NAME_WORDS),
    Case("name with a control character", _named("a\x07b"), "refused", NAME_WORDS),
    Case("name with a new line", _named("a\nb"), "refused", NAME_WORDS),
    Case("name empty", _named(""), "refused", NAME_WORDS),
    Case("name 65 characters", _named("L" * 65), "refused", (*NAME_WORDS, "at most 64 characters")),
    Case("name non-ASCII", _named("kn\u00e9e"), "refused", NAME_WORDS),
    # races: checked again just before the swap
    Case("user file appears while rendering", _appears_while_rendering, "refused", ("(thesis.tex)",)),
    # writes that fail
    Case("disk full while writing", _disk_full, "unwritable", ("proj/leg/ could not be written",
                                                               "No space left on device", "nothing was changed")),
    Case("swap refused: the old generation put back", _swap_fails, "unwritable", ("proj/leg/ could not be written",
                                                                                 "Input/output error")),
    # written
    Case("new folder, parents made", _plain, "correct", folder="new/deeper/proj/leg"),
    Case("empty folder", _empty, "correct"),
    Case("own generation among the user's files", _own_among_user_files, "correct"),
    Case("own generation with its __pycache__", _own_with_pycache, "correct"),
    Case("old generation's C files go", _own_with_c_files, "correct"),
    Case("--out a link to a folder", _out_is_link, "correct", folder="real/leg"),
    Case("--out the current folder", _out_is_cwd, "correct", folder="leg"),
    Case("name of 64 characters", _longest_name, "correct", folder=f"proj/{'L' * 64}",
         files=(f"{'L' * 64}_casadi.py", "manifest.json")),
    Case("no atomic exchange: renamed aside", _no_exchange, "correct"),
]


@pytest.mark.parametrize("case", GENERATE, ids=[c.id for c in GENERATE])
def test_generate_out(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = case.setup(tmp_path, monkeypatch)
    capsys.readouterr()
    before = _tree(tmp_path)
    code, out, err = _cli(["generate", *argv], capsys)
    after = _tree(tmp_path)
    assert "Traceback" not in out + err
    assert not [k for k in after if any(part.startswith(".") for part in k.split("/"))], "a temporary file is left"
    if case.outcome in ("refused", "unwritable"):
        assert code == (2 if case.outcome == "refused" else 4), (out, err)
        assert err.count("\n") == 1 and all(w in err for w in case.words), err
        if case.id == "user file appears while rendering":
            before["proj/leg/thesis.tex"] = THESIS        # the case's own user, during the call
        assert after == before                           # nothing written, the old generation and every file intact
        return
    assert code == 0 and "wrote" in out, (out, err)
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    made = {k for k in changed if k not in before and after[k] == "dir" and case.folder.startswith(k + "/")}
    assert all(k == case.folder or k.startswith(case.folder + "/") for k in changed - made), changed
    folder = tmp_path / case.folder
    assert sorted(p.name for p in folder.iterdir()) == sorted(case.files)
    assert emit.generation(folder, json.loads((folder / "manifest.json").read_text())["scene"]) == set(case.files)


def test_two_scenes_of_one_call_are_both_written(tmp_path, capsys):
    code, out, err = _cli(["generate", *_two_scenes(tmp_path, None)], capsys)
    assert code == 0 and sorted(p.name for p in (tmp_path / "proj").iterdir()) == ["arm", "leg"], err


# -- reproduce: its folder, and every file whole or not at all -------------------------------------------------

class _FullDisk:
    """``os.fdopen`` whose files take ``budget`` bytes in all and then fail with ENOSPC, as a full disk does."""

    def __init__(self, monkeypatch, budget: int):
        self.left = budget
        real = os.fdopen

        def fdopen(fd, *args, **kwargs):
            return _Budgeted(real(fd, *args, **kwargs), self)
        monkeypatch.setattr(output.os, "fdopen", fdopen)


class _Budgeted:
    """A file on the full disk: what it grows by comes out of the budget (a rewrite in place costs nothing, as
    zipfile's headers written again after the data)."""

    def __init__(self, fh, disk):
        self._fh, self._disk, self._size = fh, disk, 0

    def write(self, data):
        end = self._fh.tell() + len(data)
        grow = max(0, end - self._size)
        if grow > self._disk.left:
            self._fh.write(data[:len(data) - grow + self._disk.left])       # the part that fitted
            self._disk.left = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._disk.left -= grow
        self._size = max(self._size, end)
        return self._fh.write(data)

    def __getattr__(self, name):
        return getattr(self._fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._fh.close()


class _Outcome:
    run = None


@pytest.fixture
def stages(monkeypatch):
    """reproduce's stages around its writing staged: no runs (fig02 needs none), no claims; the files are real."""
    monkeypatch.setattr(rp, "run_all", lambda *a, **k: {"chi=0.6": _Outcome()})
    monkeypatch.setattr(rp, "_model", lambda: None)
    monkeypatch.setattr(figures, "draw_all", lambda outcomes, model, out, quick: [figures.fig02(out)])
    monkeypatch.setattr(claims, "judge", lambda outcomes, model, quick: [])
    monkeypatch.setattr(claims, "report", lambda *a: "# Report\n\n**Verdicts:** none judged.\n")
    monkeypatch.setattr(claims, "sensitivity", lambda outcomes: {"chi=0.8": {k: 1.0 for k in claims.SENS_KEYS}})
    monkeypatch.setattr(claims, "chi06_readings", lambda run: [{"cycle": 1, "impacts": 4}])


def _no_runs(monkeypatch):
    def run_all(*a, **k):
        raise AssertionError("reproduce ran before refusing its folder")
    monkeypatch.setattr(rp, "run_all", run_all)


#: the report's files in the order reproduce writes them (REPORT.md last)
REPORT_ORDER = ["fig02_heaviside.png", "fig02_heaviside.npz", "fig02_heaviside.svg", "fig02_heaviside.pdf",
                "claims.csv", "sensitivity.csv", "chi06_readings.csv", "REPORT.md"]
REPORT_FILES = sorted(REPORT_ORDER)


def _old_report(folder: Path) -> dict[str, bytes]:
    folder.mkdir(parents=True, exist_ok=True)
    old = {name: b"the previous run's " + name.encode() for name in REPORT_FILES}
    for name, data in old.items():
        (folder / name).write_bytes(data)
    return old


def _reproduce(tmp_path, capsys, out, *extra):
    before = _tree(tmp_path)
    code, stdout, err = _cli(["reproduce", "--quick", "--no-progress", "--out", str(out), *extra], capsys)
    after = _tree(tmp_path)
    assert "Traceback" not in stdout + err
    assert not [k for k in after if any(part.startswith(".") for part in k.split("/"))], "a temporary file is left"
    rel = out.relative_to(tmp_path).as_posix()
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    assert all(k == rel or k.startswith(rel + "/") for k in changed), changed
    return code, stdout, err, before, after


REFUSED_FOLDERS = [
    ("onto a file", lambda t: (t / "report").write_bytes(THESIS), "report", "exists and is not a folder"),
    ("below a file", lambda t: (t / "thesis.tex").write_bytes(THESIS), "thesis.tex/report",
     "does not exist or is not writable"),
    ("in a missing folder", lambda t: None, "missing/report", "does not exist or is not writable"),
]


@pytest.mark.parametrize("label, setup, out, words", REFUSED_FOLDERS, ids=[r[0] for r in REFUSED_FOLDERS])
def test_reproduce_refuses_its_folder(label, setup, out, words, tmp_path, capsys, monkeypatch):
    """refused: before any run."""
    monkeypatch.chdir(tmp_path)
    _no_runs(monkeypatch)
    setup(tmp_path)
    code, _, err, before, after = _reproduce(tmp_path, capsys, tmp_path / out)
    assert code == 2 and words in err and str(tmp_path / out) in err and after == before


def test_reproduce_refuses_bad_workers(tmp_path, capsys, monkeypatch):
    """refused: --workers 0."""
    monkeypatch.chdir(tmp_path)
    _no_runs(monkeypatch)
    code, _, err, before, after = _reproduce(tmp_path, capsys, tmp_path / "report", "--workers", "0")
    assert code == 2 and "--workers" in err and after == before


def test_reproduce_a_folder_that_takes_no_file_fails_before_the_runs(tmp_path, capsys, monkeypatch):
    """unwritable: a read-only folder (here: no file can be made in it) is said at once, not after the runs."""
    monkeypatch.chdir(tmp_path)
    _no_runs(monkeypatch)
    old = _old_report(tmp_path / "report")

    def mkstemp(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))
    monkeypatch.setattr(output.tempfile, "mkstemp", mkstemp)
    code, _, err, _, after = _reproduce(tmp_path, capsys, tmp_path / "report")
    assert code == 4 and f"{tmp_path / 'report'}: cannot write a file in this folder (Read-only file system)" in err
    assert {k.removeprefix("report/"): v for k, v in after.items() if k.startswith("report/")} == old


#: where the disk fills (its budget from the sizes of the staged report's files) and the file that fails
FULL_DISK = [
    ("at the png", lambda s: 0, "fig02_heaviside.png"),
    ("in the npz", lambda s: s["fig02_heaviside.png"] + s["fig02_heaviside.npz"] // 2, "fig02_heaviside.npz"),
    ("at a table", lambda s: s["fig02_heaviside.png"] + s["fig02_heaviside.npz"] + s["fig02_heaviside.svg"]
     + s["fig02_heaviside.pdf"] + s["claims.csv"] + 10, "sensitivity.csv"),
    ("at REPORT.md", lambda s: sum(v for k, v in s.items() if k != "REPORT.md") + 10, "REPORT.md"),
]


@pytest.mark.parametrize("label, budget, failed", FULL_DISK, ids=[f[0] for f in FULL_DISK])
def test_reproduce_on_a_full_disk_keeps_every_old_file_whole(label, budget, failed, tmp_path, capsys, monkeypatch,
                                                            stages):
    """unwritable: the disk fills at ``failed``; each file is this run's whole or the previous run's (an npz
    with all of its arrays, never 2 of 5); the message names the file and says REPORT.md is not this run's."""
    monkeypatch.chdir(tmp_path)
    rp.reproduce(tmp_path / "probe", quick=True)
    sizes = {p.name: p.stat().st_size for p in (tmp_path / "probe").iterdir()}
    shutil.rmtree(tmp_path / "probe")
    old = _old_report(tmp_path / "report")
    _FullDisk(monkeypatch, budget(sizes))
    code, _, err, _, after = _reproduce(tmp_path, capsys, tmp_path / "report")
    assert code == 4 and f"report/{failed}: could not be written (No space left on device)" in err, err
    assert "REPORT.md was not written by this run" in err and err.count("\n") == 1
    written = REPORT_ORDER[:REPORT_ORDER.index(failed)]
    for name in REPORT_FILES:
        data = after[f"report/{name}"]
        assert (data != old[name]) if name in written else (data == old[name]), name
    if "fig02_heaviside.npz" in written:
        assert len(np.load(tmp_path / "report" / "fig02_heaviside.npz").files) == 5


def test_reproduce_writes_each_file_whole(tmp_path, capsys, monkeypatch, stages):
    """correct: every file of the (staged) report, over an old one, with the permissions a plain open() gives."""
    monkeypatch.chdir(tmp_path)
    _old_report(tmp_path / "report")
    old_mask = os.umask(0o022)
    try:
        code, out, err, _, after = _reproduce(tmp_path, capsys, tmp_path / "report")
    finally:
        os.umask(old_mask)
    assert code == 0 and "wrote" in out and "none judged" in out, err
    assert sorted(k.removeprefix("report/") for k in after if k.startswith("report/")) == REPORT_FILES
    assert len(np.load(tmp_path / "report" / "fig02_heaviside.npz").files) == 5
    assert all((tmp_path / "report" / n).stat().st_mode & 0o777 == 0o644 for n in REPORT_FILES)
    header = b"where,claim,paper,measured,verdict,reason\r\n"
    assert (tmp_path / "report" / "claims.csv").read_bytes().startswith(header)


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    """correct (interrupted): Ctrl-C inside a write propagates; the old file stays, no temporary is left."""
    path = tmp_path / "fig.npz"
    path.write_bytes(THESIS)

    def fill(fh):
        fh.write(b"half")
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        output.write(path, fill)
    assert path.read_bytes() == THESIS and sorted(p.name for p in tmp_path.iterdir()) == ["fig.npz"]


def test_a_reader_of_the_old_file_keeps_reading_it_whole(tmp_path):
    """correct: the new file takes the old one's place by a rename (a new inode), it is not copied over it: a
    reader that opened the old file reads the old bytes to the end."""
    path = tmp_path / "REPORT.md"
    path.write_bytes(THESIS)
    inode = path.stat().st_ino
    with open(path, "rb") as reader:
        output.write_text(path, "the new report\n")
        assert reader.read() == THESIS
    assert path.read_text() == "the new report\n" and path.stat().st_ino != inode


def test_a_write_into_a_vanished_folder_names_the_file(tmp_path):
    """unwritable (API): the folder went away between the runs and the writing."""
    with pytest.raises(output.WriteError, match=r"gone/REPORT\.md: could not be written \(No such file"):
        output.write_text(tmp_path / "gone" / "REPORT.md", "text")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_real_reproduction_on_a_full_disk(tmp_path, capsys, monkeypatch):
    """unwritable (a whole `reproduce --quick`, ~15 s): the disk fills a few figures in; every npz there loads
    with all of its arrays, no temporary is left, exit 4 naming the file, no REPORT.md."""
    monkeypatch.chdir(tmp_path)
    _FullDisk(monkeypatch, 400_000)
    code, _, err, _, after = _reproduce(tmp_path, capsys, tmp_path / "report")
    assert code == 4 and "could not be written (No space left on device)" in err, err
    assert "report/REPORT.md" not in after
    for npz in (tmp_path / "report").glob("*.npz"):
        assert np.load(npz).files


def test_the_corpus_is_large():
    reproduce = len(REFUSED_FOLDERS) + len(FULL_DISK) + 7
    assert len(GENERATE) + 1 >= 25 and reproduce >= 12
