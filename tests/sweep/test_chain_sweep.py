"""Sweeps on a chain: the spec's scene as a scene file beside it, a stopper's dotted parameter and a joint angle
as axes, the start coordinates checked against the scene's links, and a local run into a dataset whose columns
follow the chain."""

import pytest

from selfimpact.cli import main
from selfimpact.sweep import dataset
from selfimpact.sweep import spec as sp
from selfimpact.sweep.runner import prepare
from tests.chains import knee3

SPEC = """name = "c3"
scene = "knee3.toml"
t_end = 0.8
[grid]
"knee.chi" = [0.6, 0.9]
phi3 = [0.4, 0.9]
"""


@pytest.fixture
def chain_spec(tmp_path):
    (tmp_path / "knee3.toml").write_text(knee3())
    path = tmp_path / "c3.toml"
    path.write_text(SPEC)
    return path


def test_a_chain_spec_reads_its_scene_beside_it_and_sets_joint_angles(chain_spec, tmp_path):
    s = sp.load(chain_spec)
    assert s.name == "c3"                      # not the last axis' name
    assert s.scene == str((tmp_path / "knee3.toml").resolve())
    points = s.plan([-1.0, -1.0, 0.5, 0.0, 0.0, 0.0])
    assert len(points) == 4
    p = points[1]
    assert dict(p.settings) == {"knee.chi": 0.6} and p.x0[2] == pytest.approx(p.x0[1] + 0.9)
    names, rows = prepare(s, points)
    assert "knee.xi" in names and rows[0]["theta3_0"] == pytest.approx(-0.6)


def test_start_coordinates_beyond_the_chain_are_refused(chain_spec):
    s = sp.load(chain_spec)
    scene = str(chain_spec.parent / "knee3.toml")
    bad = sp.parse({**sp.tomllib.loads(SPEC), "scene": scene, "grid": {"theta4": [0.1]}})
    with pytest.raises(sp.SpecError, match=r"axis 'theta4': scene .* has 3 links \(thigh, shank, foot\)"):
        prepare(bad, bad.plan([-1.0, -1.0, 0.5, 0.0, 0.0, 0.0]))
    short = sp.parse({**sp.tomllib.loads(SPEC), "scene": scene, "x0": [-1.0, -1.0, 0.0, 0.0]})
    with pytest.raises(sp.SpecError, match="x0 = .*4 numbers.*3 links"):
        prepare(short, short.plan(None))
    assert s.axes == ("knee.chi", "phi3")
    for axis in ("phi1", "theta11", "omega0"):
        with pytest.raises(sp.SpecError, match=f"grid.{axis}: not a start coordinate; allowed theta1 .. theta10"):
            sp.parse({**sp.tomllib.loads(SPEC), "scene": scene, "grid": {axis: [0.1]}})


def test_a_local_chain_sweep_writes_rows_by_the_chains_columns(chain_spec, tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["sweep", str(chain_spec), "--workers", "1", "--out", str(out), "--no-figures"]) == 0
    assert "Traceback" not in capsys.readouterr().err
    table = dataset.read_runs(out)
    assert table.num_rows == 4
    cols = set(table.column_names)
    assert {"theta3_0", "omega3_0", "p_knee.xi", "p_knee.chi"} <= cols
    assert set(table.column("verdict").to_pylist()) == {"pass"}
    # one stopper: its own statistics are the pooled ones; the cleanest impact of each run restitutes the nominal
    # chi (measured within 7e-6; the later ones of a chi 0.6 run, in a sequence of small impacts, up to 0.638)
    for row in table.to_pylist():
        (knee,) = row["chi_eff_by_stopper"]
        assert knee["stopper"] == "knee" and knee["count"] == row["chi_eff_count"] >= 3
        assert knee["mean"] == row["chi_eff_mean"] and knee["min"] == pytest.approx(row["p_knee.chi"], abs=1e-4)
