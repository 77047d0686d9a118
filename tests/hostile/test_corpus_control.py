"""The hostile-input corpus over the control API (``selfimpact.control.ocp``) and more of the Python API, each case
with its expected outcome class, as in test_corpus.py:

- ``refused``: a ``SettingError`` (a ``ValueError``) whose message holds the given words (the argument's name, and
  its value or what is allowed), raised before anything is built or solved; never another exception;
- ``correct``: the call completes and its result is what it says.

Before issue 29 a NaN or 3-entry ``x0`` ended in a CasADi RuntimeError inside the NLP's construction, and
``target = nan`` reached IPOPT (Invalid_Number_Detected after dozens of NaN warnings).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from selfimpact.control import ocp
from selfimpact.runtime import Model, SettingError, SolverOptions, simulate

NAN, INF = float("nan"), float("inf")


@pytest.fixture(scope="module")
def swing():
    return Model.load("swing")


@pytest.fixture(scope="module")
def solved(swing):
    """The tuned swing (N = 25, ~1.5 s): the result the resimulate cases start from."""
    return ocp.swing(swing, N=25)


# -- refused: swing ----------------------------------------------------------------------------------------

REFUSED_SWING = [
    ({"x0": [NAN, 0, 0, 0]}, "x0 = [nan, 0, 0, 0]: allowed 4 finite numbers"),
    ({"x0": [0, 0, 0]}, "x0 = [0, 0, 0]: allowed 4 finite numbers"),
    ({"x0": [0, 0, 0, 0, 0]}, "x0 = [0, 0, 0, 0, 0]"),
    ({"x0": [INF, 0, 0, 0]}, "x0 = [inf, 0, 0, 0]"),
    ({"x0": "-1,-1,0,0"}, "x0 = '-1,-1,0,0'"),
    ({"x0": [complex(1, 1), 0, 0, 0]}, "x0 = [(1+1j), 0, 0, 0]"),
    ({"x0": [[0, 0], [0, 0]]}, "x0 = [[0, 0], [0, 0]]"),
    ({"x0": [True, False, True, False]}, "x0 = [True, False, True, False]"),
    ({"x0": {"theta1": 0}}, "x0 = {'theta1': 0}"),
    ({"x0": [0.1, 0.5, 0, 0]}, "rad penetration of the knee stopper"),
    ({"target": NAN}, "target = nan: allowed a finite real number [rad]"),
    ({"target": INF}, "target = inf"),
    ({"target": "0.8"}, "target = '0.8'"),
    ({"target": None}, "target = None"),
    ({"target": True}, "target = True"),
    ({"T": 0.0}, "T = 0.0: allowed a finite number > 0 [s]"),
    ({"T": -0.5}, "T = -0.5"),
    ({"T": NAN}, "T = nan"),
    ({"T": INF}, "T = inf"),
    ({"T": 10**400}, "T = 1000000000"),
    ({"N": 0}, "N = 0: allowed an integer 1 <= N <= 10000"),
    ({"N": -3}, "N = -3"),
    ({"N": 25.0}, "N = 25.0"),
    ({"N": True}, "N = True"),
    ({"N": 10**7}, "N = 10000000"),
    ({"substeps": 0}, "substeps = 0: allowed an integer 1 <= substeps <= 1000"),
    ({"substeps": "4"}, "substeps = '4'"),
    ({"u_max": 0.0}, "u_max = 0.0: allowed a finite number > 0 [N m]"),
    ({"u_max": -1.0}, "u_max = -1.0"),
    ({"u_max": NAN}, "u_max = nan"),
    ({"omega_max": 0}, "omega_max = 0: allowed a finite number > 0 [rad/s]"),
    ({"omega_max": INF}, "omega_max = inf"),
    ({"chi": 0.0}, "chi = 0.0: allowed 0 < chi <= 1"),
    ({"chi": 1.5}, "chi = 1.5"),
    ({"chi": NAN}, "chi = nan"),
    ({"chi": "0.8"}, "chi = '0.8'"),
    ({"k": 0.0}, "k = 0.0: allowed a finite number > 0 [N m/rad]"),
    ({"k": INF}, "k = inf"),
    ({"k": 1e7}, "RK4's stability limit"),
    ({"r": -1.0}, "r = -1.0: allowed a finite number > 0"),
    ({"end": "nowhere"}, "end = 'nowhere': allowed 'stopper'"),
    ({"end": None}, "end = None"),
    ({"end": ["rest"]}, "end = ['rest']"),
    ({"settings": "m1=7"}, "settings = 'm1=7': allowed a dict"),
    ({"settings": [("m1", 7.0)]}, "settings = [('m1', 7.0)]"),
    ({"settings": {"chi": 0.5}}, "settings ['chi']: give chi, k and r as arguments of swing"),
    ({"settings": {"m1": 7.0}}, "setting 'm1' = 7.0"),
    ({"stopper": "ankle"}, "stopper = 'ankle': allowed one of the stoppers of scene 'swing': knee"),
    ({"stopper": 3}, "stopper = 3"),
    ({"max_iter": 0}, "max_iter = 0: allowed an integer 1 <= max_iter"),
    ({"max_iter": 1.5}, "max_iter = 1.5"),
    ({"print_level": 13}, "print_level = 13: allowed an integer 0 <= print_level <= 12"),
]


@pytest.mark.parametrize("kwargs, words", REFUSED_SWING, ids=[repr(k)[:60] for k, _ in REFUSED_SWING])
def test_swing_refuses(swing, kwargs, words):
    with pytest.raises(SettingError) as info:
        ocp.swing(swing, **kwargs)
    assert words in str(info.value)


REFUSED_SCENES = [
    ("paper", "swing", {}, "needs the hip torque (input 'hip')"),
    ("arm4", "swing", {}, "needs the hip torque"),
    ("free", "defaults", {}, "scene 'free' has no stopper"),
    ("leg3", "swing", {"x0": [0.0] * 4}, "x0 = [0.0, 0.0, 0.0, 0.0]: allowed 6 finite numbers (theta1, theta2, "
                                         "theta3 [rad], omega1, omega2, omega3 [rad/s])"),
    ("leg3", "identify", {}, "identify fits the damping c and stiffness k of the two-link format's knee"),
]


@pytest.mark.parametrize("scene, call, kwargs, words", REFUSED_SCENES)
def test_scenes_the_problem_does_not_fit_are_refused(scene, call, kwargs, words):
    with pytest.raises(SettingError) as info:
        getattr(ocp, call)(Model.load(scene), **kwargs)
    assert words in str(info.value)


@pytest.mark.parametrize("model", ["swing", None, 42])
def test_a_model_that_is_not_a_model_is_refused(model):
    for call in (ocp.swing, ocp.defaults, ocp.identify, ocp.hip_input):
        with pytest.raises(SettingError, match=r"model = .*: allowed a selfimpact.runtime.Model"):
            call(model)


# -- refused: resimulate and identify ------------------------------------------------------------------------

REFUSED_RESIMULATE = [
    ({"chi": 0.0}, "chi = 0.0: allowed 0 < chi <= 1"),
    ({"chi": 2}, "chi = 2"),
    ({"k": -1.0}, "k = -1.0: allowed a finite number > 0 [N m/rad]"),
    ({"k": NAN}, "k = nan"),
    ({"r": 0}, "r = 0"),
    ({"dt_out": 0.0}, "dt_out = 0.0: allowed a finite number > 0 [s]"),
    ({"dt_out": 1.0}, "dt_out = 1.0: allowed 0 < dt_out <= the swing's horizon T = 0.5 s"),
    ({"dt_out": "1e-3"}, "dt_out = '1e-3'"),
]


@pytest.mark.parametrize("kwargs, words", REFUSED_RESIMULATE)
def test_resimulate_refuses(swing, solved, kwargs, words):
    with pytest.raises(SettingError) as info:
        ocp.resimulate(swing, solved, **kwargs)
    assert words in str(info.value)


def test_resimulate_refuses_what_is_not_a_swing_of_this_scene(swing, solved):
    with pytest.raises(SettingError, match=r"result = \{'u': \[0.1\]\}: allowed a SwingResult"):
        ocp.resimulate(swing, {"u": [0.1]})
    with pytest.raises(SettingError, match=r"result: states of shape \(26, 4\) and 25 torques: allowed a swing solved "
                                           r"on scene 'leg3' \(6 states per node"):
        ocp.resimulate(Model.load("leg3"), solved)


REFUSED_IDENTIFY = [
    ({"chi_true": 0.0}, "chi_true = 0.0: allowed 0 < chi_true <= 1"),
    ({"k_true": -1e6}, "k_true = -1000000.0: allowed a finite number > 0 [N m/rad]"),
    ({"r": INF}, "r = inf"),
    ({"T": 0.0}, "T = 0.0"),
    ({"rate": NAN}, "rate = nan"),
    ({"noise": -1e-4}, "noise = -0.0001: allowed a finite number >= 0 [rad]"),
    ({"seed": -1}, "seed = -1: allowed an integer 0 <= seed"),
    ({"seed": 1.5}, "seed = 1.5"),
    ({"guess": (0.0, 5.0)}, "guess = (0.0, 5.0): allowed two finite numbers (xi > 0, log10 k)"),
    ({"guess": "ab"}, "guess = 'ab'"),
    ({"guess": (0.1, NAN)}, "guess = (0.1, nan)"),
    ({"guess": (0.1,)}, "guess = (0.1,)"),
    ({"max_iter": 0}, "max_iter = 0"),
    ({"T": 1e3, "rate": 1e6}, "T = 1000 s at rate = 1e+06 Hz gives 1e+09 samples: allowed 1 .. 100000 samples "
                              "(shorten T or lower the rate)"),
    ({"T": 1e-3, "rate": 100.0}, "gives 0 samples: allowed 1 .. 100000 samples (lengthen T or raise the rate)"),
    ({"T": 1e300, "rate": 1e300}, "gives inf samples"),
]


@pytest.mark.parametrize("kwargs, words", REFUSED_IDENTIFY)
def test_identify_refuses(paper, kwargs, words):
    with pytest.raises(SettingError) as info:
        ocp.identify(paper, **kwargs)
    assert words in str(info.value)


# -- refused: the engine's Python API (already refused; pinned here so it stays so) ---------------------------

REFUSED_API = [
    (lambda m: Model.load(""), "a scene name has"),
    (lambda m: Model.load("../etc"), "no generated CasADi module"),
    (lambda m: m.parameters({"Chi": 0.8}), "setting 'Chi' = 0.8: scene 'paper' has free parameters"),
    (lambda m: m.parameters({"m1": 1.0}), "m1 is baked into this scene"),
    (lambda m: m.parameters({"chi": 1e-400}), "setting 'chi' = 0.0: allowed 0 < chi <= 1"),
    (lambda m: m.parameters({"k": 10**400}), "setting 'k' = 1000"),
    (lambda m: m.contacts({"chi": 5}), "setting 'chi' = 5"),
    (lambda m: simulate(m, {"chi": 0.8, "r": 10**400}, t_end=0.01), "setting 'r'"),
    (lambda m: simulate(m, {"c": 10**400}, t_end=0.01), "setting 'c'"),
    (lambda m: simulate(m, {"chi": 0.8}, t_end=10**400), "t_end"),
    (lambda m: simulate(m, {"chi": 0.8}, t_end=0.01, x0=[10**400, 0, 0, 0]), "initial state x0"),
    (lambda m: simulate(m, {"chi": 0.8}, t_end=0.01, start_inside="yes"), "start_inside = 'yes': allowed True"),
    (lambda m: simulate(m, {"chi": 0.8}, t_end=0.01, mode=None), "mode = None"),
    (lambda m: simulate(m, {"chi": 0.8}, t_end=0.01, options=SolverOptions(dt_out=10**400)), "dt_out"),
    (lambda m: SolverOptions(rtol=10**400).check(), "rtol"),
]


@pytest.mark.parametrize("call, words", REFUSED_API, ids=[w for _, w in REFUSED_API])
def test_api_refuses(paper, call, words):
    with pytest.raises(SettingError) as info:
        call(paper)
    assert words in str(info.value)


# -- correct ------------------------------------------------------------------------------------------------

def test_numpy_scalars_and_arrays_are_taken(swing):
    res = ocp.swing(swing, N=np.int64(25), substeps=np.int32(4), target=np.float64(0.8), u_max=np.float32(0.5),
                    x0=np.array([-1, -1, 0, 0]), chi=np.float64(0.8))
    assert res.success and res.settings["N"] == 25 and type(res.settings["N"]) is int
    assert abs(res.x[-1, 0] - 0.8) < 1e-8 and res.settings["u_max"] == 0.5


def test_a_tuple_start_of_ints_and_floats_solves(swing):
    res = ocp.swing(swing, N=25, x0=(-1, -1.0, 0, 0.0))
    assert res.success and abs(res.x[-1, 0] - 0.8) < 1e-8 and res.binding is None


def test_resimulate_takes_numpy_arguments(swing, solved):
    again = ocp.resimulate(swing, solved, chi=np.float64(0.8), k=np.float64(10.0), r=np.int64(1000),
                           dt_out=np.float64(0.01))
    assert again.settings == {"chi": 0.8, "k": 10.0, "r": 1000.0} and np.all(np.isfinite(again.x))


def test_identify_runs_on_a_short_record(paper):
    # 0.3 s at 200 Hz, 5 Levenberg-Marquardt steps: xi within 5 % of the truth (measured 1 %)
    fit = ocp.identify(paper, T=0.3, rate=200.0, max_iter=5)
    assert fit.xi == pytest.approx(fit.xi_true, rel=0.05) and math.isfinite(fit.log10_k)
    assert fit.data.shape == fit.fit.shape == (60, 2)


def test_the_corpus_is_large():
    n = (len(REFUSED_SWING) + len(REFUSED_SCENES) + 3 + len(REFUSED_RESIMULATE) + 1 + len(REFUSED_IDENTIFY)
         + len(REFUSED_API) + 4)
    assert n >= 100, n
