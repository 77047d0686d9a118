"""`selfimpact reproduce`: every figure and table present, every claim's verdict pinned, numbers checked.

The verdicts are golden tables (tests/data/paper/verdicts_quick.csv for --quick, run here;
verdicts_full.csv for the full run, marked slow). A changed verdict fails and names the claim; re-pin
on purpose by editing the CSV, with the reason in the commit message.
"""

import csv
import dataclasses
import math

import numpy as np
import pytest

from selfimpact.analysis import cycles
from selfimpact.cli import main
from selfimpact.derive import geometry, restitution
from selfimpact.paper import claims
from selfimpact.paper import reproduce as rp
from selfimpact.paper import values as pv
from selfimpact.paper.reproduce import reproduce
from selfimpact.runtime.simulate import simulate
from tests import golden

FIGURES = ["fig02_heaviside", "fig03_impact_region", "fig04_elastic", "fig04e_energy_conservation",
           "fig05_phase_planes", "fig05_limiting_curve", "fig06_momentum", "fig07_envelope_period",
           "fig08_envelopes", "fig09a_energy", "fig09b_energy_vs_chi", "fig10_same_energy", "fig11_plastic",
           "fig12_plastic_momentum", "fig13_plastic_frequency", "fig14_plastic_energy"]


@pytest.fixture(scope="module")
def runs_and_report(tmp_path_factory):
    """One `reproduce --quick`; its outcomes (the runs) are kept for judging them again below."""
    out = tmp_path_factory.mktemp("report")
    kept = {}

    def run_all(*args, **kwargs):
        kept.update(real(*args, **kwargs))
        return kept

    real = rp.run_all
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rp, "run_all", run_all)
        path = reproduce(out, quick=True, workers=2)
    rows = list(csv.DictReader(open(out / "claims.csv")))
    return kept, (out, path.read_text(), rows)


@pytest.fixture(scope="module")
def report(runs_and_report):
    return runs_and_report[1]


def test_every_figure_with_its_data(report):
    out, text, _ = report
    for name in FIGURES:
        assert (out / f"{name}.png").stat().st_size > 5_000
        assert (out / f"{name}.npz").exists()
        assert f"]({name}.png)" in text
    assert "## Claims" in text and "## Sensitivity" in text


def test_quick_verdicts_are_the_pinned_ones(report):
    _, text, rows = report
    golden.assert_pinned("paper/verdicts_quick.csv", {r["claim"]: r["verdict"] for r in rows})
    # the report's summary line counts the same verdicts
    n = {v: sum(r["verdict"] == v for r in rows) for v in ("reproduced", "partly", "not reproduced")}
    assert (f"**Verdicts:** {n['reproduced']} reproduced, {n['partly']} partly, {n['not reproduced']} not "
            "reproduced.") in text


def test_every_claim_has_a_value_and_a_reason(report):
    _, _, rows = report
    assert len(rows) >= 25
    for r in rows:
        assert r["measured"].strip() and r["reason"].strip()
    claims = " ".join(r["claim"] for r in rows)
    for words in ("impact duration", "five impacts", "four distinct impacts", "many small impacts",
                  "mean period", "R^2 > 0.999", "largest near chi = 0.8", "limiting curve",
                  "separate after the first impact", "angular momentum is conserved"):
        assert words in claims
    tables = [r for r in rows if r["where"] in ("Table 1", "Table 2")]
    assert len(tables) == 2 * len(pv.TABLE_1)


