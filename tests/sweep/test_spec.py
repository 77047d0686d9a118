"""Sweep specs: the shipped ones, grids, samples, quick versions, point keys, and every bad input named."""

import math

import numpy as np
import pytest

from selfimpact.sweep import spec as sp
from selfimpact.sweep.cli import shipped_spec

X0 = (-1.0, -1.0, 0.0, 0.0)
BASE = {"scene": "paper", "t_end": 1.0}


def test_shipped_chi_scan_has_200_chi_values_in_steps_of_0_005():
    s = sp.load(shipped_spec(sp.Path("chi-scan")))
    points = s.plan(X0)
    chi = np.array([dict(p.settings)["chi"] for p in points])
    assert len(points) == 200 and s.t_end == 20.0 and s.scene == "paper"
    np.testing.assert_allclose(chi, 0.005 * np.arange(1, 201), rtol=0, atol=1e-15)
    assert all(dict(p.settings)["k"] == 1e12 and dict(p.settings)["r"] == 1e10 for p in points)
    assert {p.x0 for p in points} == {X0}
    quick = s.plan(X0, quick=True)
    assert [dict(p.settings)["chi"] for p in quick] == [0.005, 0.205, 0.405, 0.6, 0.8, 1.0]
    assert {p.t_end for p in quick} == {1.0}


def test_shipped_start_map_covers_theta1_and_the_knee_outside_the_stopper():
    s = sp.load(shipped_spec(sp.Path("start-map")))
    points = s.plan(X0)
    x0 = np.array([p.x0 for p in points])
    knee = x0[:, 1] - x0[:, 0]
    assert len(points) == 17 * 16 and s.axes == ("theta1", "knee")
    assert knee.max() <= 1e-12 and knee.min() == pytest.approx(-2.0, abs=1e-12)
    assert x0[:, 0].min() == -1.5 and x0[:, 0].max() == 1.5 and np.all(x0[:, 2:] == 0)
    quick = s.plan(X0, quick=True)
    q = np.array([p.x0 for p in quick])
    assert len(quick) == 9 and {p.t_end for p in quick} == {0.5}
    assert sorted(set(q[:, 0])) == [-1.5, 0.0, 1.5]   # ends of each axis kept


def test_grid_is_a_product_first_axis_slowest_and_log_scale():
    s = sp.parse({**BASE, "grid": {"k": {"start": 1e6, "stop": 1e12, "num": 3, "scale": "log"},
                                   "chi": [0.5, 0.8]}})
    got = [(dict(p.settings)["k"], dict(p.settings)["chi"]) for p in s.plan(X0)]
    assert got == [(1e6, 0.5), (1e6, 0.8), (1e9, 0.5), (1e9, 0.8), (1e12, 0.5), (1e12, 0.8)]
    assert [p.index for p in s.plan(X0)] == list(range(6))


def test_latin_hypercube_puts_one_sample_in_each_stratum_of_each_axis():
    s = sp.parse({**BASE, "sample": {"method": "lhs", "n": 50, "seed": 7,
                                     "ranges": {"chi": [0.2, 1.0], "theta1": [-1.0, 0.0]}}})
    points = s.plan(X0)
    chi = np.array([dict(p.settings)["chi"] for p in points])
    th = np.array([p.x0[0] for p in points])
    assert sorted(np.floor((chi - 0.2) / 0.8 * 50).astype(int)) == list(range(50))
    assert sorted(np.floor((th + 1.0) * 50).astype(int)) == list(range(50))
    again = [p.x0 for p in s.plan(X0)]
    assert again == [p.x0 for p in points]   # seeded: the same plan every time
    rnd = sp.parse({**BASE, "sample": {"method": "random", "n": 200, "seed": 1, "ranges": {"omega1": [-2, 3]}}})
    om = np.array([p.x0[2] for p in rnd.plan(X0)])
    assert om.min() >= -2 and om.max() <= 3 and abs(om.mean() - 0.5) < 0.25   # 5 / sqrt(12 * 200) = 0.10


def test_point_keys_are_stable_distinct_and_shared_by_a_strided_plan():
    s = sp.parse({**BASE, "grid": {"chi": {"start": 0.1, "stop": 1.0, "num": 10}}})
    keys = [sp.point_key(s, p) for p in s.plan(X0)]
    assert len(set(keys)) == 10 and all(len(k) == 16 for k in keys)
    assert [sp.point_key(s, p) for p in s.plan(X0, stride=3)] == keys[::3]
    other = sp.parse({**BASE, "t_end": 2.0, "grid": {"chi": {"start": 0.1, "stop": 1.0, "num": 10}}})
    assert not set(keys) & {sp.point_key(other, p) for p in other.plan(X0)}


