"""Bench of the generated rigid-impact step (issue 15): its error at h = 1 ms and 0.1 ms against the Python
rigid mode's golden vectors, its cost per 1 ms call in C, and the C step from Python (runtime.cstep) against
the runtime's rigid mode on the same cases, with ratios. Run: ``python -m selfimpact.bench.cstep``;
results recorded in bench/CSTEP_RESULTS.md."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from selfimpact.runtime import simulate
from selfimpact.runtime.cstep import CStep

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "tests" / "data" / "cstep"
VMIN = 0.05   # rad/s: impacts compared (as tests/cstep/Makefile)


def read_vectors(path: Path) -> list[dict]:
    cases, cur = [], None
    for line in path.read_text().splitlines():
        w = line.split()
        if not w or w[0].startswith("#"):
            continue
        if w[0] == "case":
            cur = {"name": w[1], "chi": float(w[2]), "t_end": float(w[3]), "impacts": []}
        elif w[0] == "x0":
            cur["x0"] = [float(v) for v in w[1:]]
        elif w[0] == "impact":
            cur["impacts"].append(tuple(float(v) for v in w[1:]))
        elif w[0] == "end":
            cases.append(cur)
    return cases


def errors(case: dict, impacts) -> tuple[float, float]:
    """Worst |impact time| and |energy after| differences [s, J] over the reference's impacts faster than VMIN,
    up to its first non-physical impact (closing speed <= 0; see tests/cstep/test_step.c)."""
    ref = case["impacts"]
    horizon = next((t - 1e-9 for t, vb, _, _ in ref if vb <= 0), case["t_end"])
    ts = np.array([i.t for i in impacts])
    es = np.array([i.energy_after for i in impacts])
    dt = de = 0.0
    for t, vb, _, e in ref:
        if vb <= VMIN or t > horizon:
            continue
        j = int(np.argmin(np.abs(ts - t)))
        dt, de = max(dt, abs(ts[j] - t)), max(de, abs(es[j] - e))
    return dt, de


def c_cost(build: str, scene: str, macro: str, scalar: str, inputs: int) -> str:
    cc = shutil.which("cc") or shutil.which("gcc")
    gen = ROOT / "generated" / scene
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "t"
        flags = [f"-I{gen}", f'-DSTEP_H="{build}_step.h"', f"-DPREFIX={build}", f"-DSCALAR={scalar}"]
        flags += [f"-DSTEP_INPUTS={inputs}"] if inputs else []
        subprocess.run([cc, "-std=c99", "-O2", *flags, str(ROOT / "bench" / "cstep_time.c"),
                        str(gen / f"{build}_step.c"), "-lm", "-o", str(exe)], check=True)
        return subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.strip()


def main() -> None:
    cases = read_vectors(VECTORS / "rigid.txt")
    print("## error against the Python rigid mode (worst over 12 cases; impacts > 0.05 rad/s)")
    for c_type in ("double", "float"):
        cs = CStep("embedded", c_type)
        for h in (1e-3, 1e-4):
            worst_t = worst_e = 0.0
            for case in cases:
                cs.set(chi=case["chi"])
                _, _, imps = cs.run(case["x0"], case["t_end"], h)
                dt, de = errors(case, imps)
                worst_t, worst_e = max(worst_t, dt), max(worst_e, de)
            print(f"{c_type:6s} h = {h:g} s: impact times {worst_t:.2e} s, energy after impacts {worst_e:.2e} J")
    print("## C cost of one 1 ms call (this machine)")
    for build, macro, scalar in (("embedded", "EMBEDDED", "double"), ("embedded_f32", "EMBEDDED_F32", "float")):
        print(f"{build}: {c_cost(build, 'embedded', macro, scalar, 2)}")
    print("## Python: runtime rigid mode vs the C step through ctypes (h = 1 ms), 2 s per case")
    cs = CStep("paper", "double")
    rows = []
    for case in cases:
        t0 = time.perf_counter()
        simulate("paper", {"chi": case["chi"]}, t_end=case["t_end"], x0=case["x0"], mode="rigid")
        t_py = time.perf_counter() - t0
        cs.set(chi=case["chi"])
        t0 = time.perf_counter()
        _, _, imps = cs.run(case["x0"], case["t_end"], 1e-3)
        t_c = time.perf_counter() - t0
        dt, de = errors(case, imps)
        rows.append((case["name"], case["chi"], t_py, t_c, dt, de))
        print(f"{case['name']:6s} chi={case['chi']:<6g} rigid {t_py:.3f} s  C step {t_c * 1e3:.1f} ms  "
              f"ratio {t_py / t_c:.0f}x  |dt| {dt:.1e} s  |dE| {de:.1e} J")
    ratios = [r[2] / r[3] for r in rows]
    print(f"median ratio {np.median(ratios):.0f}x (min {min(ratios):.0f}x)")


if __name__ == "__main__":
    main()
