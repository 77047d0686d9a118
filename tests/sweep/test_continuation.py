"""Natural-parameter continuation (``[continuation]``): the plan's order and predecessors, what the spec refuses,
and a real continued sweep on a local cluster whose every run starts exactly where its predecessor ended and is
reproduced bit for bit by the command ``sweep show`` prints."""

import shlex

import pytest

from selfimpact.cli import main
from selfimpact.runtime import results
from selfimpact.sweep import dataset
from selfimpact.sweep import spec as sp

X0 = (-1.0, -1.0, 0.0, 0.0)


def _spec(continuation, grid=None, **extra):
    return sp.parse({"scene": "paper", "t_end": 1.0, "grid": grid or {"chi": [0.7, 0.5, 0.6]},
                     "continuation": continuation, **extra})


def _order(points):
    return [(p.index, p.branch, dict(p.settings)["chi"], p.previous) for p in points]


def test_both_goes_up_then_back_down_from_the_top_each_run_after_its_predecessor():
    points = _spec({"axis": "chi"}).plan(X0)
    assert _order(points) == [(0, "up", 0.5, None), (1, "up", 0.6, 0), (2, "up", 0.7, 1),
                              (3, "down", 0.6, 2), (4, "down", 0.5, 3)]
    keys = {sp.point_key(_spec({"axis": "chi"}), p) for p in points}
    assert len(keys) == 5          # chi = 0.6 up and down are two runs: their starts differ
    assert [p.chain for p in points][-1] == (0.5, 0.6, 0.7, 0.6, 0.5)
    assert _order(_spec({"direction": "down"}).plan(X0)) == [(0, "down", 0.7, None), (1, "down", 0.6, 0),
                                                             (2, "down", 0.5, 1)]
    assert [p.x0 for p in points] == [X0] * 5     # the plan's start; a continued run's is set when it runs


def test_quick_keeps_the_continued_axis_two_values_at_least():
    spec = _spec({"axis": "chi", "direction": "up"}, grid={"chi": [0.5, 0.6, 0.7, 0.8, 0.9], "r": [1e9, 1e10]},
                 quick={"points": 2})
    points = spec.plan(X0, quick=True)
    assert [(dict(p.settings)["r"], dict(p.settings)["chi"], p.previous) for p in points] == [
        (1e9, 0.5, None), (1e9, 0.9, 0)]


def test_every_line_of_the_other_axes_is_a_continuation_of_its_own():
    points = _spec({"axis": "chi", "direction": "up"}, grid={"k": [1e7, 1e8], "chi": [0.5, 0.6]}).plan(X0)
    assert [(p.index, dict(p.settings)["k"], dict(p.settings)["chi"], p.previous) for p in points] == [
        (0, 1e7, 0.5, None), (1, 1e7, 0.6, 0), (2, 1e8, 0.5, None), (3, 1e8, 0.6, 2)]


@pytest.mark.parametrize("continuation, grid, extra, words", [
    ({"axis": "r"}, None, {}, ["continuation.axis = 'r'", "allowed a scene parameter swept in [grid]: chi"]),
    ({"axis": "theta1"}, {"theta1": [0.0, 0.1], "chi": [0.5, 0.6]}, {},
     ["set by the previous run's end state", "allowed a scene parameter swept in [grid]: chi"]),
    ({}, {"k": [1e7, 1e8], "chi": [0.5, 0.6]}, {}, ["continuation.axis: not given", "k, chi"]),
    ({"axis": "chi", "direction": "sideways"}, None, {}, ["continuation.direction = 'sideways'", "up | down | both"]),
    ({"axis": "chi", "step": 2}, None, {}, ["continuation.step"]),
    ({"axis": "chi"}, {"chi": [0.5]}, {}, ["the grid gives it 1 value; allowed at least 2"]),
    ({"axis": "chi"}, None, {"sample": {"n": 3, "ranges": {"k": [1e7, 1e8]}}}, ["[continuation] with [sample]"]),
    ("chi", None, {}, ["continuation"]),
    ({"axis": "chi"}, {"chi": [0.7, 0.7, 0.8]}, {}, ["chi = 0.7 more than once", "allowed distinct values"]),
])
def test_a_bad_continuation_names_the_key_the_value_and_what_is_allowed(continuation, grid, extra, words):
    with pytest.raises(sp.SpecError) as err:
        _spec(continuation, grid, **extra)
    for w in words:
        assert w in str(err.value)