def test_numbers_against_independent_values(report):
    out, _, rows = report
    by_claim = {r["claim"]: r for r in rows}
    # eq 18 at xi = 0, with I from the SymPy derivation: the measured duration within 1 %
    inertia = restitution.inertia_of(geometry.paper_geometry())
    measured = float(by_claim["elastic impact duration"]["measured"].split()[0])
    assert measured == pytest.approx(math.pi * math.sqrt(inertia / 1e12), rel=1e-2)
    # the smooth Heaviside data is (1 + tanh(r x)) / 2
    d = np.load(out / "fig02_heaviside.npz")
    assert np.allclose(d["r=100"], 1 / (1 + np.exp(-200 * d["x"])), atol=1e-14)
    # energy left at 4 s, chi = 0.8: the report's scan against an independent rigid-impact run
    # (k -> infinity; measured compliant-rigid gap ~1e-7 J at 4 s)
    scan = np.load(out / "fig09b_energy_vs_chi.npz")
    e08 = float(scan["energy"][np.argmin(abs(scan["chi"] - 0.8))])
    rigid = simulate("paper", {"chi": 0.8}, t_end=4.0, mode="rigid")
    assert e08 == pytest.approx(float(rigid.series["energy"][-1]), abs=1e-5)
    # the period data behind Fig. 7(b): positive, near the locked-links period 0.73 s
    periods = np.load(out / "fig07_envelope_period.npz")["periods"]
    assert len(periods) >= 3 and np.all((periods > 0.7) & (periods < 0.8))
    # chi = 1 energy conservation figure: relative drift small
    e = np.load(out / "fig04e_energy_conservation.npz")["energy"]
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-6


def _period_row(outcomes, model, period: float) -> dict:
    """The mean-period claim judged on the quick runs with chi = 0.8's H replaced by a sine of ``period``."""
    o = outcomes["chi=0.8"]
    t = o.run.trajectory.t
    h = 0.02 * np.sin(2 * np.pi * t / period)
    run = dataclasses.replace(o.run, series={**o.run.series, "angular_momentum": h})
    judged = claims.judge({**outcomes, "chi=0.8": dataclasses.replace(o, run=run)}, model, quick=True)
    return next(r for r in judged if r.claim == "mean period on the asymptotic zone").__dict__


@pytest.mark.parametrize("offset, verdict", [(+0.004, "reproduced"), (-0.004, "reproduced"),
                                             (+0.006, "not reproduced"), (-0.006, "not reproduced"),
                                             (+0.037, "not reproduced")])
def test_mean_period_is_judged_at_the_stated_half_percent(runs_and_report, offset, verdict):
    # the claim's tolerance is 0.5 % of the paper's 0.738 s (section 3.1.1), and its reason says so;
    # 0.4 % and 0.6 % sit either side of it, +3.7 % is what the quick run measures
    outcomes, _ = runs_and_report
    period = pv.MEAN_PERIOD * (1 + offset)
    row = _period_row(outcomes, rp._model(), period)
    assert row["verdict"] == verdict, row
    assert "within 0.5 % is reproduced" in row["reason"]
    # the sine's period is recovered to ~1e-7 s (linear interpolation at its zero crossings, 1 ms samples)
    assert row["measured"].startswith(f"{period:.4f} s at chi 0.8 ({100 * offset:+.1f} %)")


@pytest.mark.slow
def test_full_verdicts_are_the_pinned_ones(tmp_path):
    # the full run (41 runs, ~90 s on 2 workers); tests/data/paper/verdicts_full.csv is the baseline run's
    assert main(["reproduce", "--out", str(tmp_path), "--workers", "2", "--no-progress"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "claims.csv")))
    golden.assert_pinned("paper/verdicts_full.csv", {r["claim"]: r["verdict"] for r in rows})


def test_impacts_per_cycle_and_the_loss_extremum_against_the_analysis_stage(runs_and_report):
    outcomes, (out, _, rows) = runs_and_report
    by_claim = {r["claim"]: r for r in rows}
    # the five-impacts row: median and share of 5 per chi, from analysis.cycles' own count of impacts per cycle
    parts = []
    for chi in (1.0, 0.9, 0.8, 0.7):
        run = outcomes[f"chi={chi:g}"].run
        counts = cycles(run.trajectory.t, run.series["angular_momentum"], run.impacts).impacts
        parts.append(f"chi {chi:g}: median {np.median(counts):g}, {100 * np.mean(counts == 5):.0f} % of cycles")
    assert by_claim["five impacts per cycle for 0.7 < chi <= 1"]["measured"] == "; ".join(parts)
    # the loss extremum: the chi of the lowest energy in the report's own scan data (fig09b)
    scan = np.load(out / "fig09b_energy_vs_chi.npz")
    chi_min = float(scan["chi"][np.argmin(scan["energy"])])
    assert by_claim["the energy lost in a fixed time is largest near chi = 0.8"]["measured"].startswith(
        f"largest loss at chi = {chi_min:g} ")
