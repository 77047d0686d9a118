"""Figures from hand-made datasets: what each panel draws, failed and refined runs marked, empty panels explained,
symbols and the caption, one title clear of the panels, vector files beside the PNG and the same bytes each time."""

import json

import matplotlib
import numpy as np
import pytest
from matplotlib.collections import PathCollection, QuadMesh

from selfimpact.sweep import dataset, figures

matplotlib.use("Agg")
SCHEMA = dataset.run_schema(["chi", "k"])
INFO = {"format": 3, "name": "fig", "scene": "paper", "mode": "compliant", "record": {}, "t_end": 20.0,
        "settings": {"k": 1e12, "r": 1e10}, "x0": [-1.0, -1.0, 0.0, 0.0], "analysis": {"transient": 0.5},
        "section": "theta1"}


def _dataset(tmp_path, axes, rows, **info):
    w = dataset.Writer(tmp_path / "d", {**INFO, "axes": axes, **info}, SCHEMA)
    w.append(rows)
    w.release()
    return tmp_path / "d"


def _section(values):
    return [[v, v - 0.1, 1.0, 2.0] for v in values]


def _scan(n=10, failed=(4,), refined=(8, 9)):
    rows = []
    for i in range(n):
        chi = 0.1 * (i + 1)
        kind, period = ("period", 2) if i < 5 else ("chaotic", None)
        pts = [-0.4, -0.6] * 4 if kind == "period" else list(np.linspace(-0.8, -0.2, 8))
        rows.append({"index": i, "key": f"k{i}", "refine_round": int(i in refined),
                     "axes": [{"name": "chi", "value": chi}], "p_chi": chi,
                     "impacts_per_cycle": [5, 6, 5, 6, 5, 6, 5, 6, 5], "section_t": list(np.arange(8.0) + 10),
                     "section": _section(pts), "impacts_per_cycle_window": 5.5, "energy_final": -0.12 + 0.001 * i,
                     "attractor": kind, "period": period, "verdict": "error" if i in failed else "pass"})
    return rows


def _texts(fig):
    return [t.get_text() for t in fig.findobj(matplotlib.text.Text)]


def test_the_bifurcation_diagram_plots_every_section_point_and_marks_failed_and_refined_runs(tmp_path):
    folder = _dataset(tmp_path, ["chi"], _scan())
    table = dataset.read_runs(folder)
    fig = figures.bifurcation_figure(table, dataset.read_meta(folder), "chi")
    section, impacts, energy = fig.axes[:3]
    dots = [c for c in section.collections if isinstance(c, PathCollection)]
    assert sum(len(c.get_offsets()) for c in dots) == 9 * 8            # 9 runs that did not fail, 8 points each
    kinds = [t.get_text() for t in section.get_legend().get_texts()]
    assert kinds == ["period-2 (4 runs)", "chaotic (5 runs)"]           # the failed run is not a kind
    assert "failed run (1)" in [t.get_text() for t in energy.get_legend().get_texts()]
    crosses = [ln for ln in energy.get_lines() if ln.get_marker() == "x"]
    assert len(crosses) == 1 and crosses[0].get_xdata()[0] == pytest.approx(0.5)
    ticks = [ln for ln in section.get_lines() if ln.get_marker() == "|"]
    assert list(ticks[0].get_xdata()) == pytest.approx([0.9, 1.0])        # the refinement runs along the top
    assert energy.get_xlabel() == r"$\chi$" and section.get_ylabel().startswith(r"$\theta_{1}$ at $H = 0$")
    assert energy.get_ylabel() == r"$E$ at $t_\mathrm{end}$ = 20 s [J]"
    caption = "\n".join(_texts(fig))
    for words in (r"$k$ = 1e+12 N m/rad", r"$r$ = 1e+10", r"horizon $t_\mathrm{end}$ = 20 s", r"$t \geq$ 10 s",
                  r"$\theta_{1}$ = -1", "10 runs (2 by refinement", "1 failed"):
        assert words in caption, words
    _clear(fig)


