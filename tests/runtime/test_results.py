"""Saved runs: the .npz arrays and the JSON sidecar hold what the run holds (nothing dropped, nothing changed)."""

import json
import math

import numpy as np
import pytest

from selfimpact.runtime import results
from selfimpact.runtime.integrate import SolverOptions


def test_the_sidecar_holds_the_runs_statistics_settings_and_impacts(run_08, tmp_path):
    npz, side = results.save(run_08, tmp_path / "run.npz", extra={"summary": {"cycles": 2}})
    assert side == tmp_path / "run.json"
    arrays, meta = results.load(npz)
    assert meta == json.loads(side.read_text())
    tr = run_08.trajectory
    # solver statistics: exactly the run's, and a real run's (13 impacts in 2 s take thousands of steps)
    assert meta["stats"] == tr.stats and tr.stats["nsteps"] > 1000 and tr.stats["nfevals"] > tr.stats["nsteps"]
    assert meta["wall_time_s"] == tr.wall > 0
    assert meta["solver"] == {k: (v if not (isinstance(v, float) and math.isinf(v)) else "inf")
                              for k, v in SolverOptions().__dict__.items()}
    assert meta["scene"] == "paper" and meta["mode"] == "compliant" and meta["status"] == "ok"
    assert meta["failure"] is None and meta["t_end"] == 2.0 and meta["t_reached"] == tr.t[-1]
    assert meta["x0"] == list(run_08.x0) and meta["parameters"]["given"]["chi"] == 0.8
    assert meta["parameters"]["given"] == run_08.params.given
    assert meta["parameters"]["values"] == run_08.params.values
    assert meta["nominal_impact_duration_s"] == run_08.nominal_duration
    assert meta["summary"] == {"cycles": 2}
    assert len(meta["impacts"]) == len(run_08.impacts) == 13
    for saved, im in zip(meta["impacts"], run_08.impacts):
        assert saved == im.as_dict()
    assert [p["mode"] for p in meta["phases"]] == [p.mode for p in run_08.phases]
    # the arrays, and the sidecar's list of their shapes
    assert np.array_equal(arrays["t"], tr.t) and np.array_equal(arrays["x"], tr.x)
    for name, series in run_08.series.items():
        assert np.array_equal(arrays[f"series_{name}"], series)
    assert np.array_equal(arrays["impact_chi"], [im.chi for im in run_08.impacts])
    assert meta["arrays"] == {k: list(v.shape) for k, v in arrays.items()}
    assert not list(tmp_path.glob(".run-*"))   # no temporary left behind


def test_non_finite_values_are_saved_as_null(run_08, tmp_path):
    from dataclasses import replace

    run = replace(run_08, nominal_duration=float("nan"), t_end=float("inf"))
    _, meta = results.load(results.save(run, tmp_path / "nan.npz")[0])
    assert meta["nominal_impact_duration_s"] is None and meta["t_end"] is None


def test_a_path_that_is_not_npz_is_refused(run_08, tmp_path):
    with pytest.raises(results.OutputError, match="ending in .npz"):
        results.save(run_08, tmp_path / "run.txt")
