"""CSV, MAT and animation exports of a run (analysis/export.py, analysis/animate.py) and their CLI options."""

import shutil

import numpy as np
import pytest

from selfimpact.analysis import animate, export
from selfimpact.cli import main
from selfimpact.runtime.simulate import simulate


@pytest.fixture(scope="module")
def run(paper):
    return simulate(paper, {"chi": 0.8}, t_end=1.0)


def test_csv_round_trip(run, tmp_path):
    samples, impacts = export.write_csv(run, tmp_path / "run.csv")
    assert impacts == tmp_path / "run_impacts.csv"
    names, values = export.read_csv(samples)
    assert names[:5] == ["t", "theta1", "theta2", "omega1", "omega2"]
    assert set(run.series) <= set(names)
    # 17 significant digits: the doubles come back exactly
    assert np.array_equal(values[:, 0], run.trajectory.t) and np.array_equal(values[:, 1:5], run.trajectory.x)
    for name, series in run.series.items():
        assert np.array_equal(values[:, names.index(name)], series)
    header = samples.read_text().splitlines()[0]
    assert header.startswith("t [s],theta1 [rad],") and "energy [J]" in header
    rows = impacts.read_text().splitlines()
    assert len(rows) == 1 + len(run.impacts) >= 5
    assert rows[0].startswith("t [s],duration [s],") and "energy_lost [J]" in rows[0]
    # the impact's angles are the columns theta1, theta2 after the duration, its other fields as they are
    columns = rows[0].split(",")
    assert columns[2:4] == ["theta1 [rad]", "theta2 [rad]"] and columns[-2:] == ["contact [name]", "inertia [kg m^2]"]
    table = np.loadtxt(impacts, delimiter=",", skiprows=1, usecols=range(12))
    fields = ["t", "duration", "theta1", "theta2"] + [f for f in run.impacts[0].as_dict() if f != "angles"][2:10]
    for j, name in enumerate(fields):
        assert np.array_equal(table[:, j], [getattr(im, name) for im in run.impacts]), name


def test_mat_round_trip(run, tmp_path):
    scipy_io = pytest.importorskip("scipy.io")
    path = export.write_mat(run, tmp_path / "run.mat")
    m = scipy_io.loadmat(path)
    assert np.array_equal(m["t"][:, 0], run.trajectory.t) and np.array_equal(m["x"], run.trajectory.x)
    for name, series in run.series.items():
        assert np.array_equal(m[name][:, 0], series), name
    imp = m["impacts"][0, 0]
    for name in ("t", "chi", "energy_lost", "v_before", "duration"):
        assert np.array_equal(imp[name][:, 0], [getattr(im, name) for im in run.impacts]), name
    assert str(m["units"][0, 0]["energy"][0]) == "J" and str(m["scene"][0]) == "paper"
    assert m["parameters"][0, 0]["chi"][0, 0] == pytest.approx(0.8, abs=1e-12)


def test_gif_has_the_expected_frames_and_size(run, tmp_path):
    image = pytest.importorskip("PIL.Image")
    path = animate.animate(run, tmp_path / "run.gif", fps=10, size=(6.0, 3.0), dpi=50)
    with image.open(path) as gif:
        # 1 s at 10 frames per second: frames at 0, 0.1, ..., 1.0 s
        assert gif.n_frames == 11 == len(animate.frame_times(0.0, 1.0, 10, 1.0))
        assert gif.size == (300, 150)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temporary left


def test_existing_files_are_kept_without_force(run, tmp_path):
    path = tmp_path / "run.csv"
    export.write_csv(run, path)
    with pytest.raises(export.ExportError, match="exists"):
        export.write_csv(run, path)
    export.write_csv(run, path, force=True)


def test_mp4_without_ffmpeg_says_so(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(export.ExportError, match="MP4 needs ffmpeg"):
        animate.check_animation(tmp_path / "run.mp4")


def test_mat_without_scipy_says_so(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def no_scipy(name, *args, **kwargs):
        if name.startswith("scipy"):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_scipy)
    with pytest.raises(export.ExportError, match="needs scipy.*pip install scipy"):
        export.check_mat(tmp_path / "run.mat")


def test_cli_writes_every_export(tmp_path, capsys):
    pytest.importorskip("scipy.io")
    csv, mat, gif = tmp_path / "r.csv", tmp_path / "r.mat", tmp_path / "r.gif"
    assert main(["simulate", "paper", "--t-end", "0.4", "--no-progress", "--csv", str(csv), "--mat", str(mat),
                 "--animate", str(gif)]) == 0
    out = capsys.readouterr().out
    for p in (csv, tmp_path / "r_impacts.csv", mat, gif):
        assert p.stat().st_size > 100 and f"{p}" in out
    names, values = export.read_csv(csv)
    assert values.shape == (401, len(names)) and values[-1, 0] == pytest.approx(0.4)


@pytest.mark.parametrize("option, name, existing, words", [
    ("--csv", "r.txt", False, ["--csv", "ending in .csv"]),
    ("--mat", "r.csv", False, ["--mat", "ending in .mat"]),
    ("--animate", "r.png", False, ["--animate", ".gif or .mp4"]),
    ("--csv", "r.csv", True, ["exists", "--force"]),
    ("--animate", "r.gif", True, ["exists", "--force"]),
])
def test_cli_refusals_exit_2_and_write_nothing(option, name, existing, words, tmp_path, capsys):
    target = tmp_path / name
    if existing:
        target.write_text("keep me")
    assert main(["simulate", "paper", "--t-end", "0.1", option, str(target)]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert [p.name for p in tmp_path.iterdir()] == ([name] if existing else [])
    if existing:
        assert target.read_text() == "keep me"
