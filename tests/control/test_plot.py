"""The figure of a swing solution (control/plot.py, ``ocp.plot`` / ``SwingResult.plot``): what it draws is the
solution's (nodes, RK4 substeps, torques), its constraints are drawn where they are (+-u_max, +-omega_max, the
stopper at gap 0), the impacts are the rollout's, the caption states the problem and the outcome, and the files
are written whole, in three formats, the same bytes when drawn again.

About 3 s: one tuned swing (N = 25) and a few drawings (Agg, no pyplot).
"""

import dataclasses

import matplotlib
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.patches import StepPatch

from selfimpact.control import ocp
from selfimpact.runtime import Model, SettingError

matplotlib.use("Agg")


@pytest.fixture(scope="module")
def solved():
    return ocp.swing(Model.load("swing"), N=25)


def _by_gid(ax, gid):
    return [line for line in ax.lines if line.get_gid() == gid]


def test_the_rollout_is_the_nlps_motion_between_its_nodes(solved):
    fine, substeps = solved.rollout, solved.settings["substeps"]
    assert fine.x.shape == (25 * substeps + 1, 4) and fine.t[-1] == pytest.approx(0.5, abs=1e-12)
    # each interval's end meets the next node (a converged point: shooting gaps 4e-14)
    assert np.max(np.abs(fine.x[::substeps] - solved.x)) < 1e-8
    assert np.allclose(fine.t[::substeps], solved.t, atol=1e-12)
    assert np.allclose(fine.gap[::substeps], solved.gap, atol=1e-8)
    # the knee: gap = theta2 - theta1 - phi_s (phi_s = 0 on swing), > 0 compressed
    assert np.allclose(solved.gap, solved.x[:, 1] - solved.x[:, 0], atol=1e-12)
    # measured: the swing strikes the stopper twice (at 0.188 and 0.308 s); resting on it at t = 0 is no impact
    hits = fine.impacts()
    assert len(hits) == 2 and np.all((hits > 0.1) & (hits < 0.4))
    for t_hit in hits:
        i = np.searchsorted(fine.t, t_hit)
        assert fine.gap[i - 1] < 0 <= fine.gap[i]


def test_the_figure_draws_the_solution_and_its_constraints(solved):
    fig = ocp.plot(solved)
    a_angle, a_rate, a_gap, a_u = fig.axes
    # the torque bounds at +-u_max, the stopper at gap 0
    assert sorted(line.get_ydata()[0] for line in _by_gid(a_u, "u_max")) == [-0.5, 0.5]
    assert [line.get_ydata()[0] for line in _by_gid(a_gap, "stopper")] == [0.0]
    assert _by_gid(a_rate, "omega_max") == []          # no rate bound in this problem
    # the torque drawn is the solution's, piecewise constant on the node grid
    stairs = [p for p in a_u.patches if isinstance(p, StepPatch)]
    assert len(stairs) == 1
    values, edges, _ = stairs[0].get_data()
    assert np.array_equal(values, solved.u) and np.allclose(edges, solved.t)
    # the nodes of theta1 and theta2 and of the gap are the solution's
    nodes = [line for line in a_angle.lines if line.get_marker() == "o"]
    assert [line.get_label() for line in nodes] == [r"$\theta_{1}$", r"$\theta_{2}$"]
    assert np.array_equal(nodes[0].get_ydata(), solved.x[:, 0]) and np.array_equal(nodes[1].get_ydata(), solved.x[:, 1])
    gap_nodes = [line for line in a_gap.lines if line.get_marker() == "o"]
    assert np.array_equal(gap_nodes[0].get_ydata(), solved.gap)
    # each impact a vertical line on every panel
    hits = solved.rollout.impacts()
    for ax in fig.axes:
        assert sorted(line.get_xdata()[0] for line in _by_gid(ax, "impact")) == pytest.approx(sorted(hits))
    # symbols and units
    assert [ax.get_ylabel() for ax in fig.axes] == ["angle [rad]", "rate [rad/s]", "gap of knee [rad]",
                                                    "hip torque $u$ [N m]"]
    assert a_u.get_xlabel() == "$t$ [s]"
    assert r"$\pm u_{\max}$ = 0.5 N m" in [t.get_text() for t in a_u.get_legend().get_texts()]


