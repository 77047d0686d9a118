"""`selfimpact sweep` end to end on a local cluster, and every bad input refused with exit 2."""

import json

import numpy as np
import pytest

from selfimpact.cli import main
from selfimpact.sweep import dataset

SMALL = """
name = "small"
scene = "paper"
t_end = 2.0
figures = ["bifurcation"]
[settings]
k = 1e12
[grid]
chi = [0.8, 1.0]
max_num_steps = [50, 200000]
[record]
trajectory = true
dt = 0.01
"""


def _err(capsys):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_a_local_sweep_records_failures_resumes_and_draws(write_spec, tmp_path, capsys):
    spec = write_spec(SMALL)
    out = tmp_path / "ds"
    assert main(["sweep", str(spec), "--workers", "2", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "4 runs of scene paper (0 already in" in captured.err and "on 2 workers" in captured.err
    assert "dashboard: http://127.0.0.1:" in captured.err and "[4/4] 2 failed" in captured.err
    assert "4 runs in" in captured.out and "2 failed; verdicts: error 2, pass 2" in captured.out
    t = dataset.read_runs(out)
    rows = sorted(t.to_pylist(), key=lambda r: r["index"])
    assert [(r["p_chi"], r["opt_max_num_steps"]) for r in rows] == [(0.8, 50), (0.8, 200000), (1.0, 50),
                                                                    (1.0, 200000)]
    for r in rows:
        if r["opt_max_num_steps"] == 50:
            assert r["verdict"] == "error" and "CV_TOO_MUCH_WORK" in r["error"] and r["t_reached"] < 0.5
        else:
            assert r["verdict"] == "pass" and r["error"] is None and r["t_reached"] == pytest.approx(2.0)
            assert r["cycles"] == 1 and r["impacts_per_cycle"] == [5] and r["attempts"] == 1
            assert r["model_loads"] == 1
    e08, e1 = rows[1]["energy_final"], rows[3]["energy_final"]
    assert e1 == pytest.approx(rows[3]["energy_initial"], abs=1e-7)    # chi = 1 keeps its energy [J]
    assert rows[1]["energy_initial"] - e08 == pytest.approx(rows[1]["energy_lost_impacts"], rel=1e-5)
    assert 0.019 < rows[1]["energy_initial"] - e08 < 0.021 and rows[1]["chi_eff_mean"] == pytest.approx(0.8, abs=1e-3)
    arrays = {a["key"]: a for a in dataset.read_arrays(out).to_pylist()}
    assert set(arrays) == {r["key"] for r in rows}
    ok = arrays[rows[1]["key"]]
    np.testing.assert_allclose(np.diff(ok["t"]), 0.01, atol=1e-12)
    assert ok["energy"][-1] == pytest.approx(e08, abs=1e-12)
    assert (out / "figures" / "bifurcation.png").stat().st_size > 10_000
    assert json.loads((out / "sweep.json").read_text())["planned"] == 4 and (out / "spec.toml").exists()

    assert main(["sweep", str(spec), "--workers", "1", "--out", str(out), "--resume", "--no-figures"]) == 0
    assert "0 runs in" in capsys.readouterr().out and dataset.read_runs(out).num_rows == 4
    assert main(["sweep", str(spec), "--out", str(out)]) == 2
    assert "already holds a sweep dataset; allowed --resume" in _err(capsys)
    assert main(["sweep", str(spec), "--out", str(out), "--quick", "--resume"]) == 2
    assert "runs that this plan does not name" in _err(capsys)
    assert main(["sweep", str(spec), "--out", str(out), "--figures-only"]) == 0


BAD_SPECS = [
    ("scene = 'paper'\nt_end = 1.0\n[grid]\nchi = [1.5]\n", ["point 0 (chi = 1.5)", "setting 'chi' = 1.5",
                                                             "allowed"]),
    ("scene = 'nosuch'\nt_end = 1.0\n[grid]\nchi = [0.5]\n", ["scene = 'nosuch'", "generated scenes"]),
    ("scene = 'paper'\nt_end = 1.0\n[grid]\ntheta1 = [-1.0]\nknee = [0.5]\n", ["penetration of the knee stopper",
                                                                              "allowed a start with every"]),
    ("scene = 'paper'\nt_end = 1.0\n[grid]\nchi = [0.5, 0.5]\n", ["the same run as point 0"]),
    ("scene = 'paper'\nt_end = 1.0\n[grid]\nm1 = [0.5]\n", ["setting 'm1' = 0.5", "free parameters"]),
    ("scene = 'paper'\nt_end = 1.0\n[solver]\nsolver = 'ode45'\n[grid]\nchi = [0.5]\n",
     ["solver option solver = 'ode45'", "cvodes"]),
    ("scene = 'paper'\nt_end = 1e9\n[grid]\nchi = [0.5]\n", ["t_end = 1000000000.0", "0 < t_end <= 10000 s"]),
    ("scene = 'paper'\nt_end = 1.0\nlimit = 3\n[grid]\nchi = [0.5]\n", ["limit = 3: unknown key", "allowed name"]),
    ("scene = paper\n", ["not valid TOML"]),
    ("scene = 'paper'\nt_end = 1.0\n[solver]\nsolver = 'cstep'\n[grid]\nchi = [0.5]\n",
     ["solver = 'cstep': allowed only in the rigid mode"]),
    ("scene = 'stress'\nmode = 'rigid'\nt_end = 1.0\n[solver]\nsolver = 'cstep'\n[grid]\nk = [1e12]\n",
     ["scene 'stress': solver option solver = 'cstep' needs the scene's generated C step"]),
    ("scene = 'paper'\nmode = 'rigid'\nt_end = 1.0\n[solver]\nsolver = 'cstep'\n[grid]\nstep = [3e-4]\n",
     ["point 0 (step = 0.0003)", "solver option step = 0.0003"]),
]


@pytest.mark.parametrize("body, words", BAD_SPECS, ids=[w[0] for _, w in BAD_SPECS])
def test_bad_specs_exit_2_naming_key_value_and_range(write_spec, tmp_path, capsys, body, words):
    assert main(["sweep", str(write_spec(body)), "--out", str(tmp_path / "o")]) == 2
    err = _err(capsys)
    assert err.startswith("selfimpact sweep: error: ")
    for w in words:
        assert w in err
    assert not (tmp_path / "o").exists()   # refused before anything was written or started


@pytest.mark.parametrize("args, words", [
    (["--scheduler", "localhost"], ["--scheduler 'localhost'", "HOST:PORT"]),
    (["--scheduler", "tcp://127.0.0.1:99999"], ["PORT 1..65535"]),
    (["--scheduler", "tcp://127.0.0.1:1", "--timeout", "2"], ["no dask scheduler answered within 2 s"]),
    (["--resume", "--force"], ["allowed one of them"]),
    (["--timeout", "-1"], ["--timeout -1.0", "> 0"]),
])
def test_bad_options_exit_2(write_spec, tmp_path, capsys, args, words):
    spec = write_spec("scene = 'paper'\nt_end = 0.3\n[grid]\nchi = [0.8]\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), *args]) == 2
    err = _err(capsys)
    for w in words:
        assert w in err


def test_argparse_rejects_a_bad_worker_count(capsys):
    with pytest.raises(SystemExit) as info:
        main(["sweep", "x.toml", "--workers", "0"])
    assert info.value.code == 2 and "--workers: '0': allowed a positive integer" in capsys.readouterr().err


def test_a_missing_spec_file_exits_2(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.toml")]) == 2
    assert "cannot be read" in _err(capsys)