def _clear(fig):
    """The one title overlaps no panel and no panel title exists; the caption is below every panel."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    title = fig._suptitle.get_window_extent(renderer)
    panels = [ax for ax in fig.axes if ax.axison]
    assert all(not ax.get_title() for ax in fig.axes)
    for ax in panels:
        box = ax.get_window_extent(renderer)
        assert title.y0 >= box.y1 - 1, (title, box)
    cap = [ax for ax in fig.axes if not ax.axison][-1]
    text = cap.texts[0].get_window_extent(renderer)
    assert all(text.y1 <= ax.get_tightbbox(renderer).y0 + 1 for ax in panels)


def test_a_quick_dataset_s_empty_panels_say_why(tmp_path):
    rows = [{"index": i, "key": f"k{i}", "axes": [{"name": "chi", "value": c}], "p_chi": c, "section": [],
             "section_t": [], "impacts_per_cycle": [], "energy_final": -0.1, "verdict": "pass",
             "attractor": "unclassified"} for i, c in enumerate((0.2, 0.6, 1.0))]
    folder = _dataset(tmp_path, ["chi"], rows, quick=True, t_end=0.5)
    fig = figures.bifurcation_figure(dataset.read_runs(folder), dataset.read_meta(folder), "chi")
    said = [t for t in _texts(fig) if "--quick: horizon too short for cycles" in t]
    assert len(said) == 2 and "no complete cycle in the window 0.25 .. 0.5 s" in said[0]
    assert "--quick" in "\n".join(_texts(fig)).split("runs")[-1]
    _clear(fig)


def test_the_files_are_png_svg_and_pdf_with_the_same_bytes_each_time_and_a_dollar_stays_text(tmp_path):
    folder = _dataset(tmp_path, ["chi"], _scan(), name="cost $5")
    made = figures.draw(folder)
    assert [p.name for p in made] == ["bifurcation.png", "bifurcation.svg", "bifurcation.pdf"]
    first = {p.name: p.read_bytes() for p in made}
    assert first["bifurcation.png"][:4] == b"\x89PNG" and first["bifurcation.pdf"][:5] == b"%PDF-"
    assert b"<svg" in first["bifurcation.svg"] and b"Date" not in first["bifurcation.svg"]
    assert b"CreationDate" not in first["bifurcation.pdf"]
    again = {p.name: p.read_bytes() for p in figures.draw(folder)}
    assert again == first
    fig = figures.bifurcation_figure(dataset.read_runs(folder), dataset.read_meta(folder), "chi")
    assert fig._suptitle.get_text().startswith(r"cost \$5: Poincaré section")


def _map_rows(stride=1):
    rows, i = [], 0
    for a in (-1.0, -0.5, 0.0, 0.5, 1.0):
        for b in (-2.0, -1.5, -1.0, -0.5):
            kind, period = (("period", 1) if a < 0 else ("quasi-periodic", None)) if b < -1 else ("chaotic", None)
            rows.append({"index": i, "key": f"k{i}", "theta1_0": a, "theta2_0": a + b,
                         "axes": [{"name": "theta1", "value": a}, {"name": "knee", "value": b}],
                         "energy_final": a * b, "impacts_per_cycle_window": float(i % 4), "attractor": kind,
                         "period": period, "verdict": "error" if i == 7 else "pass", "impacts_per_cycle": [i]})
            i += 1
    return rows[::stride]


def test_a_start_map_is_an_image_with_a_discrete_attractor_legend_even_when_strided(tmp_path):
    folder = _dataset(tmp_path, ["theta1", "knee"], _map_rows(stride=3), stride=3)
    table = dataset.read_runs(folder)
    np.testing.assert_allclose(np.sort(figures.column(table, "knee"))[:2], [-2.0, -2.0])
    fig = figures.start_map_figure(table, dataset.read_meta(folder), ("theta1", "knee"))
    kind, ipc, energy = fig.axes[:3]
    meshes = [c for c in kind.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 1 and meshes[0].get_array().shape == (4, 5)   # the 5 x 4 grid, every cell filled
    assert not [c for c in kind.collections if isinstance(c, PathCollection)]
    legend = [t.get_text() for t in kind.get_legend().get_texts()]
    assert legend == ["period-1 (1)", "quasi-periodic (2)", "chaotic (4)"]
    assert isinstance(ipc.collections[0].norm, matplotlib.colors.BoundaryNorm)
    bar = [ax for ax in fig.axes if ax.get_ylabel() == "median impacts per cycle"][0]
    assert all(float(t).is_integer() for t in bar.get_yticks())
    text = "\n".join(_texts(fig))
    assert "each cell its nearest run" in text and "--stride 3: every 3-th point of the plan" in text
    assert r"$\theta_{1}$ [rad]" in kind.get_xlabel() and r"$\theta_2-\theta_1$ [rad]" == kind.get_ylabel()
    _clear(fig)
    full = _dataset(tmp_path / "full", ["theta1", "knee"], _map_rows())
    fig = figures.start_map_figure(dataset.read_runs(full), dataset.read_meta(full), ("theta1", "knee"))
    assert "failed run (1)" in [t.get_text() for t in fig.axes[2].get_legend().get_texts()]
    assert "nearest run" not in "\n".join(_texts(fig))
    made = figures.draw(full)
    assert [p.name for p in made] == ["start_map.png", "start_map.svg", "start_map.pdf"]
    assert json.loads((full / "sweep.json").read_text())["axes"] == ["theta1", "knee"]


@pytest.mark.parametrize("name, text", [("chi", r"$\chi$"), ("theta3", r"$\theta_{3}$"), ("omega2", r"$\omega_{2}$"),
                                        ("knee", r"$\theta_2-\theta_1$"), ("knee.chi", r"$\chi_{\mathrm{knee}}$"),
                                        ("ankle_2.k", r"$k_{\mathrm{ankle\_2}}$"), ("m2", "$m_{2}$"),
                                        ("rtol", "rtol"), ("a$b", r"a\$b")])
def test_symbols(name, text):
    assert figures.symbol(name) == text
