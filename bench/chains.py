"""What chains cost: cold generation against N, the emitted ODE's size against N, and runs of the shipped chains
beside the paper's scene, all in one command so that the ratios compare like with like on a shared machine.

- cold ``generate``: a fresh ``selfimpact generate SCENE --out DIR`` per scene (a new process, nothing cached),
  the child's CPU time; the shipped leg3 and arm4 (targets: <= 5 s and <= 15 s) and synthetic chains of N = 2 .. 8
  uniform links with a stopper at every joint, chi given (damping ratio) and the ODE's Jacobian emitted;
- the emitted ``ode``'s operation count (after CSE, SymPy's count_ops) against N, from each manifest;
- CPU time of ``simulate`` over 2 s: paper (chi 0.8), leg3 and arm4 at their defaults, median of 3, interleaved,
  each model loaded once and run once before timing.

Run: ``python -m selfimpact.bench.chains [--quick] [--out FILE.md]``; results are recorded in
``bench/CHAIN_RESULTS.md``.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def synthetic(n: int) -> str:
    """A chain of n uniform links (1 kg, 0.3 m) with a stopper at every joint but the hip (chi 0.8, k 1e12)."""
    links = "".join(f'[[geometry.links]]\nname = "l{i}"\nmass = {1.0 + 0.1 * i:g}\nlength = {0.3 + 0.01 * i:g}\n'
                    for i in range(n))
    stops = "".join(f'[[stoppers]]\nname = "s{i}"\njoint = "l{i}"\nside = "upper"\nangle = 0.0\nk = 1e12\n'
                    f"chi = 0.8\n" for i in range(1, n))
    state = [-1.0] * n + [0.0] * n
    return (f'name = "chain{n}"\ntargets = ["casadi", "c"]\njacobian = true\noutputs = ["energy", '
            f'"angular_momentum", "contact_torque", "penetration", "joint_angles"]\n[geometry]\n{links}{stops}'
            f"[initial]\nstate = {state}\n")


def cold_generate(scene: str, out: Path) -> tuple[float, dict]:
    """(child CPU seconds, the manifest) of one cold ``selfimpact generate``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-m", "selfimpact.cli", "generate", scene, "--out", str(out)], check=True,
                   capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    name = Path(scene).stem if scene.endswith(".toml") else scene
    return cpu, json.loads((out / name / "manifest.json").read_text())


def generation(quick: bool) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scenes = [("paper", "paper", 2), ("leg3", "leg3", 3), ("arm4", "arm4", 4)]
        for n in ((2, 3, 4) if quick else (2, 3, 4, 5, 6, 8)):
            path = tmp / f"chain{n}.toml"
            path.write_text(synthetic(n))
            scenes.append((f"chain{n}", str(path), n))
        for label, scene, n in scenes:
            cpu, manifest = cold_generate(scene, tmp / "out")
            ops = manifest["operations"]["casadi"]
            rows.append({"scene": label, "links": n, "stoppers": len(manifest["contacts"]), "cpu_s": cpu,
                         "ode_ops": ops["ode"], "ode_jac_ops": ops.get("ode_jac")})
    return rows


def runs(quick: bool) -> list[dict]:
    from selfimpact.runtime import Model, simulate

    cases = [("paper", {"chi": 0.8}), ("leg3", {}), ("arm4", {})]
    models = {name: Model.load(name) for name, _ in cases}
    for name, settings in cases:
        simulate(models[name], settings, t_end=2.0)          # warm: maps and integrators built
    times: dict[str, list[float]] = {name: [] for name, _ in cases}
    impacts = {}
    for _ in range(1 if quick else 3):
        for name, settings in cases:
            c0 = time.process_time()
            run = simulate(models[name], settings, t_end=2.0)
            times[name].append(time.process_time() - c0)
            impacts[name] = (len(run.impacts), run.verdict.status, run.trajectory.stats.get("nsteps", 0))
    base = statistics.median(times["paper"])
    return [{"scene": name, "cpu_s": statistics.median(times[name]), "ratio": statistics.median(times[name]) / base,
             "impacts": impacts[name][0], "verdict": impacts[name][1], "steps": impacts[name][2]}
            for name, _ in cases]


def markdown(gen: list[dict], run: list[dict]) -> str:
    lines = ["| scene | links | stoppers | cold generate CPU [s] | ode ops | ode_jac ops |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['scene']} | {r['links']} | {r['stoppers']} | {r['cpu_s']:.2f} | {r['ode_ops']} | "
              f"{r['ode_jac_ops']} |" for r in gen]
    lines += ["", "| 2 s run | CPU [s] | / paper | impacts | CVODES steps | verdict |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['scene']} | {r['cpu_s']:.3f} | {r['ratio']:.2f} | {r['impacts']} | {r['steps']} | "
              f"{r['verdict']} |" for r in run]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 2 .. 4 only, one timing round")
    ap.add_argument("--out", type=Path, help="also write the tables to this file")
    args = ap.parse_args(argv)
    text = markdown(generation(args.quick), runs(args.quick))
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
