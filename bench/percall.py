"""Per-call cost of the generated right-hand side in each back end, and the cost of derive + generate."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from selfimpact.runtime.cbuild import CModel, build, compiler
from selfimpact.runtime.model import GENERATED, Model

HARNESS = r"""
#include <stdio.h>
#include <time.h>
#include "paper.h"
int main(void) {
    double x[4] = {0.1, 0.2, 1.0, -1.0}, p[3] = {1269.855, 1e12, 1e10}, xd[4], acc = 0.0;
    const long n = %(n)d;
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long i = 0; i < n; ++i) {
        x[0] = 0.1 + 1e-9 * (double)(i %% 1000);
        paper_ode(x, p, xd);
        acc += xd[2];
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)n;
    printf("%%.3f %%g\n", ns, acc);
    return 0;
}
"""


def c_loop_ns(n: int = 2_000_000) -> float:
    """ns per call of paper_ode in a C loop (compiled -O2, the generated source included as is)."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = tmp / "harness.c"
        src.write_text('#define _POSIX_C_SOURCE 199309L\n#include "paper.c"\n' + HARNESS % {"n": n})
        exe = tmp / "harness"
        folder = GENERATED / "paper"
        subprocess.run([compiler(), "-std=c99", "-O2", "-I", str(folder), str(src), "-o", str(exe), "-lm"],
                       check=True, capture_output=True, text=True)
        out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
        return float(out[0])


def per_call(quick: bool) -> dict:
    model = Model.load("paper")
    params = model.parameters()
    x = np.array([0.1, 0.2, 1.0, -1.0])
    n = 20_000 if quick else 100_000
    c = CModel("paper", params.vector, lib=build(GENERATED / "paper" / "paper.c"))
    t0 = time.perf_counter()
    for _ in range(n):
        c.ode(x)
    ctypes_us = (time.perf_counter() - t0) / n * 1e6
    f = model.function("ode")
    p = list(params.vector)
    m = n // 10
    t0 = time.perf_counter()
    for _ in range(m):
        f(x, p)
    casadi_us = (time.perf_counter() - t0) / m * 1e6
    X = np.tile(x[:, None], (1, n))
    fm = f.map(n)
    t0 = time.perf_counter()
    fm(X, p)
    casadi_map_ns = (time.perf_counter() - t0) / n * 1e9
    return {"c_loop_ns_per_call": c_loop_ns(200_000 if quick else 2_000_000),
            "c_via_ctypes_us_per_call": ctypes_us, "casadi_function_us_per_call": casadi_us,
            "casadi_map_ns_per_point": casadi_map_ns}


def derive_cost() -> dict:
    """Cold derive + generate of the paper scene, in a fresh interpreter (no caches)."""
    code = ("import time; t = time.perf_counter(); from selfimpact.derive import emit, scene; "
            "files = emit.render(scene.load('paper')); print(time.perf_counter() - t, len(files))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.split()
    t0 = time.perf_counter()
    Model.load("paper")
    load = time.perf_counter() - t0
    return {"derive_and_generate_s": float(out[0]), "load_generated_casadi_s": load}