def test_the_caption_states_the_problem_and_the_outcome_below_the_panels(solved):
    fig = ocp.plot(solved)
    caption, = [t for t in fig.texts if t.get_gid() == "caption"]
    text = caption.get_text().replace("\n", " ")
    for words in ("Scene swing (2 links)", "T = 0.5 s", "N = 25 intervals of 4 RK4 steps", r"$|u|\leq$0.5 N m",
                  r"$\theta_1(T)$ = 0.8 rad, the knee on its stopper, at rest", r"$\chi$ = 0.8", "k = 10 N m/rad",
                  "r = 1000", "IPOPT: Solve_Succeeded after 74 iterations", f"cost {solved.cost:.5g}"):
        assert words in text, words
    assert "Not a solution" not in text
    # drawn (Agg), the caption sits wholly below the t axis' label and inside the figure
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    box = caption.get_window_extent(renderer)
    label = fig.axes[-1].xaxis.get_tightbbox(renderer)
    assert box.y1 < label.y0 and box.y0 > 0 and box.x0 > 0 and box.x1 < fig.bbox.x1


def test_a_rate_bound_and_a_failed_solve_are_drawn_as_such(solved):
    bounded = dataclasses.replace(solved, settings={**solved.settings, "omega_max": 8.0})
    fig = bounded.plot()
    assert sorted(line.get_ydata()[0] for line in _by_gid(fig.axes[1], "omega_max")) == [-8.0, 8.0]
    failed = dataclasses.replace(solved, success=False, status="Infeasible_Problem_Detected", binding="torque bound")
    fig = ocp.plot(failed)
    caption, = [t for t in fig.texts if t.get_gid() == "caption"]
    assert "Not a solution: the last iterate is drawn; binding: torque bound." in caption.get_text().replace("\n", " ")
    assert caption.get_color() == "C3"


def test_the_files_are_written_whole_in_three_formats_and_the_same_when_drawn_again(tmp_path, solved):
    ocp.plot(solved, tmp_path / "swing.png")                 # a format's suffix is taken off the stem
    assert sorted(p.name for p in tmp_path.iterdir()) == ["swing.pdf", "swing.png", "swing.svg"]   # no temporary
    first = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert first["swing.png"][:8] == b"\x89PNG\r\n\x1a\n" and first["swing.pdf"][:5] == b"%PDF-"
    assert b"<svg" in first["swing.svg"][:400] and b"CreationDate" not in first["swing.pdf"]
    solved.plot(tmp_path / "swing")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == first
    ocp.plot(solved, tmp_path / "only", formats=("svg",))
    assert (tmp_path / "only.svg").exists() and not (tmp_path / "only.png").exists()


@pytest.mark.parametrize("kwargs, words", [
    ({"formats": ("jpg",)}, "formats = ('jpg',): allowed a sequence of png, svg, pdf"),
    ({"formats": "png"}, "formats = 'png': allowed a sequence"),
    ({"dpi": 0}, "dpi = 0: allowed a finite number > 0"),
    ({"resimulations": [1]}, "resimulations: 1: allowed Resimulation objects"),
])
def test_bad_plot_arguments_are_refused_by_name(solved, kwargs, words):
    with pytest.raises(SettingError) as info:
        ocp.plot(solved, **kwargs)
    assert words in str(info.value)


def test_only_a_swing_result_is_drawn():
    with pytest.raises(SettingError, match=r"result = \{'u': \[0\.1\]\}: allowed a SwingResult"):
        ocp.plot({"u": [0.1]})
