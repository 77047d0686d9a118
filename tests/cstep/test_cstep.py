"""The generated rigid-impact step (generated/<scene>/<prefix>_step.c) against the golden vectors, in plain C:
tests/cstep/Makefile builds tests/cstep/test_step.c for each build and runs it on tests/data/cstep/rigid.txt
(the Python rigid mode) and compliant.txt (the compliant k = 1e12 run); the tolerances are the Makefile's
(double: 1e-6 s and 1e-6 J against the rigid reference; float: 2e-5 s and 2e-6 J)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
BUILDS = ("embedded", "embedded_f32", "paper", "paper_f32")
CASES = 12   # cases per vectors file (tests/cstep/vectors.py: 3 starts x 4 chi)


def _make(tmp_path: Path, target: str) -> str:
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    done = subprocess.run(["make", "-s", "-C", str(HERE), f"BUILD={tmp_path}", target],
                          capture_output=True, text=True)
    assert done.returncode == 0, f"make {target} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def _ok_lines(out: str) -> int:
    lines = [line for line in out.splitlines() if re.search(r" (ok|FAIL)$", line)]
    assert all(line.endswith(" ok") for line in lines), out
    return len(lines)


@pytest.mark.parametrize("build", BUILDS)
def test_step_matches_golden_vectors(tmp_path, build):
    out = _make(tmp_path, f"check-{build}-plain")
    assert _ok_lines(out) == 2 * CASES, out


@pytest.mark.parametrize("build", BUILDS)
def test_step_converges_below_a_millisecond(tmp_path, build):
    # h = 1e-4 s against the rigid reference with the same tolerances, no error return and no impact that does
    # not close (the float build at 1e-4 s recorded 21 zero-impulse impacts at chi = 0.3 and chattered instead of
    # sticking); test_step.c checks both for every call
    out = _make(tmp_path, f"check-{build}-fine")
    assert _ok_lines(out) == CASES, out
    sticking = [int(m.group(1)) for m in re.finditer(r"chi=0\.3 .*stick-steps (\d+)", out)]
    # the chatter comes to rest: ~5400..6900 of the 20000 calls end stuck at chi = 0.3 (double and float alike)
    assert len(sticking) == 3 and min(sticking) > 4000, out


@pytest.mark.parametrize("build", [pytest.param(b, marks=pytest.mark.slow) if b.startswith("paper") else b
                                   for b in BUILDS])
def test_step_under_asan_ubsan(tmp_path, build):
    probe = subprocess.run(["cc", "-fsanitize=address,undefined", "-x", "c", "-", "-o", str(tmp_path / "probe")],
                           input="int main(void){return 0;}", capture_output=True, text=True)
    if probe.returncode != 0 or subprocess.run([str(tmp_path / "probe")]).returncode != 0:
        pytest.skip(f"the compiler cannot build or run with -fsanitize=address,undefined: {probe.stderr[:200]}")
    out = _make(tmp_path, f"check-{build}-asan")
    assert _ok_lines(out) == 2 * CASES, out


@pytest.mark.parametrize("build", [pytest.param(b, marks=pytest.mark.slow) if b != "embedded_f32" else b
                                   for b in BUILDS])
def test_step_under_valgrind(tmp_path, build):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    out = _make(tmp_path, f"check-{build}-valgrind")
    assert _ok_lines(out) == CASES, out
