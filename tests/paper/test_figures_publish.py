"""The reproduction's figures ready to publish: PNG, SVG and PDF of each, the same bytes on every drawing; no text
over another; symbols and units; the conditions in a caption; failed runs marked and empty panels explained.

The figures of the shared ``reproduce --quick`` (tests/paper/conftest.py) are inspected as they are written
(``output.write`` wrapped: the figure is still open then, laid out as saved); staged runs (cut short, or failed)
are drawn here on their own.
"""

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from selfimpact.analysis import output
from selfimpact.paper import figures
from selfimpact.paper import reproduce as rp
from selfimpact.runtime.result import Failure

from .figure_checks import inspecting, problems
from .test_reproduce import FIGURES

#: every figure of a quick reproduction drawn and judged (~100 s: the reproduction and three formats per figure): on
#: demand, with -m slow; the default run keeps tests/paper/test_reproduce.py's figures
pytestmark = pytest.mark.slow

FORMATS = ("png", "svg", "pdf")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@pytest.mark.parametrize("name", FIGURES)
def test_no_text_meets_another(quick_run, name):
    # titles, suptitle, axis labels, the caption, legends and the texts in the panels each stand clear of the
    # others and of the tick labels (Fig. 5's suptitle sat on its panels' titles), and none leaves the figure
    assert quick_run["figures"][name]["problems"] == []


@pytest.mark.parametrize("name", FIGURES)
def test_symbols_and_units_and_the_conditions_in_a_caption(quick_run, name):
    s = quick_run["figures"][name]
    words = " ".join([s["suptitle"], *s["titles"], *(a for pair in s["labels"] for a in pair), *s["figure texts"],
                      *(t for legend in s["legends"] for t in legend)])
    # symbols are mathtext: outside $...$ no name of a symbol, no caret, no "pi", no 1e12 style number
    bare = re.sub(r"\$[^$]*\$", " ", words)
    for plain in ("chi", "theta", "omega", "alpha", "beta", "tau", "delta", "^", " pi", "micro", "1e1", "1e-", "x0"):
        assert plain not in bare, (plain, bare)
    # every axis label has a unit ([s], [rad], [-] ...) or is a count (Fig. 3's upper panel shares the lower's)
    for xlabel, ylabel in s["labels"]:
        for label in (xlabel, ylabel):
            assert "[" in label or label in ("cycle $n$", ""), label
    # the caption: under the panels, the same words in every figure drawn from runs
    caption = " ".join(s["figure texts"][-1].split())
    if name == "fig02_heaviside":
        assert "no simulation" in caption and r"$r=10^{10}$" in caption
    else:
        for part in ("scene paper: $m_1=m_2=0.1$ kg, $l_1=l_2=0.1$ m; compliant contact $k=10^{12}$ N m/rad, "
                     r"$r=10^{10}$ rad$^{-1}$; CVODES BDF rtol $10^{-10}$; $\chi$ ",
                     r"; start", r"$(\theta_1,\theta_2,\omega_1,\omega_2)$ = $({-1},\,{-1},\,{0},\,{0})$",
                     "[rad, rad/s]; horizon", " s (--quick)"):
            assert part in caption, part
    # ... and not in the titles
    for title in (s["suptitle"], *s["titles"]):
        assert "scene" not in title and "N m/rad" not in title and "(-1" not in title, title


@pytest.mark.parametrize("name", FIGURES)
def test_no_panel_silently_blank(quick_run, name):
    assert quick_run["figures"][name]["empty and unexplained"] == []


def test_each_figure_in_png_svg_and_pdf_without_a_date_or_a_version(quick_run):
    out = quick_run["out"]
    for name in FIGURES:
        for ext in FORMATS:
            assert (out / f"{name}.{ext}").stat().st_size > 5_000, f"{name}.{ext}"
        svg, pdf = (out / f"{name}.svg").read_bytes(), (out / f"{name}.pdf").read_bytes()
        assert svg.startswith(b"<?xml") and pdf.startswith(b"%PDF"), name
        assert b"<dc:date>" not in svg and b"Matplotlib v" not in svg and b"selfimpact reproduce" in svg, name
        assert b"CreationDate" not in pdf and b"Matplotlib" not in pdf and b"selfimpact reproduce" in pdf, name
        assert b"/FontType 3" not in pdf and b"/Subtype /Type3" not in pdf, name      # TrueType, as journals ask


