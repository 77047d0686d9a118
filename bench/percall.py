"""Per-call cost of the generated right-hand side in each back end, and the cost of derive + generate."""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from selfimpact.runtime import cbuild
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


#: a user's scene (CasADi only, chi free), beside the shipped ones in a source checkout
LEG = Path(__file__).resolve().parent.parent / "scenes" / "examples" / "leg.toml"


def _timed(args: list[str]) -> tuple[float, float, str]:
    """Wall and CPU (user + sys) seconds of a fresh child process, and its stdout."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), out


def _cold_generate(scene: str, tmp: Path) -> dict:
    """``selfimpact generate SCENE --out TMP`` in a fresh interpreter (what a user waits for after editing a
    scene: start-up, imports, derivation, CSE, templates, files), then the generated CasADi module loaded in
    another fresh interpreter (the SX Functions built: what makes the scene usable)."""
    gen_wall, gen_cpu, _ = _timed([sys.executable, "-m", "selfimpact.cli", "generate", scene, "--out", str(tmp)])
    name = Path(scene).stem if scene.endswith(".toml") else scene
    code = ("import time, sys; t = time.perf_counter(); from selfimpact.runtime.model import Model; "
            "Model.load(sys.argv[1]); print(time.perf_counter() - t)")
    load_wall, load_cpu, out = _timed([sys.executable, "-c", code, str(tmp / name)])
    return {"generate_s": gen_wall, "generate_cpu_s": gen_cpu, "load_s": float(out.split()[0]),
            "load_process_s": load_wall, "load_process_cpu_s": load_cpu}


def derive_cost() -> dict:
    """Cold derive + generate of the paper scene, in a fresh interpreter (no caches).

    derive_and_generate_s: ``emit.render`` of the paper scene, imports included, in a fresh interpreter.
    generate_cli_s (and _cpu_s, user + sys): the whole ``selfimpact generate paper --out DIR``, a fresh process.
    load_generated_casadi_cold_s: importing the module just generated and building its Functions, in a fresh
    interpreter (the import of CasADi included); load_generated_casadi_s: the same, warm, in this process.
    generate_and_load_cold_s: the two cold figures added: from an edited scene to a usable model (issue 16:
    at most 2 s). ``generate`` compiles no C: the C builds are compiled on first use by the runtime
    (runtime/cbuild.py), measured as compile_c_s (paper.c, -O2, an empty build cache). The same figures
    for the leg example (a user's CasADi-only scene with chi free) carry the prefix leg_.
    """
    code = ("import time; t = time.perf_counter(); from selfimpact.derive import emit, scene; "
            "files = emit.render(scene.load('paper')); print(time.perf_counter() - t, len(files))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.split()
    t0 = time.perf_counter()
    Model.load("paper")
    load = time.perf_counter() - t0
    result = {"derive_and_generate_s": float(out[0]), "load_generated_casadi_s": load}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paper = _cold_generate("paper", tmp / "paper-out")
        result.update({"generate_cli_s": paper["generate_s"], "generate_cli_cpu_s": paper["generate_cpu_s"],
                       "load_generated_casadi_cold_s": paper["load_s"],
                       "generate_and_load_cold_s": paper["generate_s"] + paper["load_s"]})
        if LEG.exists():
            leg = _cold_generate(str(LEG), tmp / "leg-out")
            result.update({"leg_generate_cli_s": leg["generate_s"], "leg_generate_cli_cpu_s": leg["generate_cpu_s"],
                           "leg_load_generated_casadi_cold_s": leg["load_s"],
                           "leg_generate_and_load_cold_s": leg["generate_s"] + leg["load_s"]})
        saved = cbuild.CACHE
        cbuild.CACHE = tmp / "cbuild"
        try:
            t0 = time.perf_counter()
            build(tmp / "paper-out" / "paper" / "paper.c")
            result["compile_c_s"] = time.perf_counter() - t0
        finally:
            cbuild.CACHE = saved
    return result