def test_solver_options_can_be_swept_as_integers():
    s = sp.parse({**BASE, "grid": {"max_num_steps": [50, 200000], "rtol": [1e-8]}})
    assert [dict(p.solver) for p in s.plan(X0)] == [{"max_num_steps": 50, "rtol": 1e-8},
                                                    {"max_num_steps": 200000, "rtol": 1e-8}]


BAD = [
    ({**BASE, "grid": {"chi": [0.5]}, "colour": 1}, ["colour", "unknown key", "allowed"]),
    ({**BASE, "grid": {"chi": [0.5]}, "t_end": -1.0}, ["t_end = -1.0", "0 < t_end <= 10000 s"]),
    ({**BASE, "grid": {"chi": [0.5]}, "t_end": "20"}, ["t_end = '20'", "allowed"]),
    ({**BASE, "grid": {"chi": [0.5]}, "scene": "../generated/paper"},
     ["scene = '../generated/paper'", "no generated folder"]),
    ({**BASE, "grid": {"chi": [0.5]}, "mode": "soft"}, ["mode = 'soft'", "compliant | rigid"]),
    ({**BASE, "grid": {"chi": [0.5]}, "x0": [1, 2, 3]}, ["x0 = [1, 2, 3]", "an angle, then a rate, per link"]),
    ({**BASE, "grid": {"chi": [0.5]}, "x0": [9.0, 0, 0, 0]}, ["x0[0] (theta1) = 9.0", "|theta1| <= 2 pi rad"]),
    ({**BASE, "grid": {"chi": []}}, ["grid.chi = []", "non-empty"]),
    ({**BASE, "grid": {"chi": {"start": 0.1, "stop": 1.0}}}, ["grid.chi", "missing num"]),
    ({**BASE, "grid": {"chi": {"start": 0.1, "stop": 1.0, "num": 0}}}, ["grid.chi.num = 0", "integer 1..1000000"]),
    ({**BASE, "grid": {"k": {"start": 0, "stop": 1, "num": 3, "scale": "log"}}}, ["grid.k", "start, stop > 0"]),
    ({**BASE, "grid": {"rtol": [2.0]}}, ["grid.rtol[0] = 2.0", "0 < value < 1"]),
    ({**BASE, "grid": {"max_order": [7]}}, ["grid.max_order[0] = 7", "integer 1..5"]),
    ({**BASE, "grid": {"omega1": [5000.0]}}, ["grid.omega1[0] = 5000.0", "|omega1| <= 1000 rad/s"]),
    ({**BASE, "grid": {"chi": [0.5]}, "settings": {"chi": 0.3}}, ["chi is both fixed", "one of them"]),
    ({**BASE, "grid": {"chi": [0.5]}, "settings": {"theta1": 0.3}}, ["settings.theta1", "not a scene parameter"]),
    ({**BASE}, ["none given", "at least one axis"]),
    ({**BASE, "sample": {"n": 5, "method": "sobol", "ranges": {"chi": [0.1, 1]}}},
     ["sample.method = 'sobol'", "random | lhs"]),
    ({**BASE, "sample": {"n": 5, "ranges": {"chi": [1, 0.1]}}}, ["sample.ranges.chi = [1, 0.1]", "low < high"]),
    ({**BASE, "grid": {"chi": {"start": 0.1, "stop": 1, "num": 1001}, "k": {"start": 1, "stop": 2, "num": 1000}}},
     ["1001000 runs", "at most 1000000"]),
    ({**BASE, "grid": {"chi": [0.5]}, "record": {"dt": 0.0}}, ["record.dt = 0.0", "1e-6 <= dt <= 10 s"]),
    ({**BASE, "grid": {"chi": [0.5]}, "solver": {"max_num_step": 5}}, ["solver.max_num_step", "unknown key"]),
    ({**BASE, "grid": {"chi": [0.5]}, "quick": {"points": 0}}, ["quick.points = 0", "integer 1..10000"]),
    ({**BASE, "grid": {"knee": [-1.0], "theta2": [0.0]}}, ["knee and theta2", "one of them"]),
    ({**BASE, "grid": {"chi": [0.5]}, "analysis": {"transient": 1.0}},
     ["analysis.transient = 1.0", "0 <= transient < 1"]),
    ({**BASE, "grid": {"chi": [0.5]}, "analysis": {"section": "energy"}}, ["analysis.section = 'energy'", "knee_rate"]),
    ({**BASE, "grid": {"chi": [0.5]}, "analysis": {"tolerance": 0}}, ["analysis.tolerance = 0", "0 < tolerance < 1"]),
    ({**BASE, "grid": {"chi": [0.5]}, "analysis": {"max_period": 0}}, ["analysis.max_period = 0", "integer 1..100"]),
    ({**BASE, "grid": {"chi": [0.5]}, "analysis": {"lyapunov": "yes"}}, ["analysis.lyapunov = 'yes'", "true | false"]),
    ({**BASE, "grid": {"chi": [0.5]}, "analysis": {"window": 3}}, ["analysis.window", "unknown key", "transient"]),
]