def _redraw_same_bytes(quick_run, tmp_path, monkeypatch, draw, names):
    seen = {}
    monkeypatch.setattr(output, "write", inspecting(output, seen))
    draw(tmp_path)
    assert set(seen) == set(names)
    for name in names:
        for ext in (*FORMATS, "npz"):
            first, again = (quick_run["out"] / f"{name}.{ext}").read_bytes(), (tmp_path / f"{name}.{ext}").read_bytes()
            assert first == again, f"{name}.{ext}"


def test_a_figure_drawn_again_has_the_same_bytes(quick_run, tmp_path, monkeypatch):
    # Figs. 9 and 10 drawn again from the reproduction's runs, after other figures (the constrained layout's
    # last digits once changed with what had been drawn before, and with them the SVG's clip-path ids): every
    # format and the data byte for byte those of the reproduction (no date, no version, no random id)
    runs = {n: o.run for n, o in quick_run["outcomes"].items()}

    def draw(out):
        figures.fig09(quick_run["outcomes"], out, quick=True)
        figures.fig10(runs, out, quick=True)

    _redraw_same_bytes(quick_run, tmp_path, monkeypatch, draw, ["fig09a_energy", "fig09b_energy_vs_chi",
                                                                "fig10_same_energy"])


@pytest.mark.slow
def test_every_figure_drawn_again_has_the_same_bytes(quick_run, tmp_path, monkeypatch):
    # all of them (~30 s on 2 busy cores)
    _redraw_same_bytes(quick_run, tmp_path, monkeypatch,
                       lambda out: figures.draw_all(quick_run["outcomes"], rp._model(), out, quick=True), FIGURES)


def _draw(monkeypatch, draw) -> dict:
    """``draw()`` with every figure inspected as its PNG is written: {name: figure_checks.inspect(figure)}."""
    seen = {}
    with monkeypatch.context() as mp:
        mp.setattr(output, "write", inspecting(output, seen))
        draw()
    return seen


def _cut(run, t_end: float, failed: bool = False):
    """``run`` as if it had been run to ``t_end`` [s] (its impacts too); ``failed``: as if its integration had
    stopped there (its requested end kept)."""
    t = run.trajectory.t
    k = t <= t_end + 1e-12
    failure = Failure(t=float(t[k][-1]), x=run.trajectory.x[k][-1], t_next=float(t[k][-1]) + 1e-3,
                      reason="CV_TOO_MUCH_WORK: staged") if failed else None
    trajectory = dataclasses.replace(run.trajectory, t=t[k], x=run.trajectory.x[k], failure=failure,
                                     impulse=None if run.trajectory.impulse is None else run.trajectory.impulse[k])
    return dataclasses.replace(run, trajectory=trajectory, series={n: v[k] for n, v in run.series.items()},
                               impacts=[im for im in run.impacts if im.t <= t_end],
                               t_end=run.t_end if failed else t_end)


def test_short_runs_explain_their_empty_panels(quick_reproduction, tmp_path, monkeypatch):
    # chi -> 0 cut to 0.15 s: no impact, no cycle; each panel that has nothing to show says why
    outcomes, _ = quick_reproduction
    run = _cut(outcomes["chi=0"].run, 0.15)
    seen = _draw(monkeypatch, lambda: figures.fig11_14(run, tmp_path, quick=True))
    assert set(seen) == {"fig11_plastic", "fig12_plastic_momentum", "fig13_plastic_frequency",
                         "fig14_plastic_energy"}
    for name, s in seen.items():
        assert s["empty and unexplained"] == [] and s["problems"] == [], name
    assert any("fewer than 3 complete cycles" in t for t in seen["fig11_plastic"]["panel texts"])
    assert any("no complete cycle" in t for t in seen["fig13_plastic_frequency"]["panel texts"])
    assert sum("no complete cycle" in t for t in seen["fig14_plastic_energy"]["panel texts"]) == 3
    assert all("(--quick)" in t for t in seen["fig14_plastic_energy"]["panel texts"])
    assert "horizon 0.15 s (--quick)" in " ".join(seen["fig14_plastic_energy"]["figure texts"][-1].split())


def test_fig3_without_an_impact_says_so(quick_reproduction, tmp_path, monkeypatch):
    outcomes, _ = quick_reproduction
    run = _cut(outcomes["chi=0.8"].run, 0.1)
    seen = _draw(monkeypatch, lambda: figures.fig03(run, rp._model(), tmp_path, quick=True))
    s = seen["fig03_impact_region"]
    assert s["empty and unexplained"] == [] and s["problems"] == []
    assert len(s["panel texts"]) == 2 and all("no impact in this horizon" in t for t in s["panel texts"])


