"""The generated C step's contract (tests/cstep/test_step_contract.c), per build, with and without -ffast-math:
every return code provoked (NULL arguments, h, the state, the inputs, every params field NaN and the documented
ranges, a penetration beyond the projection limit, an energy gain), x_next = x bit for bit and no events on every
error, strerror naming each code, the params and info struct sizes; and the angle reduction: 400 calls of 1 ms
from theta + 2 pi k land 2 pi k from those at k = 0 with the same impacts, for k = 1, 2, 4, ... up to the
header's THETA_MAX. PERIOD_TOL: double 1e-9 (measured: 1.1e-11 at k = 128, the raw angles near 2 pi k carrying
ulp(2 pi k) ~ 1e-13 rad of rounding per call); float 5e-3 (measured: 1.5e-5 at k = 1, 1.7e-4 at k = 4, below 1e-3 up
to k = 32: a float angle of ~200 rad is resolved to 1.5e-5 rad and each call's RK4 increment of ~3e-3 rad is
rounded to it, 400 times, and the rates follow through the impacts)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
GEN = HERE.parents[1] / "generated"
#: (build prefix, scene folder, scalar): the paper's leg without and with inputs (embedded has two torques)
BUILDS = (("paper", "paper", "double"), ("paper_f32", "paper", "float"), ("embedded", "embedded", "double"),
          ("embedded_f32", "embedded", "float"), ("leg3", "leg3", "double"), ("arm4", "arm4", "double"))
#: the open start of the two-link scenes, its knee gap theta2 - theta1 and the direction moving it by +1: a kicked
#: swing whose knee strikes at 0.10 s (embedded is C only: no CasADi model to ask); the chains start from their
#: scene's state (leg3's ankle strikes at 0.21 s, arm4's elbow at 0.31 s)
STARTS = {"paper": ([0.3, -0.6, 3.0, 0.0], -0.9, [0.0, 1.0, 0.0, 0.0])}
STARTS["embedded"] = STARTS["paper"]
PERIOD_TOL = {"double": 1e-9, "float": 5e-3}


#: scenes with a stopper on the first joint (a gap in theta_1 itself, not 2 pi-periodic): no periodicity check
GROUNDED = {"leg3"}


def _start(folder: str) -> tuple[list[float], float, list[float]]:
    """(x_open, gap of the first stopper there, a direction in x moving that gap by +1 and no other joint's angle):
    the first stopper's joint and every link after it turned together."""
    from selfimpact.runtime.model import Model

    if folder in STARTS:
        return STARTS[folder]
    model = Model.load(folder)
    x = list(model.initial_state)
    contact = model.contacts(model.parameters())[0]
    g0 = float(contact.gap(x)[0])
    nq = len(x) // 2
    for j in range(nq):
        d = [1.0 if j <= k < nq else 0.0 for k in range(2 * nq)]
        moved = float(contact.gap([a + b for a, b in zip(x, d)])[0]) - g0
        if abs(abs(moved) - 1.0) < 1e-9:
            return x, g0, [v / moved for v in d]
    raise AssertionError(f"{folder}: no joint turns the first stopper's gap")


def _build(tmp_path: Path, prefix: str, folder: str, scalar: str, fast: bool) -> Path:
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    spec = json.loads((GEN / folder / "manifest.json").read_text())["step"]
    x_open, g0, plus = _start(folder)

    def brace(v):
        return "{" + ",".join(repr(float(a)) for a in v) + "}"

    inputs = len(spec["inputs"])
    out = tmp_path / f"contract_{prefix}{'_fast' if fast else ''}"
    cmd = ["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wshadow", "-Wdouble-promotion",
           *(["-ffast-math"] if fast else []), f"-I{GEN / folder}", f"-DSTEP_H=\"{prefix}_step.h\"",
           f"-DPREFIX={prefix}", f"-DPREFIX_MACRO={prefix.upper()}",
           f"-DSCALAR={scalar}", f"-DX_OPEN={brace(x_open)}", f"-DOPEN_GAP={g0!r}", f"-DGAP_PLUS={brace(plus)}",
           f"-DPERIOD_TOL={PERIOD_TOL[scalar]!r}", f"-DPERIODIC={0 if folder in GROUNDED else 1}",
           *([f"-DSTEP_INPUTS={inputs}"] if inputs else []),
           str(HERE / "test_step_contract.c"), str(GEN / folder / f"{prefix}_step.c"), "-lm", "-o", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(cmd)}\n{done.stderr}"
    return out


@pytest.mark.parametrize("fast", [False, True], ids=["plain", "fast-math"])
@pytest.mark.parametrize("prefix, folder, scalar", BUILDS)
def test_step_contract(tmp_path, prefix, folder, scalar, fast):
    exe = _build(tmp_path, prefix, folder, scalar, fast)
    done = subprocess.run([str(exe)], capture_output=True, text=True)
    lines = done.stdout.splitlines()
    assert done.returncode == 0 and lines[-1] == "0 failure(s)", done.stdout + done.stderr
    names = {line.split()[0] for line in lines[:-1]}
    # every check ran (the params' NaN checks one per field of the manifest)
    params = json.loads((GEN / folder / "manifest.json").read_text())["step"]["params"]
    assert {f"param_nan_{n}" for n in params} <= names
    assert {"null_p", "h_nan", "x_nan", "theta_range", "penetration_refused", "penetration_projected",
            "energy_gain_refused", "strerror", "periodic"} <= names
    assert ("periodic skipped" in lines) == (folder in GROUNDED), done.stdout


@pytest.mark.parametrize("prefix, folder, scalar", BUILDS)
def test_manifest_lists_the_params_struct(prefix, folder, scalar):
    # the manifest's step entry gives the params struct's fields in order and each build's defaults: they must be
    # <P>_STEP_PARAMS_DEFAULT (read through the library's params_default; float fields to float resolution)
    from selfimpact.runtime.cstep import CStep

    spec = json.loads((GEN / folder / "manifest.json").read_text())["step"]
    cs = CStep(GEN / folder, c_type=scalar)
    names = [n for n, _ in cs.Params._fields_]
    assert names == spec["params"]
    defaults = spec["builds"][scalar]["defaults"]
    assert sorted(defaults) == sorted(names)
    rel = 1e-15 if scalar == "double" else 6e-8
    for name in names:
        assert getattr(cs.params, name) == pytest.approx(defaults[name], rel=rel), name
    assert names[:spec["nc"]] == (["chi"] if spec["nc"] == 1 else [f"{s}_chi" for s in spec["stoppers"]])
