"""Fuzz of the generated rigid-impact steps against their contract (tests/cstep/fuzz_step.c, built here with
-fsanitize=address,undefined -fno-sanitize-recover=all): seeded random calls with x (angles up to 1e38, rates up
to extremes, states on, near and deep inside the stoppers), h across decades, NaN/Inf/extreme entries in x, u and
every params field, x_next aliasing x, info NULL; and every combination of NULL arguments, each in a child process.

The verdict per call (fuzz_step.c's header): a return >= 0 comes with a finite state, an energy rise within
ENERGY_REL (T + |V|) + ENERGY_ABS (+ the held torques' work) -- the header's macros when it states them, else the
contract's numbers (double 1e-6 and 1e-12 J, float 64 ulps and 1e-9 J) -- and with finite, in-range inputs; an
error leaves x_next = x bit for bit and info without events; the return is a documented code; the sanitizers say
nothing. The default run makes QUICK_CALLS calls per build, ``-m slow`` SLOW_CALLS; the failing calls are printed
with their inputs in hex floats (``fuzz_step SEED K K+1`` replays call K).

A -ffast-math build either refuses to compile (the header's #error naming fast-math) or still refuses every NaN and
infinite input (``fuzz_step nan``): both the step alone and step and caller built that way."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
GEN = ROOT / "generated"
SRC = HERE / "fuzz_step.c"
SEED = 20261220
QUICK_CALLS = 2000
SLOW_CALLS = 200_000
#: the builds fuzzed: (scene, scalar); a scene whose step is not generated yet is skipped
WANTED = (("paper", "double"), ("paper", "float"), ("embedded", "float"), ("embedded", "double"),
          ("leg3", "double"), ("leg3", "float"), ("arm4", "double"), ("arm4", "float"))
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-DSANITIZE"]
SANITIZER_WORDS = ("runtime error", "AddressSanitizer", "LeakSanitizer", "UndefinedBehaviorSanitizer")


def build_info(scene: str, scalar: str) -> dict | None:
    """The build's prefix, files, sizes and start state from the scene's manifest.json, or None when the
    scene has no generated step of that type."""
    manifest = GEN / scene / "manifest.json"
    if not manifest.exists():
        return None
    m = json.loads(manifest.read_text())
    step = m.get("step") or {}
    b = (step.get("builds") or {}).get(scalar)
    if not b or not (GEN / scene / b["source"]).exists() or not (GEN / scene / b["header"]).exists():
        return None
    prefix = b["prefix"].removesuffix("_step")
    header = (GEN / scene / b["header"]).read_text()
    macro = prefix.upper()
    have = sorted(set(re.findall(rf"#define {macro}_STEP_(\w+)\b", header)))
    if re.search(rf"\b{prefix}_step_strerror\s*\(", header):
        have.append("STRERROR")
    return {"scene": scene, "scalar": scalar, "prefix": prefix, "macro": macro, "header": b["header"],
            "source": GEN / scene / b["source"], "nx": int(step["nx"]), "nu": len(step.get("inputs") or []),
            "x0": [float(v) for v in m["initial_state"]], "have": have, "params": list(step.get("params") or [])}


def flags(info: dict) -> list[str]:
    x0 = "{" + ",".join(repr(v) for v in info["x0"]) + "}"
    out = ["-std=c99", "-D_POSIX_C_SOURCE=200809L", "-g", "-Wall", "-Wextra", f"-I{GEN / info['scene']}",
           f"-DSTEP_H=\"{info['header']}\"", f"-DPREFIX={info['prefix']}", f"-DPREFIX_MACRO={info['macro']}",
           f"-DSCALAR={info['scalar']}", f"-DNX_={info['nx']}", f"-DX0={x0}"]
    if info["nu"]:
        out.append(f"-DSTEP_INPUTS={info['nu']}")
    out += [f"-DHAVE_{name}" for name in info["have"]]
    return out


def _cc() -> str:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc)")
    return cc


@pytest.fixture(scope="module")
def sanitizers(tmp_path_factory) -> None:
    cc = _cc()
    tmp = tmp_path_factory.mktemp("probe")
    probe = subprocess.run([cc, *SANITIZE, "-x", "c", "-", "-o", str(tmp / "probe")],
                           input="#include <sanitizer/common_interface_defs.h>\nint main(void){return 0;}",
                           capture_output=True, text=True)
    if probe.returncode != 0 or subprocess.run([str(tmp / "probe")]).returncode != 0:
        pytest.skip(f"the compiler cannot build or run with -fsanitize=address,undefined: {probe.stderr[:200]}")


def compile_fuzz(info: dict, out: Path, extra: list[str], step_extra: list[str] | None = None) -> Path:
    """Build fuzz_step for one build with extra flags on both files, or step_extra on the step only."""
    cc = _cc()
    exe = out / f"fuzz_{info['prefix']}"
    if step_extra is None:
        cmd = [cc, *flags(info), "-O1", *extra, str(SRC), str(info["source"]), "-lm", "-o", str(exe)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        assert done.returncode == 0, f"{' '.join(cmd)}\n{done.stderr}"
        return exe
    obj = out / f"step_{info['prefix']}.o"
    cmd = [cc, *flags(info), "-O2", *step_extra, "-c", str(info["source"]), "-o", str(obj)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise CompileRefused(done.stderr)
    cmd = [cc, *flags(info), "-O1", *extra, str(SRC), str(obj), "-lm", "-o", str(exe)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, f"{' '.join(cmd)}\n{done.stderr}"
    return exe


class CompileRefused(Exception):
    pass


def run_fuzz(exe: Path, *args: str) -> tuple[dict, str]:
    done = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=1800)
    out = done.stdout + done.stderr
    line = next((ln for ln in done.stdout.splitlines() if ln.startswith("SUMMARY")), None)
    assert line is not None, f"fuzz_step {' '.join(args)} stopped before its summary (exit {done.returncode}):\n" \
                             f"{out[-6000:]}"
    nums = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", line)}
    assert done.returncode == (1 if nums["violations"] else 0), out[-3000:]
    return nums, out


def _builds() -> list:
    params = []
    for scene, scalar in WANTED:
        info = build_info(scene, scalar)
        params.append(pytest.param(info, id=f"{scene}-{scalar}",
                                   marks=() if info else pytest.mark.skip(reason=f"generated/{scene} has no "
                                                                                  f"{scalar} step yet")))
    return params


_EXES: dict[str, Path] = {}


@pytest.fixture(scope="module")
def sanitized(tmp_path_factory, sanitizers):
    """The sanitized fuzz_step of a build, compiled once per module."""
    def get(info: dict) -> Path:
        key = info["prefix"]
        if key not in _EXES:
            _EXES[key] = compile_fuzz(info, tmp_path_factory.mktemp(key), SANITIZE)
        return _EXES[key]
    yield get
    _EXES.clear()


def _check(info: dict, exe: Path, calls: int) -> None:
    nums, out = run_fuzz(exe, str(SEED), str(calls))
    assert nums["calls"] == calls, out[-2000:]
    assert not any(w in out for w in SANITIZER_WORDS), out[-4000:]
    # the draw must reach both sides of the verdict, or it judged nothing
    assert nums["accepted"] > calls // 10 and nums["refused"] > calls // 20, out[-2000:]
    assert nums["violations"] == 0, f"{info['prefix']}_step breaks its contract:\n{out[-12000:]}"


@pytest.mark.parametrize("info", _builds())
def test_fuzz_quick(sanitized, info):
    exe = sanitized(info)
    _check(info, exe, QUICK_CALLS)


@pytest.mark.parametrize("info", _builds())
def test_null_arguments(sanitized, info):
    exe = sanitized(info)
    nums, out = run_fuzz(exe, "null")
    assert nums["calls"] == (15 if info["nu"] else 7), out
    assert nums["violations"] == 0, f"{info['prefix']}_step with NULL arguments:\n{out[-6000:]}"


@pytest.mark.slow
@pytest.mark.parametrize("info", _builds())
def test_fuzz_full(sanitized, info):
    exe = sanitized(info)
    _check(info, exe, SLOW_CALLS)


FAST_MATH = ["-ffast-math"]


@pytest.mark.parametrize("where", ["step", "both"])
@pytest.mark.parametrize("info", [p for p in _builds() if p.values[0] and p.values[0]["scene"] == "paper"])
def test_fast_math(tmp_path, info, where):
    """-ffast-math on the step (where = step) or on the step and its caller (both): either the build is refused
    with a message naming fast-math, or NaN and infinite inputs are still all refused with x_next = x."""
    try:
        exe = compile_fuzz(info, tmp_path, FAST_MATH if where == "both" else [], step_extra=FAST_MATH)
    except CompileRefused as refused:
        assert re.search(r"fast-math|FAST_MATH|finite-math", str(refused)), str(refused)[-2000:]
        return
    nums, out = run_fuzz(exe, "nan", str(SEED), str(QUICK_CALLS))
    assert nums["calls"] == QUICK_CALLS
    assert nums["violations"] == 0, f"{info['prefix']}_step built with -ffast-math lets NaN through:\n{out[-8000:]}"


#: float steps refuse up to this share of a controller's calls with ERR_ENERGY: none, since the energy bound
#: allows for the stored angles' rounding (STEP_ROUNDING). Before, 476 of 100,000 on paper_f32 and embedded_f32,
#: all at |theta| > 60 rad, where a float angle's rounding moved V by more than the bound of a small T + |V|
PLAUSIBLE_REFUSED_FLOAT = 0.0


@pytest.mark.parametrize("info", _builds())
def test_plausible_calls_advance(sanitized, info):
    """A controller's calls (near the start, turned by up to THETA_MAX, rates up to 50 rad/s, h = 1 ms, default
    params): none breaks the contract, and (nearly) none is refused with ERR_RESULT or ERR_ENERGY."""
    exe = sanitized(info)
    calls = 20 * QUICK_CALLS
    nums, out = run_fuzz(exe, "plausible", str(SEED), str(calls))
    assert nums["calls"] == calls and nums["violations"] == 0, out[-6000:]
    given_up = nums.get("given_up_result", 0) + nums.get("given_up_energy", 0)
    allowed = PLAUSIBLE_REFUSED_FLOAT * calls if info["scalar"] == "float" else 0
    assert given_up <= allowed, f"{given_up} of {calls} plausible calls refused:\n{out[-4000:]}"
