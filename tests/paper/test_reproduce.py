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
from selfimpact.runtime.simulate import simulate
from tests import golden

FIGURES = ["fig02_heaviside", "fig03_impact_region", "fig04_elastic", "fig04e_energy_conservation",
           "fig05_phase_planes", "fig05_limiting_curve", "fig06_momentum", "fig07_envelope_period",
           "fig08_envelopes", "fig09a_energy", "fig09b_energy_vs_chi", "fig10_same_energy", "fig11_plastic",
           "fig12_plastic_momentum", "fig13_plastic_frequency", "fig14_plastic_energy"]


@pytest.fixture(scope="module")
def runs_and_report(quick_reproduction):
    """One `reproduce --quick` (tests/paper/conftest.py); its outcomes (the runs) are kept for judging them again."""
    return quick_reproduction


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
    h = sum(r["verdict"] == "not judged (horizon)" for r in rows)
    assert (f"**Verdicts:** {n['reproduced']} reproduced, {n['partly']} partly, {n['not reproduced']} not "
            f"reproduced, {h} not judged (horizon).") in text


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


def _sine_run(run, period: float, horizon: float):
    """``run`` with its samples replaced by ``horizon`` seconds of H = 0.02 sin(2 pi t / period), no impacts."""
    t = np.arange(0.0, horizon + 5e-4, 1e-3)
    x = np.zeros((len(t), 4))
    series = {"angular_momentum": 0.02 * np.sin(2 * np.pi * t / period), "energy": np.zeros_like(t)}
    return dataclasses.replace(run, trajectory=dataclasses.replace(run.trajectory, t=t, x=x), series=series, impacts=[])


def _period_row(outcomes, model, period: float, horizon: float = pv.PAPER_HORIZON) -> dict:
    """The mean-period claim judged on a sine of ``period`` over ``horizon`` seconds."""
    o = outcomes["chi=0.8"]
    run = _sine_run(o.run, period, horizon)
    return claims.period_claim(run, model, claims.sensitivity(outcomes), o.run).__dict__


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
    assert row["measured"].startswith(f"{period:.4f} s at chi 0.8 ({100 * offset:+.1f} %; 100 s, ")


def test_claims_shorter_than_their_horizon_are_not_judged(runs_and_report):
    # the same sine over 20 s: the asymptotic zone needs the paper's 100 s (Figs. 12-13, 133 cycles)
    outcomes, (_, text, rows) = runs_and_report
    row = _period_row(outcomes, rp._model(), pv.MEAN_PERIOD, horizon=20.0)
    assert row["verdict"] == "not judged (horizon)"
    assert row["reason"].startswith("needs 100 s") and "(would be: reproduced)" in row["reason"]
    # quick (4-8 s): every claim on the asymptotic zone, the fits, the 20 s energy comparison and the
    # 13-cycle impact counts is left unjudged; the ones on single impacts and cycles are judged
    by_claim = {r["claim"]: r["verdict"] for r in rows}
    for claim in ("mean period on the asymptotic zone", "envelope fit at chi = 0.9", "frequency fit at chi = 0.8",
                  "R^2 > 0.999 for every envelope fit (eq 22)",
                  "the energy lost in a fixed time is largest near chi = 0.8",
                  "four distinct impacts per cycle at chi = 0.6", "chi = 0: the ratio of successive losses tends to 1"):
        assert by_claim[claim] == "not judged (horizon)", claim
    for claim in ("elastic impact duration", "chi = 0: two impacts per cycle",
                  "angular momentum is conserved through impacts (no jumps)"):
        assert by_claim[claim] != "not judged (horizon)", claim