@pytest.mark.parametrize("data, words", BAD, ids=[w[0] for _, w in BAD])
def test_bad_specs_name_the_key_the_value_and_what_is_allowed(data, words):
    with pytest.raises(sp.SpecError) as info:
        sp.parse(data)
    for w in words:
        assert w in str(info.value)


def test_spec_text_is_never_evaluated(write_spec):
    path = write_spec('scene = "paper"\nt_end = 1.0\n[grid]\nchi = "__import__(\'os\').system(\'false\')"\n')
    with pytest.raises(sp.SpecError, match=r"grid.chi = \"__import__"):
        sp.load(path)
    with pytest.raises(sp.SpecError, match="not valid TOML"):
        sp.load(write_spec("scene = paper\n", "broken"))
    assert math.isfinite(sp.parse({**BASE, "grid": {"chi": 1}}).t_end)


def test_a_linear_axis_holds_the_decimal_values_it_names_so_a_row_stores_what_ran():
    # np.linspace(0.005, 1, 200) holds 43 values that are not the decimals 0.005 i (0.20499999999999999 ...)
    chi = sp.parse({**BASE, "grid": {"chi": {"start": 0.005, "stop": 1.0, "num": 200}}}).grid[0].values
    assert chi[99] == 0.5 and chi[40] == 0.205 and chi[0] == 0.005 and chi[-1] == 1.0
    assert all(float(f"{v:.12g}") == v for v in chi)
    fine = sp.parse({**BASE, "grid": {"chi": {"start": 0.6, "stop": 0.75, "num": 16}}}).grid[0].values
    assert list(fine) == [round(0.6 + 0.01 * i, 10) for i in range(16)]
    thirds = sp.parse({**BASE, "grid": {"chi": {"start": 0.0, "stop": 1.0, "num": 4}}}).grid[0].values
    assert thirds == (0.0, 1 / 3, 2 / 3, 1.0)             # correctly rounded where no decimal is exact
    s = sp.parse({**BASE, "grid": {"chi": [0.1]}, "settings": {"k": 1e12}})
    p = s.point(7, {"chi": 0.30000000000000004, "theta1": -0.5}, X0)
    assert dict(p.settings) == {"chi": 0.30000000000000004, "k": 1e12} and p.x0 == (-0.5, -1.0, 0.0, 0.0)
    assert p.index == 7 and dict(p.axes) == {"chi": 0.30000000000000004, "theta1": -0.5}


def test_the_analysis_table_and_its_part_in_a_run_s_key():
    s = sp.parse({**BASE, "grid": {"chi": [0.5]}})
    assert s.analysis == sp.Analysis(0.5, "theta1", 1e-3, 12, False)
    t = sp.parse({**BASE, "grid": {"chi": [0.5]}, "analysis": {"transient": 0.25, "section": "knee_rate",
                                                            "max_period": 4, "lyapunov": True}})
    assert t.analysis.section == "knee_rate" and t.analysis.lyapunov and t.analysis.transient == 0.25
    p = s.plan(X0)[0]
    assert sp.point_key(s, p) != sp.point_key(t, p)   # another classification: another row
    plotted = sp.parse({**BASE, "grid": {"chi": [0.5]}, "analysis": {"section": "omega2"}})
    assert sp.point_key(plotted, p) == sp.point_key(s, p)   # the plotted coordinate is not part of it


def test_scene_override_reads_a_path_from_the_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text("name = 'mine'\n")
    s = sp.parse({**BASE, "grid": {"chi": [0.5]}})
    assert s.with_scene("mine.toml").scene == str(tmp_path / "mine.toml")
    assert s.with_scene("leg3").scene == "leg3"
    with pytest.raises(sp.SpecError, match=r"--scene 'none.toml': no scene file at .*current folder"):
        s.with_scene("none.toml")
    with pytest.raises(sp.SpecError, match=r"--scene './nodir': no generated folder"):
        s.with_scene("./nodir")
    with pytest.raises(sp.SpecError, match=r"--scene 'a b': allowed the name of a generated scene"):
        s.with_scene("a b")
