"""Figures from a dataset: which ones a dataset supports, and that they are drawn from its values."""

import json

import numpy as np
import pytest

from selfimpact.sweep import dataset, figures

SCHEMA = dataset.run_schema(["chi"])


def _dataset(tmp_path, axes, rows):
    meta = {"format": 2, "name": "fig", "scene": "paper", "mode": "compliant", "record": {}, "axes": axes}
    w = dataset.Writer(tmp_path / "d", meta, SCHEMA)
    w.append(rows)
    w.release()
    return tmp_path / "d"


def test_a_start_map_over_theta1_and_the_knee_is_a_full_mesh(tmp_path):
    rows = []
    for i, (a, b) in enumerate((a, b) for a in (-1.0, 0.0, 1.0) for b in (-2.0, -1.0)):
        rows.append({"index": i, "key": f"k{i}", "theta1_0": a, "theta2_0": a + b, "energy_final": a * b,
                     "impacts_per_cycle_median": float(i), "impacts_per_cycle": [i], "verdict": "pass"})
    folder = _dataset(tmp_path, ["theta1", "knee"], rows)
    table = dataset.read_runs(folder)
    np.testing.assert_allclose(np.sort(figures.column(table, "knee")), [-2, -2, -2, -1, -1, -1], atol=1e-15)
    made = figures.draw(folder)
    assert [p.name for p in made] == ["start_map.png"] and made[0].stat().st_size > 10_000
    with pytest.raises(KeyError, match="axis 'omega9'"):
        figures.column(table, "omega9")


def test_a_bifurcation_diagram_marks_failed_runs(tmp_path):
    rows = [{"index": i, "key": f"k{i}", "p_chi": 0.1 * (i + 1), "impacts_per_cycle": [2, 2, 3][: i % 3 + 1],
             "impacts_per_cycle_median": 2.0, "energy_final": -0.12 + 0.001 * i,
             "verdict": "error" if i == 4 else "pass"} for i in range(10)]
    folder = _dataset(tmp_path, ["chi"], rows)
    made = figures.draw(folder)
    assert [p.name for p in made] == ["bifurcation.png"] and made[0].stat().st_size > 10_000
    assert json.loads((folder / "sweep.json").read_text())["axes"] == ["chi"]