CONTINUED = """
name = "loop"
scene = "paper"
t_end = 0.3
x0 = [-1.0, -1.0, 0.0, 0.0]
[settings]
k = 1e12
r = 1e10
[solver]
rtol = 1e-9
[grid]
chi = [0.5, 0.8]
[continuation]
axis = "chi"
"""


@pytest.fixture(scope="module")
def continued(tmp_path_factory):
    root = tmp_path_factory.mktemp("continuation")
    (root / "s.toml").write_text(CONTINUED)
    out = root / "ds"
    assert main(["sweep", str(root / "s.toml"), "--workers", "1", "--out", str(out), "--no-figures"]) == 0
    return root, out, {r["index"]: r for r in dataset.read_runs(out).to_pylist()}


def test_a_continued_run_starts_exactly_where_its_predecessor_ended(continued):
    _, _, rows = continued
    assert [(i, r["branch"], r["p_chi"], r["continued_from"]) for i, r in sorted(rows.items())] == [
        (0, "up", 0.5, None), (1, "up", 0.8, 0), (2, "down", 0.5, 1)]
    assert [rows[0][n] for n in dataset.starts0(2)] == [-1.0, -1.0, 0.0, 0.0] and not rows[0]["start_inside"]
    for i in (1, 2):
        assert [rows[i][n] for n in dataset.starts0(2)] == rows[i - 1]["x_final"]    # every bit
        assert rows[i]["start_inside"] and rows[i]["verdict"] != "error"
    # the way back down starts elsewhere than the way up: chi = 0.5 is two different runs
    assert rows[2]["x_final"] != rows[0]["x_final"]


def test_the_command_show_prints_reproduces_a_continued_row_bit_for_bit(continued, capsys):
    root, out, rows = continued
    capsys.readouterr()
    assert main(["sweep", "show", str(out), "2"]) == 0
    argv = shlex.split(capsys.readouterr().out.strip())
    assert "--start-inside" in argv
    target = root / "row2.npz"
    assert main([*argv[1:], "--out", str(target)]) == 0
    arrays, meta = results.load(target)
    assert arrays["x"][-1].tolist() == rows[2]["x_final"]
    assert len(meta["impacts"]) == rows[2]["impacts"]
    assert float(arrays["series_energy"][-1]) == rows[2]["energy_final"]


def test_resume_continues_the_line_from_the_rows_already_written(continued, tmp_path, capsys):
    """A copy of the dataset without its last part (each wave writes one): resuming runs only the last run,
    from the end state the row before it holds, and gets the same row."""
    import shutil

    root, out, rows = continued
    copy = tmp_path / "ds"
    shutil.copytree(out, copy)
    last = dataset.parts(copy / "runs")[-1]
    last.unlink()
    assert sorted(r["index"] for r in dataset.read_runs(copy).to_pylist()) == [0, 1]
    capsys.readouterr()
    assert main(["sweep", str(root / "s.toml"), "--workers", "1", "--out", str(copy), "--no-figures",
                 "--resume"]) == 0
    assert "1 runs in" in capsys.readouterr().out
    again = {r["index"]: r for r in dataset.read_runs(copy).to_pylist()}
    assert again[2]["x_final"] == rows[2]["x_final"] and again[2]["continued_from"] == 1


def test_refine_and_stride_are_refused_with_a_continuation(continued, capsys):
    root, out, _ = continued
    for flag in (["--refine", "2"], ["--stride", "2"]):
        assert main(["sweep", str(root / "s.toml"), "--workers", "1", "--out", str(out / "x"), *flag]) == 2
        err = capsys.readouterr().err
        assert f"{flag[0]} with [continuation]" in err and "allowed one of them" in err


def test_the_bifurcation_figure_draws_the_two_branches_and_says_how_the_runs_started(continued, tmp_path):
    from selfimpact.sweep import figures

    _, out, _ = continued
    info = dataset.read_meta(out)
    assert info["continuation"] == {"axis": "chi", "direction": "both"}
    table = dataset.read_runs(out)
    text = " ".join(figures.caption(info, table, ("chi",)))
    assert "continuation in $\\chi$ (up, then back down): each run from the previous run's end state" in text
    fig = figures.bifurcation_figure(table, info, "chi")
    labels = [line.get_label() for ax in fig.axes for line in ax.get_lines()]
    assert "continued up" in labels and "continued down" in labels
    # (0.3 s holds no whole cycle: the impacts panel says so; its medians split by branch as the energy does)
    written = figures.bifurcation(table, tmp_path / "bifurcation", "chi", info)
    assert sorted(p.suffix for p in written) == [".pdf", ".png", ".svg"]
