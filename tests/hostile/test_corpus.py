"""A hostile-input corpus over the command line and the Python API, each case with its expected outcome class.

Classes:
- ``refused``: exit 2 (or SettingError) with a message naming the input and what is allowed; nothing is
  run or written; never a traceback;
- ``flagged``: the run completes and a named check reports it (exit 3 for a failed check, or 0 with a
  named warning);
- ``correct``: the run completes and passes its checks.
No case may end in a traceback, leave a partial or mixed file, or write outside the requested folder.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from selfimpact.cli import main
from selfimpact.runtime import Model, SettingError, SolverOptions, simulate

SHORT = ["--t-end", "0.05", "--no-progress"]

# (argv after `simulate paper`, words the message must contain)
REFUSED_CLI = [
    (["--t-end", "-1"], "t_end"), (["--t-end", "0"], "t_end"), (["--t-end", "nan"], "t_end"),
    (["--t-end", "inf"], "t_end"), (["--t-end", "abc"], "--t-end"), (["--t-end", "1e-16"], "dt_out"),
    (["--t-end", "1e300"], "samples"), (["--t-end", "1e9"], "samples"),
    (["--dt-out", "0"], "dt_out"), (["--dt-out", "-1e-3"], "dt_out"), (["--dt-out", "nan"], "dt_out"),
    (["--dt-out", "x"], "--dt-out"), (["--dt-out", "2", "--t-end", "1"], "dt_out"),
    (["--rtol", "0"], "rtol"), (["--rtol", "1"], "rtol"), (["--rtol", "-1e-8"], "rtol"), (["--rtol", "nan"], "rtol"),
    (["--rtol", "x"], "--rtol"), (["--atol", "0"], "atol"), (["--atol", "2"], "atol"),
    (["--atol", "inf"], "atol"),
    (["--max-step", "0"], "max_step"), (["--max-step", "-1"], "max_step"),
    (["--max-step", "x"], "--max-step"),
    (["--max-steps", "0"], "max_num_steps"), (["--max-steps", "-5"], "max_num_steps"),
    (["--max-steps", "1.5"], "--max-steps"), (["--max-order", "0"], "max_order"), (["--max-order", "6"], "max_order"),
    (["--max-order", "two"], "--max-order"), (["--method", "rk"], "--method"),
    (["--method", "adams", "--solver", "idas"], "method"), (["--linear-solver", "ldl"], "--linear-solver"),
    (["--linear-solver", "magic"], "--linear-solver"), (["--solver", "rk4"], "--solver"),
    (["--mode", "soft"], "--mode"), (["--set", "chi=2"], "chi"), (["--set", "chi=0"], "chi"),
    (["--set", "chi=-0.5"], "chi"), (["--set", "chi=nan"], "chi"),
    (["--set", "chi=inf"], "chi"), (["--set", "chi=abc"], "chi"), (["--set", "chi"], "NAME=VALUE"),
    (["--set", "=0.8"], "NAME=VALUE"), (["--set", "k=0"], "k"), (["--set", "k=-1e12"], "k"), (["--set", "r=0"], "r"),
    (["--set", "r=-1"], "r"), (["--set", "c=-1"], "c"), (["--set", "m1=1"], "baked"), (["--set", "foo=1"], "foo"),
    (["--set", "chi=0.8", "--set", "chi=0.5"], "twice"), (["--set", "chi=0.8", "--set", "c=1"], "one of them"),
    (["--set", "k=1e12 ; rm -rf /"], "not a number"), (["--set", "chi=__import__('os')"], "not a number"),
    (["--x0", "1,2"], "--x0"), (["--x0", "a,b,c,d"], "--x0"), (["--x0", "1,2,3,4,5"], "--x0"),
    (["--x0", "nan,0,0,0"], "--x0"), (["--x0", "inf,0,0,0"], "--x0"), (["--x0", ""], "--x0"),
    (["--x0", "0.1,0.5,0,0", "--mode", "rigid"], "penetration"),
    (["--x0", "0,1e-6,0,0"], "penetration"), (["--t-end", "5e-13", "--dt-out", "1e-13"], "dt_out"),
    (["--dt-out", "1e-11"], "dt_out"), (["--max-steps", str(2**31)], "max_num_steps"),
]
REFUSED_SCENES = [("nonexistent", "no generated CasADi module"), ("../etc", "no generated CasADi module"),
                  ("/", "no generated CasADi module"), ("embedded", "no generated CasADi module"),
                  ("paper\x00", "a scene name has"), ("a" * 300, "a scene name has"), ("pa per", "a scene name has"),
                  ("p\u00e4per", "a scene name has"), ("paper;ls", "a scene name has")]


def _cli(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:      # argparse's own refusals (exit 2)
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("argv, words", REFUSED_CLI)
def test_cli_refuses(argv, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli(["simulate", "paper", *argv, "--out", str(tmp_path / "r.npz"), "--no-progress"], capsys)
    assert code == 2, (out, err)
    assert words in err and "Traceback" not in err + out
    assert list(tmp_path.iterdir()) == []          # nothing written


@pytest.mark.parametrize("scene, words", REFUSED_SCENES)
def test_cli_refuses_scenes(scene, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli(["simulate", scene, *SHORT], capsys)
    assert code == 2 and words in err and "Traceback" not in err + out


@pytest.mark.parametrize("out, words", [("r.txt", "ending in .npz"), ("missing/r.npz", "does not exist"),
                                        ("", "ending in .npz")])
def test_cli_refuses_outputs(out, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _cli(["simulate", "paper", *SHORT, "--out", out], capsys)
    assert code == 2 and words in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("flag, name", [("--csv", "runs.csv"), ("--csv", "runs_impacts.csv"), ("--mat", "runs.mat"),
                                        ("--out", "runs.npz")])
def test_an_output_that_is_a_folder_is_refused_before_the_run(flag, name, tmp_path, capsys, monkeypatch):
    """A folder where a file would go, even with --force: refused at once (a --csv folder failed after the run)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / name).mkdir()
    target = name if flag != "--csv" else "runs.csv"
    code, out, err = _cli(["simulate", "paper", *SHORT, flag, target, "--force"], capsys)
    assert code == 2 and "not a file" in err + out and "Traceback" not in err + out and "checks:" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_a_folder_named_like_a_shipped_scene_is_not_loaded(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    evil = tmp_path / "paper"
    evil.mkdir()
    (evil / "paper_casadi.py").write_text("raise SystemExit('the folder in the current directory ran')\n")
    code, out, err = _cli(["simulate", "paper", *SHORT], capsys)
    assert code == 0 and "scene paper" in out and "ran" not in err


# -- flagged and correct runs ------------------------------------------------------------------------------

FLAGGED_CLI = [
    (["--set", "chi=0.8", "--set", "r=10", "--t-end", "0.3"], 3, "far too soft"),
    (["--set", "chi=0.8", "--set", "r=10", "--t-end", "0.3"], 3, "switch_too_soft"),
    (["--set", "chi=0.8", "--rtol", "0.9", "--atol", "0.9", "--t-end", "0.3"], 3, "check failed"),
    # the examples: chi_eff 0.845 for a nominal 0.8 (r v / omega0 = 0.36 < 1: the switch sits near 1/2);
    # 0.8397 .. 0.8438 measured from the samples (runtime/bracket.py; the same to 5e-5 at 4x the RK4 steps and
    # at a 100x tighter run), 0.8435 .. 0.8482 by the old re-integration, whose rtol acts on |theta| ~ 1 rad
    # against a 1.6e-9 rad penetration
    (["--set", "chi=0.8", "--set", "k=1e15", "--set", "r=1e8", "--t-end", "0.6"], 3, "check failed: switch_too_soft"),
    (["--set", "chi=0.8", "--set", "k=1e15", "--set", "r=1e8", "--t-end", "0.6"], 3, "measured chi_eff 0.839"),
    (["--set", "chi=0.8", "--set", "r=1e8", "--t-end", "0.6"], 0, "warning: switch_too_soft"),
    # links spinning at 1e4 rad/s graze the stopper at ~0.01 rad/s: no impact is resolved by the switch. The
    # fastest graze of this chaotic run moved between 0.008 and 0.012 rad/s with rounding-level changes of the
    # model, across omega0 / r = 0.0117 rad/s at r = 1e10 (fail / warn); r = 1e9 puts them a decade below
    (["--set", "chi=1", "--set", "r=1e9", "--x0", "0,0,1e4,1e4", "--t-end", "0.005", "--dt-out", "1e-4"], 3,
     "switch_too_soft"),
    (["--set", "chi=0.8", "--set", "r=1e14", "--t-end", "0.3"], 0, "warning: switch_step"),
    (["--set", "chi=0.8", "--set", "r=10", "--mode", "rigid", "--t-end", "0.3"], 0, "checks: pass"),
]


@pytest.mark.parametrize("argv, code, words", FLAGGED_CLI)
def test_cli_flags(argv, code, words, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    got, out, err = _cli(["simulate", "paper", *argv, "--no-progress", "--out", str(tmp_path / "r.npz")], capsys)
    assert got == code, (out, err)
    assert words in out + err and "Traceback" not in out + err
    meta = json.loads((tmp_path / "r.json").read_text())
    assert meta["checks"]["status"] in (("fail",) if code == 3 else ("pass", "warn"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "r.npz"]


CORRECT_CLI = [
    ["--x0", "-1,-1,0,0"], ["--x0=-1,-1,0,0"], ["--x0", "-0.5,-0.5,0,0", "--set", "chi=0.5"],
    ["--mode", "rigid"], ["--solver", "idas"], ["--method", "adams"], ["--linear-solver", "csparse"],
    ["--linear-solver", "lsqr"], ["--max-order", "2"], ["--set", "c=0.05"], ["--set", "chi=1e-3"],
    ["--dt-out", "0.003"], ["--t-end", "0.0501"], ["--no-impacts"],
]


@pytest.mark.parametrize("argv", CORRECT_CLI)
def test_cli_correct(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli(["simulate", "paper", "--t-end", "0.05", *argv, "--no-progress"], capsys)
    assert code == 0, (out, err)
    assert "checks: pass" in out and "Traceback" not in out + err
    assert list(tmp_path.iterdir()) == []          # no --out: nothing written


def test_dt_out_is_the_grid(tmp_path, capsys):
    code, _, _ = _cli(["simulate", "paper", "--dt-out", "0.3", "--t-end", "1", "--no-progress",
                       "--out", str(tmp_path / "g.npz")], capsys)
    from selfimpact.runtime import results
    arrays, meta = results.load(tmp_path / "g.npz")
    assert code == 0 and np.allclose(arrays["t"], [0, 0.3, 0.6, 0.9, 1.0], rtol=0, atol=1e-12)
    assert meta["solver"]["dt_out"] == 0.3


# -- outputs: never overwritten, never mixed ------------------------------------------------------------

def test_an_existing_result_is_kept_unless_forced(tmp_path, capsys):
    out = tmp_path / "r.npz"
    assert _cli(["simulate", "paper", *SHORT, "--out", str(out)], capsys)[0] == 0
    before = out.read_bytes()
    code, _, err = _cli(["simulate", "paper", *SHORT, "--set", "chi=0.5", "--out", str(out)], capsys)
    assert code == 2 and "exists" in err and "--force" in err and out.read_bytes() == before
    assert _cli(["simulate", "paper", *SHORT, "--set", "chi=0.5", "--out", str(out), "--force"], capsys)[0] == 0
    from selfimpact.runtime import results
    _, meta = results.load(out)
    side = json.loads((tmp_path / "r.json").read_text())
    assert meta["run_id"] == side["run_id"] and side["parameters"]["given"]["chi"] == 0.5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "r.npz"]


def test_two_concurrent_runs_on_one_output_leave_one_runs_pair(tmp_path):
    out = tmp_path / "r.npz"
    cmd = [sys.executable, "-m", "selfimpact.cli", "simulate", "paper", "--t-end", "0.2", "--no-progress",
           "--out", str(out), "--force"]
    procs = [subprocess.Popen([*cmd, "--set", f"chi={chi}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for chi in (0.8, 0.5)]
    for p in procs:
        p.communicate(timeout=120)
    from selfimpact.runtime import results
    _, meta = results.load(out)
    side = json.loads((tmp_path / "r.json").read_text())
    assert meta["run_id"] == side["run_id"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "r.npz"]


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_and_saves_it_marked_interrupted(sig, code, tmp_path):
    out = tmp_path / "r.npz"
    p = subprocess.Popen([sys.executable, "-m", "selfimpact.cli", "simulate", "paper", "--set", "chi=0.4",
                          "--t-end", "600", "--no-progress", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(5.0)          # past start-up (imports, model load) and into the integration
    p.send_signal(sig)
    t0 = time.perf_counter()
    _, err = p.communicate(timeout=60)
    stopped = time.perf_counter() - t0
    assert p.returncode == code, err
    assert "Traceback" not in err and "interrupted" in err
    assert stopped < 10       # generous on a loaded machine; measured well under a second alone
    meta = json.loads((tmp_path / "r.json").read_text())
    assert meta["status"] == "interrupted" and meta["t_reached"] < 600
    assert sorted(q.name for q in tmp_path.iterdir()) == ["r.json", "r.npz"]   # no temp files


# -- the Python API -------------------------------------------------------------------------------------

BAD_VALUES = ["0.8", {"a": 1}, complex(0.8, 0), True, None, [0.8], float("nan")]


@pytest.fixture(scope="module")
def paper():
    return Model.load("paper")


@pytest.mark.parametrize("value", BAD_VALUES)
@pytest.mark.parametrize("name", ["chi", "k", "r", "c"])
def test_api_refuses_bad_settings(paper, name, value):
    with pytest.raises(SettingError, match=name):
        paper.parameters({name: value})


@pytest.mark.parametrize("value", ["1", {"a": 1}, complex(1, 0), True, [1.0], float("inf"), -1.0, 0.0, 10**400])
def test_api_refuses_bad_t_end(paper, value):
    with pytest.raises(SettingError, match="t_end"):
        simulate(paper, {"chi": 0.8}, t_end=value)


@pytest.mark.parametrize("value", ["-1,-1,0,0", {"a": 1}, [1, 2, 3], [1, 2, 3, 4, 5], [complex(1, 1), 0, 0, 0],
                                   [math.nan, 0, 0, 0], [[1, 2], [3, 4]], [True, False, True, False],
                                   [1e300, 0, 0, 0], [0, -1001.0, 0, 0]])
def test_api_refuses_bad_x0(paper, value):
    with pytest.raises(SettingError, match="x0"):
        simulate(paper, {"chi": 0.8}, t_end=0.01, x0=value)


@pytest.mark.parametrize("kwargs, words", [
    ({"options": {"rtol": 1e-8}}, "SolverOptions"), ({"mode": 3}, "mode"), ({"mode": "Rigid"}, "mode"),
    ({"settings": [("chi", 0.8)]}, "settings"), ({"settings": "chi=0.8"}, "settings"), ({"impacts": "yes"}, "impacts"),
    ({"sticking": 1}, "sticking"), ({"settings": {1: 0.8}}, "setting name"), ({"progress": 3}, "progress"),
])
def test_api_refuses_bad_arguments(paper, kwargs, words):
    settings = kwargs.pop("settings", {"chi": 0.8})
    with pytest.raises(SettingError, match=words):
        simulate(paper, settings, t_end=0.01, **kwargs)


@pytest.mark.parametrize("field, value", [
    ("rtol", "1e-8"), ("rtol", True), ("rtol", complex(1e-8)), ("rtol", None), ("atol", [1e-12]),
    ("max_step", "inf"), ("max_num_steps", 1.5), ("max_num_steps", True), ("max_num_steps", "100"),
    ("max_order", 2.0), ("max_order", None), ("dt_out", "0.001"), ("dt_out", {"a": 1}), ("solver", 1),
    ("solver", "CVODES"), ("method", None), ("linear_solver", "ldl"), ("chunk", 0.0), ("max_step", 10**400),
    ("max_num_steps", 10**400), ("max_num_steps", 2**31),
])
def test_api_refuses_bad_solver_options(field, value):
    with pytest.raises(SettingError, match=field):
        SolverOptions(**{field: value}).check()


@pytest.mark.parametrize("name", ["chi", "k", "r"])
def test_api_refuses_an_int_beyond_the_float_range(paper, name):
    """10**400 is a real number float() cannot hold: refused naming the setting (it was an OverflowError)."""
    with pytest.raises(SettingError, match=f"'{name}' = 1000.*401 characters"):
        paper.parameters({name: 10**400})


@pytest.mark.parametrize("mode", ["rigid", "compliant"])
def test_a_start_a_rounding_inside_the_stopper_is_moved_onto_it(paper, mode):
    """Hanging at rest 1e-13 rad inside the knee stop (within the start tolerance): the rigid mode never left
    t = 0 (every step an event at the same instant). Now the start is moved onto the stop, the run says so, and
    it rests: no impact, energy constant to 1e-15 J (a rest state's rounding)."""
    run = simulate(paper, {"chi": 0.8}, t_end=0.05, x0=[0.0, 1e-13, 0.0, 0.0], mode=mode)
    assert run.ok and run.t[-1] == pytest.approx(0.05) and run.impacts == []
    assert run.start_projected == {"knee": 1e-13} and run.x0[1] - run.x0[0] <= 0
    assert np.ptp(run.series["energy"]) < 1e-15 and run.verdict.status == "pass"


def test_api_refuses_a_scene_of_the_wrong_type():
    with pytest.raises(SettingError, match="scene"):
        simulate(42, {"chi": 0.8}, t_end=0.01)


def test_api_takes_numpy_scalars(paper):
    run = simulate(paper, {"chi": np.float32(0.8), "k": np.int64(10**12), "r": np.float64(1e10)},
                   t_end=np.float64(0.2), x0=np.array([-1, -1, 0, 0]),
                   options=SolverOptions(max_num_steps=np.int64(200_000), max_order=np.int32(5)))
    assert run.ok and run.verdict.status == "pass" and len(run.impacts) == 1


def test_the_corpus_is_large():
    n = (len(REFUSED_CLI) + len(REFUSED_SCENES) + 3 + 1 + len(FLAGGED_CLI) + len(CORRECT_CLI) + 1 + 2 + 2
         + len(BAD_VALUES) * 4 + 9 + 10 + 9 + 21 + 2 + 3 + 2 + 4 + 4)
    assert n >= 150, n


def test_a_run_does_not_share_its_start_with_the_model(paper):
    """Changing one run's x0 in place must not move the next run's start (Run.x0 was Model.initial_state)."""
    first = simulate(paper, {"chi": 0.8}, t_end=0.01)
    first.x0[:] = 0.3
    assert np.array_equal(paper.initial_state, [-1.0, -1.0, 0.0, 0.0])
    assert np.array_equal(simulate(paper, {"chi": 0.8}, t_end=0.01).x0, [-1.0, -1.0, 0.0, 0.0])


def test_a_run_that_stops_short_without_a_reason_is_a_failure():
    """A simulator's result that ends before t_end with no failure is made one (a run that reached no time read
    'ok')."""
    from selfimpact.runtime.result import SimResult, Trajectory
    from selfimpact.runtime.simulate import _short

    short = SimResult(Trajectory(np.array([0.0]), np.zeros((1, 4)), None))
    error = _short(short, 5e-3)
    assert error is not None and "before t_end = 0.005" in str(error) and short.status == "failed"
    whole = SimResult(Trajectory(np.array([0.0, 5e-3]), np.zeros((2, 4)), None))
    assert _short(whole, 5e-3) is None and whole.status == "ok"


def test_a_degenerate_geometry_by_set_is_refused(capsys, tmp_path, monkeypatch):
    """J2 = 0 with d2 = 0: the lower link has no inertia about its joint (a ZeroDivisionError once)."""
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli(["simulate", "stress", "--set", "J2=0", "--set", "d2=0", *SHORT], capsys)
    assert code == 2 and "mass matrix is singular" in err and "Traceback" not in out + err


def test_a_scene_file_starting_inside_its_stopper_is_refused(capsys, tmp_path, monkeypatch):
    """The scene's own [initial] 0.2 rad inside the knee stop ran with exit 0 once (energy 19,982 -> 13,809 J)."""
    from selfimpact.runtime import model as runtime_model

    monkeypatch.setattr(runtime_model, "SCENE_CACHE", tmp_path / "cache")
    monkeypatch.chdir(tmp_path)
    text = (runtime_model.GENERATED.parent / "scenes" / "paper.toml").read_text()
    text = text.replace('name = "paper"', 'name = "inside"').replace("[-1.0, -1.0, 0.0, 0.0]", "[-1.0, -0.8, 0.0, 0.0]")
    (tmp_path / "inside.toml").write_text(text)
    code, out, err = _cli(["simulate", "inside.toml", *SHORT], capsys)
    assert code == 2 and "0.2 rad inside the knee stopper" in err and "Traceback" not in out + err


def test_a_c_step_too_long_for_small_links_fails_its_check(capsys, tmp_path, monkeypatch):
    """Links of 0.1 mm at h = 5e-4 s: the C step passed with end rates 66 rad/s off the CVODES rigid run. Run again
    at h/2 its samples change by 0.17 of their scale: step_halving fails the run (exit 3); at h = 1e-5 s the change
    is below its 1e-6 bound and the run passes."""
    from selfimpact.runtime import model as runtime_model

    monkeypatch.setattr(runtime_model, "SCENE_CACHE", tmp_path / "cache")
    monkeypatch.chdir(tmp_path)
    text = (runtime_model.GENERATED.parent / "scenes" / "paper.toml").read_text()
    (tmp_path / "tiny.toml").write_text(text.replace('name = "paper"', 'name = "tiny"')
                                        .replace("length = 0.1", "length = 1e-4"))
    base = ["simulate", "tiny.toml", "--mode", "rigid", "--solver", "cstep", "--t-end", "1", "--no-progress"]
    code, out, err = _cli([*base, "--step", "5e-4"], capsys)
    assert code == 3 and "check failed: step_halving" in out and "Traceback" not in out + err
    code, out, err = _cli([*base, "--step", "1e-5"], capsys)
    assert code == 0 and "step_halving" not in out, out
