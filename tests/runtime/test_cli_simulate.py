"""`selfimpact simulate`: outputs, sidecar, figures, and every bad input rejected with its name."""

import json

import numpy as np
import pytest

from selfimpact.cli import main
from selfimpact.runtime import results


def test_simulate_saves_npz_sidecar_and_figures(tmp_path, capsys):
    out = tmp_path / "run.npz"
    code = main(["simulate", "paper", "--set", "chi=0.8", "--t-end", "2.0", "--out", str(out), "--plot"])
    assert code == 0
    arrays, meta = results.load(out)
    assert arrays["x"].shape == (2001, 4) and arrays["t"][-1] == pytest.approx(2.0)
    assert meta["scene"] == "paper" and meta["parameters"]["given"]["chi"] == 0.8
    assert meta["parameters"]["values"]["c"] == pytest.approx(1269.855, rel=1e-6)
    assert len(meta["impacts"]) == len(arrays["impact_t"]) >= 5
    assert {"t", "chi", "duration", "energy_lost"} <= set(meta["impacts"][0])
    s = meta["summary"]
    assert s["cycles"] >= 1 and s["energy_final"] == pytest.approx(arrays["series_energy"][-1])
    assert meta["failure"] is None and meta["versions"]["casadi"]
    for name in ("waveform", "phase", "energy_momentum"):
        assert (tmp_path / f"run_{name}.png").stat().st_size > 10_000
    assert "measured chi_eff" in capsys.readouterr().out
    json.loads(out.with_suffix(".json").read_text())  # strict JSON (no NaN)


def test_a_failed_run_is_saved_and_exits_non_zero(tmp_path, capsys):
    out = tmp_path / "fail.npz"
    code = main(["simulate", "paper", "--t-end", "1", "--max-steps", "50", "--out", str(out)])
    assert code == 1
    assert "CV_TOO_MUCH_WORK" in capsys.readouterr().err
    arrays, meta = results.load(out)
    assert meta["failure"]["t"] == pytest.approx(0.187) and arrays["t"][-1] == pytest.approx(0.187)
    assert np.all(np.isfinite(arrays["x"]))


@pytest.mark.parametrize("argv, words", [
    (["--set", "q=1"], ["'q'", "chi, c, k, r"]),
    (["--set", "chi=2"], ["chi", "0 < chi <= 1"]),
    (["--set", "chi=0.5", "--set", "c=3"], ["one of them"]),
    (["--set", "chi=0.5", "--set", "chi=0.6"], ["chi given twice"]),
    (["--solver", "euler"], ["--solver", "'cvodes', 'idas', 'cstep'"]),
    (["--solver", "cstep"], ["solver = 'cstep'", "only in the rigid mode"]),
    (["--solver", "cstep", "--mode", "rigid", "--step", "3e-4"], ["step = 0.0003", "dt_out a whole multiple"]),
    (["--mode", "fast"], ["--mode", "'compliant', 'rigid'"]),
    (["--t-end", "-1"], ["t_end", "t_end > 0"]),
    (["--t-end", "nan"], ["t_end", "t_end > 0"]),
    (["--rtol", "2"], ["rtol", "0 < value < 1"]),
    (["--max-order", "9"], ["max_order", "1, 2, 3, 4 or 5"]),
    (["--dt-out", "0"], ["dt_out", "dt_out > 0"]),
    (["--out", "/nonexistent-dir/run.npz"], ["/nonexistent-dir", "does not exist"]),
    (["--out", "run.txt"], ["run.txt", ".npz"]),
])
def test_bad_inputs_are_rejected_with_their_name(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(["simulate", "paper", "--t-end", "0.1", *argv] if "--t-end" not in argv
                    else ["simulate", "paper", *argv])
    except SystemExit as exc:     # argparse's own refusal of a choice
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert not list(tmp_path.iterdir())  # nothing written


def test_unknown_scene_and_malformed_set(capsys):
    assert main(["simulate", "nowhere"]) == 2
    assert "no generated CasADi module" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["simulate", "paper", "--set", "chi"])
    assert info.value.code == 2
    assert "NAME=VALUE" in capsys.readouterr().err


def test_rigid_mode_on_the_c_step_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "run.npz"
    code = main(["simulate", "paper", "--mode", "rigid", "--solver", "cstep", "--t-end", "2", "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "rigid (events, C step)" in text and "20000 fixed steps of 0.0001 s, 13 events" in text
    meta = json.loads(out.with_suffix(".json").read_text())
    from selfimpact.runtime import SolverOptions

    assert meta["solver"]["solver"] == "cstep" and meta["solver"]["step"] == SolverOptions().step   # the default
    assert len(meta["impacts"]) == 13 and meta["checks"]["status"] == "pass"
