"""Smoke test of `selfimpact bench --quick`: structure, sanity of the numbers, failures reported."""

import csv
import json
import math

import pytest

from selfimpact import bench


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    path = bench.run(out, quick=True)
    rows = list(csv.DictReader(open(out / "results.csv")))
    return out, path.read_text(), rows, json.loads((out / "results.json").read_text())


def test_structure(result):
    out, text, rows, data = result
    for section in ("## Findings", "## Per-call cost", "## Sticking cost", "## All measurements"):
        assert section in text
    assert (out / "workprecision_chi0.8_k1e+12_r1e+10.png").stat().st_size > 10_000
    methods = {r["method"] for r in rows}
    assert {"cvodes-bdf5", "idas", "scipy-LSODA", "rigid-events", "rk4-fixed"} <= methods
    assert {r["sweep"] for r in rows} == {"tolerance", "stiffness", "steepness"}
    assert data["per_call"]["c_loop_ns_per_call"] > 0 and data["derive"]["derive_and_generate_s"] > 0
    assert all(s["status"] == "ok" for s in data["sticking"] if s["sticking_mode"])


def test_tighter_tolerance_is_not_much_worse(result):
    _, _, rows, _ = result
    for m in {r["method"] for r in rows}:
        pts = sorted(((float(r["rtol"]), float(r["err_state"])) for r in rows
                      if r["method"] == m and r["sweep"] == "tolerance" and r["ok"] == "True"), reverse=True)
        for (_, loose), (_, tight) in zip(pts, pts[1:]):
            if math.isfinite(loose) and math.isfinite(tight):
                assert tight <= 10 * loose + 1e-9, (m, pts)


def test_failures_are_reported_with_a_reason(result):
    _, text, rows, _ = result
    failed = [r for r in rows if r["ok"] == "False"]
    assert failed, "rk4-fixed at k = 1e12 cannot be run and must say so"
    for r in failed:
        assert r["note"].strip()
    assert "rk4-fixed** failed at chi=0.8 k=1e+12" in text and "steps for" in text
    good = [r for r in rows if r["method"] == "cvodes-bdf5" and r["sweep"] == "tolerance"]
    assert all(int(r["impacts"]) == int(r["impacts_ref"]) for r in good)
