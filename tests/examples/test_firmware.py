"""examples/firmware: the 1 kHz loop on the host, the Cortex-M4F cross build (size, stack, no double
soft-float in the float step), and the qemu-arm instruction count (slow)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[2] / "examples" / "firmware"


def _make(tmp_path: Path, target: str) -> str:
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    done = subprocess.run(["make", "-s", "-C", str(FIRMWARE), f"BUILD={tmp_path}", target],
                          capture_output=True, text=True)
    assert done.returncode == 0, f"make {target}:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_host_loop_predicts_within_a_milliradian(tmp_path):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    out = _make(tmp_path, "host")
    assert "worst one-tick prediction error" in out


def test_cortex_m4f_build_size_stack_and_no_double_soft_float(tmp_path):
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("arm-none-eabi-gcc is not installed (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")
    out = _make(tmp_path, "m4")
    assert "no __aeabi_d* symbols" in out
    step_text = int(re.search(r"^\s*(\d+)\s+\d+\s+\d+\s+\d+\s+\w+\s+\S*step_m4\.o$", out, re.M).group(1))
    assert step_text <= 16 * 1024, out
    # stack: the sum of every frame of the step's object bounds the deepest chain (no recursion)
    frames = [int(m) for m in re.findall(r"embedded_f32_step\.c:\d+:\d+:\S+\t(\d+)\t", out)]
    assert frames and sum(frames) <= 1024, out


@pytest.mark.slow
def test_qemu_instruction_count(tmp_path):
    for tool in ("arm-none-eabi-gcc", "qemu-arm"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed")
    out = _make(tmp_path, "count")
    counts = {(m[0], m[1]): (int(m[2]), int(m[3])) for m in
              re.findall(r"calls=(\d) free_flight=(\d) events=(\d+) instructions=(\d+)", out)}
    base = counts[("0", "0")][1]
    assert counts[("1", "1")][1] - base < 4000     # a free-flight 1 ms step (measured 2.3k)
    events, worst = counts[("1", "0")]
    assert events >= 1 and worst - base < 2600 * (events + 1)   # measured 20.5k at 8 events
