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