def test_chi06_readings_count_what_they_say(runs_and_report):
    # each reading of "distinct", checked on a hand-made cycle: 2 large impacts and a cascade falling by 0.6
    from selfimpact.runtime.result import Impact

    v = [10.0, 8.0] + [8.0 * 0.6 ** k for k in range(1, 12)]
    t = np.cumsum([0.0, 0.1] + [0.08 * 0.6 ** k for k in range(1, 12)])
    ims = [Impact(t=ti, duration=0.0, angles=(0.0, 0.0), v_before=vi, v_after=-0.6 * vi, chi=0.6,
                  energy_lost=vi ** 2, impulse=0.0, max_penetration=0.0) for ti, vi in zip(t, v)]
    assert claims._distinct(ims, 0.75, "all", 0.0) == 13
    assert claims._distinct(ims, 0.75, "speed", 0.1) == sum(x > 0.1 for x in v)
    assert claims._distinct(ims, 0.75, "relative speed", 0.25) == sum(x > 2.5 for x in v)
    assert claims._distinct(ims, 0.75, "time gap", 0.01) == 1 + int(np.sum(np.diff(t) > 0.0075))
    e = np.array(v) ** 2
    assert claims._distinct(ims, 0.75, "energy share", 0.01) == int(np.sum(e > 0.01 * e.sum()))


def test_figures_show_the_papers_fits(report):
    out, _, _ = report
    # Figs. 7, 8 and 13 carry the paper's eq 22-23 curves (Tables 1-2) beside ours
    d7 = np.load(out / "fig07_envelope_period.npz")
    p1, p2 = pv.TABLE_1[0.8], pv.TABLE_2[0.8]
    assert np.allclose(d7["paper_envelope"], p1["A"] * np.exp(-(d7["peak_t"] / p1["alpha"]) ** p1["beta"]))
    assert np.allclose(d7["paper_omega"], p2["B"] - p2["C"] * np.exp(-d7["mid_t"] / p2["tau"]))
    d8 = np.load(out / "fig08_envelopes.npz")
    assert all(f"paper_{n}" in d8 for n in ("chi=0.9", "chi=0.8", "chi=0.7", "chi=0.6", "chi=0"))
    d13 = np.load(out / "fig13_plastic_frequency.npz")
    q = pv.TABLE_2[0.0]
    assert np.allclose(d13["paper_omega"], q["B"] - q["C"] * np.exp(-d13["t"] / q["tau"]))


@pytest.mark.slow
def test_full_verdicts_are_the_pinned_ones(tmp_path):
    # the full run (44 runs, ~2 min on 2 workers); tests/data/paper/verdicts_full.csv is the baseline run's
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


@pytest.mark.slow
def test_the_long_runs_rigid_mode_matches_the_compliant_model_at_the_papers_horizon():
    # the asymptotic-zone claims run 100 s in the rigid mode (reproduce.LONG); at chi = 0.8 the compliant
    # k = 1e12 run over the same 100 s gives the same cycles, period and fits (measured: 0.73742 against
    # 0.73744 s, tau 11.16 against 11.10; ~13 s against ~7 s of CPU)
    runs = {mode: simulate("paper", {"chi": 0.8}, t_end=rp.LONG, mode=mode) for mode in ("compliant", "rigid")}
    c = {m: cycles(r.trajectory.t, r.series["angular_momentum"], r.impacts) for m, r in runs.items()}
    assert c["compliant"].count == c["rigid"].count == pv.FIG12_CYCLES
    assert c["compliant"].mean_period() == pytest.approx(c["rigid"].mean_period(), rel=1e-3)
    from selfimpact import analysis

    f = {m: analysis.frequency_fit(v) for m, v in c.items()}
    for k in ("B", "C", "tau"):
        assert f["compliant"][k] == pytest.approx(f["rigid"][k], rel=1e-2), k
    # eq 22's A, alpha and beta are correlated (r^2 0.998 either way; measured 0.6 %, 1.1 %, 0.9 % apart), so the
    # fitted envelopes are compared where they are fitted: within 1 % of A at every cycle (measured 0.3 %)
    import numpy as np

    env = {m: analysis.envelope_fit(v) for m, v in c.items()}
    t = c["rigid"].peak_t[c["rigid"].peak_t > 0]
    curve = {m: e["A"] * np.exp(-(t / e["alpha"]) ** e["beta"]) for m, e in env.items()}
    assert np.max(np.abs(curve["compliant"] - curve["rigid"])) < 1e-2 * env["rigid"]["A"]
