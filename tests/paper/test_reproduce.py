"""`selfimpact reproduce --quick`: every figure and table present, every claim judged, numbers checked."""

import csv
import math

import numpy as np
import pytest

from selfimpact.derive import geometry, restitution
from selfimpact.paper import values as pv
from selfimpact.paper.reproduce import reproduce
from selfimpact.runtime.simulate import simulate

FIGURES = ["fig02_heaviside", "fig03_impact_region", "fig04_elastic", "fig04e_energy_conservation",
           "fig05_phase_planes", "fig05_limiting_curve", "fig06_momentum", "fig07_envelope_period",
           "fig08_envelopes", "fig09a_energy", "fig09b_energy_vs_chi", "fig10_same_energy", "fig11_plastic",
           "fig12_plastic_momentum", "fig13_plastic_frequency", "fig14_plastic_energy"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    path = reproduce(out, quick=True, workers=2)
    rows = list(csv.DictReader(open(out / "claims.csv")))
    return out, path.read_text(), rows


def test_every_figure_with_its_data(report):
    out, text, _ = report
    for name in FIGURES:
        assert (out / f"{name}.png").stat().st_size > 5_000
        assert (out / f"{name}.npz").exists()
        assert f"]({name}.png)" in text
    assert "## Claims" in text and "## Sensitivity" in text


def test_every_claim_has_a_value_and_a_verdict(report):
    _, _, rows = report
    assert len(rows) >= 25
    for r in rows:
        assert r["measured"].strip() and r["reason"].strip()
        assert r["verdict"] in ("reproduced", "partly", "not reproduced")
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