def test_a_failed_run_is_marked_where_it_stopped_and_named_in_the_caption(quick_reproduction, tmp_path,
                                                                           monkeypatch):
    outcomes, _ = quick_reproduction
    runs = {n: o.run for n, o in outcomes.items()}
    runs["chi=0.7"] = _cut(runs["chi=0.7"], 2.5, failed=True)
    seen = _draw(monkeypatch, lambda: figures.fig06(runs, tmp_path, quick=True))
    s = seen["fig06_momentum"]
    assert figures.FAILED_LABEL in s["legends"][0] and s["problems"] == []
    assert (r"the run at $\chi=0.7$ stopped at t = 2.5 s (CV_TOO_MUCH_WORK: staged), marked ×"
            in " ".join(s["figure texts"][-1].split()))
    # the run that did not fail has no cross
    seen = _draw(monkeypatch, lambda: figures.fig06({n: o.run for n, o in outcomes.items()}, tmp_path, quick=True))
    assert figures.FAILED_LABEL not in seen["fig06_momentum"]["legends"][0]
    assert "stopped at" not in seen["fig06_momentum"]["figure texts"][-1]


def test_fig9b_marks_the_runs_without_a_value(quick_reproduction, tmp_path, monkeypatch):
    # a grid run that failed before the scan's horizon has no E there: a distinct marker at its chi and a legend
    # entry, never a silently missing point; the scan's data (npz) holds only the measured values, as before
    outcomes, _ = quick_reproduction
    staged = dict(outcomes)
    o = staged["grid chi=0.5"]
    staged["grid chi=0.5"] = dataclasses.replace(o, run=_cut(o.run, 2.0, failed=True), error="staged failure")
    seen = _draw(monkeypatch, lambda: figures.fig09(staged, tmp_path, quick=True))
    s = seen["fig09b_energy_vs_chi"]
    assert "run failed before $t$ = 4 s: no value" in s["legends"][0] and s["problems"] == []
    assert r"no value at $\chi=0.5$ (its run stopped at t = 2 s)" in " ".join(s["figure texts"][-1].split())
    assert figures.FAILED_LABEL in seen["fig09a_energy"]["legends"][0]
    scan = np.load(tmp_path / "fig09b_energy_vs_chi.npz")
    pinned = np.load(quick_reproduction[1][0] / "fig09b_energy_vs_chi.npz")
    assert 0.5 not in scan["chi"] and list(scan["chi"]) == [c for c in pinned["chi"] if c != 0.5]


def test_the_same_figure_twice_gives_the_same_bytes(tmp_path):
    # fig02 needs no run: two drawings into two folders, every format byte for byte
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    figures.fig02(a)
    figures.fig02(b)
    for ext in (*FORMATS, "npz"):
        assert (a / f"fig02_heaviside.{ext}").read_bytes() == (b / f"fig02_heaviside.{ext}").read_bytes(), ext


def test_files_are_written_png_npz_svg_pdf_each_atomically(tmp_path, monkeypatch):
    written = []
    real = output.write

    def write(path, fill):
        written.append(Path(path).name)
        return real(path, fill)

    monkeypatch.setattr(output, "write", write)
    fig = figures.fig02(tmp_path)
    assert written == [f"fig02_heaviside.{e}" for e in ("png", "npz", "svg", "pdf")]
    assert fig.vectors == (tmp_path / "fig02_heaviside.svg", tmp_path / "fig02_heaviside.pdf")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(written)


@pytest.mark.parametrize("where, meets", [("on it", True), ("touching it", True), ("constrained layout", False)])
def test_overlap_check_finds_a_title_over_another(where, meets):
    # the judge itself: a suptitle pushed onto a panel's title is found, and one sitting on it (its lower edge on
    # the title's upper edge, as the old Fig. 5's was); one placed by the constrained layout is clear of it
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3), layout="constrained" if where == "constrained layout" else None)
    ax.set_title("a panel's title, with descenders (gjpq)")
    placed = {} if where == "constrained layout" else {"va": "bottom", "y": 0.88 if where == "on it" else 0.98}
    sup = fig.suptitle("a suptitle (gjpq)", **placed)
    renderer = fig.canvas.get_renderer()
    fig.canvas.draw()
    if where == "touching it":
        lift = ax.title.get_window_extent(renderer).y1 - sup.get_window_extent(renderer).y0
        sup.set_y(sup.get_position()[1] + lift / fig.bbox.height)
        fig.canvas.draw()
        assert sup.get_window_extent(renderer).y0 == pytest.approx(ax.title.get_window_extent(renderer).y1)
    found = problems(fig)
    plt.close(fig)
    assert any("suptitle meets axes 0 center title" in p for p in found) == meets, found
