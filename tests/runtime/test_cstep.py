"""runtime.cstep: the generated C step from Python (the fast rigid mode) against the rigid golden vectors."""

import shutil

import pytest

from selfimpact.bench.cstep import VECTORS, errors, read_vectors
from selfimpact.runtime.cstep import CStep
from selfimpact.runtime.model import SettingError

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="no C compiler")


@pytest.mark.parametrize("c_type, tol_t, tol_e", [("double", 1e-6, 1e-6), ("float", 2e-5, 2e-6)])
def test_c_step_from_python_matches_the_rigid_mode(c_type, tol_t, tol_e):
    cases = [c for c in read_vectors(VECTORS / "rigid.txt") if c["name"] == "bent"]
    cs = CStep("paper", c_type)
    for case in cases:
        cs.set(chi=case["chi"])
        _, xs, imps = cs.run(case["x0"], case["t_end"], 1e-3)
        dt, de = errors(case, imps)
        assert dt <= tol_t and de <= tol_e, (case["chi"], dt, de)
        assert len(xs) == 2001


def test_unknown_parameter_and_missing_step_are_refused():
    cs = CStep("embedded")
    with pytest.raises(SettingError, match="no parameter 'k'"):
        cs.set(k=1.0)
    with pytest.raises(SettingError, match="no generated step"):
        CStep("free")


@pytest.mark.parametrize("scene, c_type", [("paper", "double"), ("paper", "float"), ("embedded", "double"),
                                           ("embedded", "float"), ("paper-elastic", "double")])
def test_c_damping_is_two_xi_sqrt_k_i_at_the_callers_k(scene, c_type):
    """``<prefix>_step_damping(p, k, chi)`` = 2 xi(chi) sqrt(k I) at the k given, not the scene's (a baked k once
    replaced it: the embedded scene's returned 1.27 for 1269.9 at k = 1e12). xi and I from the step's own functions;
    to 1e-12 relative in double, 1e-6 in float (its rounding)."""
    import ctypes
    import math

    cs = CStep(scene, c_type)
    scalar = ctypes.c_double if c_type == "double" else ctypes.c_float
    fn = getattr(cs.lib, f"{cs.prefix}_damping")
    fn.restype = scalar
    ratio = getattr(cs.lib, f"{cs.prefix}_damping_ratio")
    ratio.restype, ratio.argtypes = scalar, [scalar]
    inertia = cs.effective_inertia()
    for k in (1e6, 1e10, 1e12):
        for chi in (0.3, 0.8, 1.0):
            args = [ctypes.byref(cs.params)] + ([] if not cs.state_inertia else [None]) + [scalar(k), scalar(chi)]
            c = float(fn(*args))
            want = 2.0 * float(ratio(chi)) * math.sqrt(k * inertia)
            assert c == pytest.approx(want, rel=1e-12 if c_type == "double" else 1e-6, abs=1e-300), (k, chi)
