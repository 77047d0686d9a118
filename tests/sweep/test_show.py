"""`selfimpact sweep show DIR ROW` prints the simulate command of a row, and that command reproduces the row bit for
bit: the end state, the impact count and the energy, for a value that is not its own decimal's round trip."""

import shlex

import numpy as np
import pytest

from selfimpact.cli import main
from selfimpact.runtime import results
from selfimpact.sweep import dataset, runner
from selfimpact.sweep import spec as sp
from tests.chains import knee3

SPEC = """
name = "show"
scene = "paper"
t_end = 0.6
x0 = [-1.0, -1.0, 0.0, 0.0]
[settings]
k = 1e12
r = 1e10
[solver]
rtol = 1e-9
[grid]
chi = [0.5, 0.30000000000000004]
"""


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    root = tmp_path_factory.mktemp("show")
    (root / "s.toml").write_text(SPEC)
    out = root / "ds"
    assert main(["sweep", str(root / "s.toml"), "--workers", "1", "--out", str(out), "--no-figures"]) == 0
    return root, out, {r["index"]: r for r in dataset.read_runs(out).to_pylist()}


def test_a_row_stores_the_value_that_ran_not_the_model_s_round_trip(swept):
    _, _, rows = swept
    # the model's chi of a given chi = 0.5 is 0.4999999999999999 (through c and back): not what ran
    assert rows[0]["p_chi"] == 0.5 and rows[1]["p_chi"] == 0.30000000000000004
    assert rows[0]["settings_given"] == [{"name": "chi", "value": 0.5}, {"name": "k", "value": 1e12},
                                         {"name": "r", "value": 1e10}]
    assert rows[1]["axes"] == [{"name": "chi", "value": 0.30000000000000004}]


@pytest.mark.parametrize("which", ["0", "1", "key"])
def test_the_printed_command_reproduces_the_row_bit_for_bit(swept, capsys, which):
    root, out, rows = swept
    row = rows[1] if which == "key" else rows[int(which)]
    capsys.readouterr()
    assert main(["sweep", "show", str(out), row["key"] if which == "key" else which]) == 0
    line = capsys.readouterr().out.strip()
    argv = shlex.split(line)
    assert argv[:3] == ["selfimpact", "simulate", "paper"] and line.count("\n") == 0
    assert f"--set chi={row['p_chi']!r}" in line and "--x0=-1.0,-1.0,0.0,0.0" in line and "--rtol 1e-09" in line
    target = root / f"run-{which}.npz"
    assert main([*argv[1:], "--out", str(target)]) == 0
    arrays, meta = results.load(target)
    assert arrays["x"][-1].tolist() == row["x_final"]                         # exactly, every component
    assert len(meta["impacts"]) == row["impacts"] and row["impacts"] > 0
    assert float(arrays["series_energy"][-1]) == row["energy_final"]
    assert meta["parameters"]["given"]["chi"] == row["p_chi"]


def test_show_refuses_a_missing_row_or_dataset_in_one_line(swept, tmp_path, capsys):
    _, out, _ = swept
    for argv, words in ((["7"], ["row '7': not in", "2 rows, indices 0..1"]),
                        (["deadbeefdeadbeef"], ["row 'deadbeefdeadbeef'"]),
                        ([], ["allowed `selfimpact sweep show DIR ROW`"])):
        assert main(["sweep", "show", str(out), *argv]) == 2
        err = capsys.readouterr().err
        assert err.startswith("selfimpact sweep: error: sweep show: ") and err.count("\n") == 1
        for w in words:
            assert w in err
    assert main(["sweep", "show", str(tmp_path / "none"), "0"]) == 2
    assert "none/sweep.json: missing" in capsys.readouterr().err


def test_a_scene_file_given_with_scene_runs_and_its_content_is_recorded(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "knee3.toml").write_text(knee3())
    (tmp_path / "c.toml").write_text('name = "c"\nscene = "paper"\nt_end = 0.4\n[grid]\n"knee.chi" = [0.7]\n')
    assert main(["sweep", "c.toml", "--scene", "knee3.toml", "--workers", "1", "--out", "ds", "--no-figures"]) == 0
    info = dataset.read_meta(tmp_path / "ds")
    assert info["scene"] == str(tmp_path / "knee3.toml")
    assert info["scene_sha256"] == runner.task.scene_digest(str(tmp_path / "knee3.toml"))
    (row,) = dataset.read_runs(tmp_path / "ds").to_pylist()
    assert row["scene"] == info["scene"] and row["verdict"] == "pass"
    capsys.readouterr()
    assert main(["sweep", "show", "ds", "0"]) == 0
    assert shlex.split(capsys.readouterr().out)[2] == str(tmp_path / "knee3.toml")
    # the scene file changes: a resume is refused before anything runs
    s = sp.load(tmp_path / "c.toml").with_scene("knee3.toml")
    (tmp_path / "knee3.toml").write_text(knee3() + "\n# edited\n")
    points = s.plan([-1.0, -1.0, 0.5, 0.0, 0.0, 0.0])
    with pytest.raises(dataset.DatasetError, match=r"scene's content \(sha256\) is '[0-9a-f]{16}"):
        dataset.check(tmp_path / "ds", runner.meta(s, len(points)), resume=True)
    assert np.isfinite(row["energy_final"])
