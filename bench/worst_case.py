"""Worst case of the generated float step for firmware: the cost of one 1 ms call on a Cortex-M4F (instructions
under qemu-arm), its host time, its stack and its code size, searched over chi x starts x angle magnitudes.

The search: for each scene's float step (paper, the target; embedded, leg3 and arm4 recorded when generated), each
chi of a grid, each start (the scene's initial state and seeded variations: the chain turned as a whole, so it
stays on its stoppers, with rates) and each angle magnitude (2 pi k added to every angle, up to the header's
THETA_MAX), a host build (bench/worst_case_host.c) runs CALLS calls of 1 ms and keeps the calls with the most
events, every capped call and an even sample. Those states are run on the Cortex-M4F build (bench/worst_case_m4.c)
under qemu-arm, and each call's instructions are counted twice:

- ``singlestep``: ``qemu-arm -cpu max -singlestep -d exec,nochain`` logs one line per executed instruction (the
  method of examples/firmware/Makefile's ``count``);
- ``blocks``: ``qemu-arm -cpu max -d in_asm,exec,nochain`` logs each translated block's instructions once and each
  executed block once; the count is the sum of the executed blocks' lengths (independent of the first: other
  blocks, other log lines);

and the painted stack (4 kB below the caller's sp painted before each call; the deepest byte changed). From the
calls, the bound ``instructions <= base + events x per_event`` is fitted (base: the most expensive call without
events; per_event: the largest (instructions - base) / events) and checked on every call. The worst call is timed
on this machine (median of repeats, beside a refused call's time as the baseline, in the same process).
``-fstack-usage``/``-fcallgraph-info`` give the static stack of the step's call tree (the C library's sinf/cosf
have no entry: not counted there), ``arm-none-eabi-size`` the code.

``run(quick)`` returns rows ``{measure, value, goal, met}``; ``python -m bench.worst_case [--quick] [--dump PATH]
[--scenes a,b] [--gen DIR]`` prints them (and writes every measured call to PATH.<prefix>.json; DIR instead of
generated/).
Results: bench/CSTEP_RESULTS.md, "Worst case on the Cortex-M4F"."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GEN = ROOT / "generated"
HERE = Path(__file__).resolve().parent
M4 = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
CFLAGS = ["-std=c99", "-O2"]
H = 1e-3
#: the scenes searched (a scene without a generated float step is left out)
SCENES = ("paper", "embedded", "leg3", "arm4")
#: targets for the paper scene's float step
GOALS = {"instructions": 8000, "host_us": 2.0, "stack": 1024, "code": 16 * 1024}
#: the documented bound per scene, instructions <= base + events x per_event, events = impacts + separations in info
#: (measured by the full search on the step of 2026-12-20 07:55 UTC: paper 3135 + 12857, embedded 3227 + 13135,
#: rounded up; per_event is large because a call can spend most of its evaluations on one impact and grazes that
#: take no impulse: 15,992 instructions with one)
BOUNDS = {"paper": (3200, 13500), "embedded": (3300, 14000)}
#: the documented instructions per model evaluation (info.evaluations), the call's fixed work included (measured:
#: paper 536, embedded 550; rounded up). With the header's MAX_EVALUATIONS (118) it bounds every call:
#: 118 x 560 = 66,080 instructions on paper_f32
PER_EVALUATION = {"paper": 560, "embedded": 580}
SEED = 20261220


@dataclass
class Build:
    scene: str
    prefix: str          # e.g. paper_f32
    macro: str           # e.g. PAPER_F32
    header: str
    source: Path
    nx: int
    nu: int
    nparams: int
    max_events: int
    theta_max: float
    x0: list[float]
    max_evaluations: int | None   # <P>_STEP_MAX_EVALUATIONS, when the header states it (info.evaluations then)
    chi_slots: list[int]          # the params fields that are a stopper's restitution (chi, <stopper>_chi)


def tools() -> dict[str, str | None]:
    return {name: shutil.which(name) for name in ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-arm")} | {
        "cc": shutil.which("cc") or shutil.which("gcc")}


def find_builds(scenes=SCENES) -> list[Build]:
    out = []
    for scene in scenes:
        manifest = GEN / scene / "manifest.json"
        if not manifest.exists():
            continue
        m = json.loads(manifest.read_text())
        b = ((m.get("step") or {}).get("builds") or {}).get("float")
        if not b or not (GEN / scene / b["source"]).exists():
            continue
        prefix = b["prefix"].removesuffix("_step")
        header = (GEN / scene / b["header"]).read_text()

        def macro(name, header=header, prefix=prefix):
            found = re.search(rf"#define {prefix.upper()}_STEP_{name}\s+\(?([-0-9.eE+]+)f?", header)
            return float(found[1]) if found else None

        out.append(Build(scene, prefix, prefix.upper(), b["header"], GEN / scene / b["source"], int(m["step"]["nx"]),
                         len(m["step"].get("inputs") or []), len(m["step"].get("params") or []),
                         int(m["step"]["max_events"]), macro("THETA_MAX") or 256.0,
                         [float(v) for v in m["initial_state"]],
                         int(macro("MAX_EVALUATIONS")) if macro("MAX_EVALUATIONS") and re.search(
                             r"\bint evaluations;", header) else None,
                         [i for i, n in enumerate(m["step"].get("params") or ["chi"])
                          if n == "chi" or n.endswith("_chi")]
                         or [0]))
    return out


def _defs(b: Build) -> list[str]:
    return [f"-I{GEN / b.scene}", f"-DSTEP_H=\"{b.header}\"", f"-DPREFIX={b.prefix}", f"-DPREFIX_MACRO={b.macro}",
            *(["-DHAVE_EVALUATIONS"] if b.max_evaluations else []),
            "-DCHI_SLOTS={" + ",".join(map(str, b.chi_slots)) + "}"]


def _run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    done = subprocess.run(cmd, capture_output=True, **kw)
    if done.returncode != 0:
        err = done.stderr if isinstance(done.stderr, str) else done.stderr.decode(errors="replace")
        raise RuntimeError(f"{' '.join(map(str, cmd))} failed ({done.returncode}):\n{err[-3000:]}")
    return done


# ---------------------------------------------------------------- the grid
def grid(b: Build, quick: bool) -> tuple[list[float], list[list[float]], list[float]]:
    """chi values, starts and angle magnitudes [rad] of the search."""
    import random

    chis = [0.0, 0.3, 0.6, 0.9] if quick else [round(0.05 * i, 2) for i in range(21)]
    rnd = random.Random(SEED)
    nq = b.nx // 2
    starts = [list(b.x0)]
    for _ in range(2 if quick else 7):
        turn = rnd.uniform(-1.6, 1.6)
        rates = [rnd.uniform(-6.0, 6.0)] * nq if rnd.random() < 0.5 else [rnd.uniform(-6.0, 6.0) for _ in range(nq)]
        starts.append([v + turn for v in b.x0[:nq]] + rates)
    two_pi = 2 * math.pi
    top = math.floor((b.theta_max - 2 * math.pi) / two_pi)   # the largest 2 pi k keeping every angle within range
    ks = [0, top] if quick else sorted({0, 4, top // 2, top})
    return chis, starts, [two_pi * k for k in ks]


def host_exe(b: Build, tmp: Path) -> Path:
    exe = tmp / f"host_{b.prefix}"
    _run([tools()["cc"], *CFLAGS, *_defs(b), "-DSCALAR=float", str(HERE / "worst_case_host.c"), str(b.source), "-lm",
          "-o", str(exe)])
    return exe


def search(b: Build, exe: Path, quick: bool) -> tuple[list[dict], dict]:
    """The candidate states: dicts chi, x, host_events, run (the grid point)."""
    chis, starts, mags = grid(b, quick)
    calls, keep = (400, 6) if quick else (1000, 3)
    nq = b.nx // 2
    runs, lines = [], []
    for chi in chis:
        for si, s in enumerate(starts):
            for mag in mags:
                x = [v + mag for v in s[:nq]] + s[nq:]
                runs.append({"chi": chi, "start": si, "magnitude": mag})
                lines.append(" ".join(repr(v) for v in [chi, *x]))
    done = _run([str(exe), "search", repr(H), str(calls), str(keep)], input="\n".join(lines) + "\n", text=True)
    states, ran, refused = [], 0, 0
    for line in done.stdout.splitlines():
        w = line.split()
        if w[0] == "call":
            r = runs[int(w[1])]
            states.append({**r, "k": int(w[2]), "host_rc": int(w[3]), "host_events": int(w[4]),
                           "x": [float.fromhex(v) for v in w[5:]]})
        elif w[0] == "run":
            ran += int(w[2])
            refused += int(w[2]) < calls
    return states, {"runs": len(runs), "host_calls": ran, "host_planned": calls * len(runs), "runs_refused": refused,
                    "chis": len(chis), "starts": len(starts),
                    "magnitudes": [round(m, 3) for m in mags]}


# ---------------------------------------------------------------- the M4F under qemu
def m4_exe(b: Build, tmp: Path) -> Path:
    exe = tmp / f"m4_{b.prefix}.elf"
    _run([tools()["arm-none-eabi-gcc"], *M4, *CFLAGS, *_defs(b), "-nostartfiles", "-static",
          str(HERE / "worst_case_m4.c"), str(b.source), "-lm", "-o", str(exe)])
    return exe


def _records(b: Build, states: list[dict]) -> bytes:
    out = [struct.pack("<i", len(states))]
    for s in states:
        out.append(struct.pack(f"<{b.nx + b.nu + 2}f", *s["x"], *([0.0] * b.nu), H, s["chi"]))
    return b"".join(out)


def _marker(exe: Path, name: str) -> bytes:
    done = _run([tools()["arm-none-eabi-gcc"].replace("gcc", "nm"), str(exe)], text=True)
    addr = next(int(w[0], 16) for w in (ln.split() for ln in done.stdout.splitlines()) if w[-1] == name)
    return b"/%08x/" % (addr & ~1)


def _count_singlestep(stream, begin: bytes, end: bytes) -> list[int]:
    """Lines strictly between each begin-marker line and the next end-marker line."""
    pat = re.compile(re.escape(begin) + b"|" + re.escape(end))
    counts, inside, n, carry = [], False, 0, b""
    while True:
        chunk = stream.read(1 << 22)
        if not chunk:
            break
        buf = carry + chunk
        cut = buf.rfind(b"\n") + 1
        buf, carry = buf[:cut], buf[cut:]
        pos = 0
        for m in pat.finditer(buf):
            start = buf.rfind(b"\n", 0, m.start()) + 1
            if m.group() == begin:
                inside, n, pos = True, 0, buf.index(b"\n", m.end()) + 1
            elif inside:
                counts.append(n + buf.count(b"\n", pos, start))
                inside = False
        if inside:
            n += buf.count(b"\n", pos)
    return counts


def _count_blocks(stream, begin: bytes, end: bytes) -> list[int]:
    """Sum of the executed blocks' lengths between each begin-marker block and the next end-marker block."""
    size: dict[bytes, int] = {}
    counts, inside, n = [], False, 0
    listing, first = False, None
    insn = re.compile(rb"^0x([0-9a-f]{8}):")
    for line in stream:
        if line.startswith(b"Trace"):
            listing = False
            pc = line[line.index(b"/") + 1: line.index(b"/") + 9]
            tag = b"/" + pc + b"/"
            if tag == begin:
                inside, n = True, 0
            elif tag == end:
                if inside:
                    counts.append(n)
                inside = False
            elif inside:
                n += size[pc]
        elif line.startswith(b"IN:"):
            listing, first = True, None
        elif listing:
            m = insn.match(line)
            if m:
                if first is None:
                    first = m[1]
                    size[first] = 0
                size[first] += 1
    return counts


def qemu_measure(b: Build, exe: Path, states: list[dict], tmp: Path) -> list[dict]:
    """rc, events, stack and instructions by both methods for each state on the M4F."""
    data = _records(b, states)
    begin, end = _marker(exe, "wc_begin"), _marker(exe, "wc_end")
    results = {}
    for method, opts, counter in (("singlestep", ["-singlestep", "-d", "exec,nochain"], _count_singlestep),
                                  ("blocks", ["-d", "in_asm,exec,nochain"], _count_blocks)):
        fifo = tmp / f"log_{method}"
        if fifo.exists():
            fifo.unlink()
        os.mkfifo(fifo)
        got: dict = {}

        def read(fifo=fifo, counter=counter, got=got):
            with open(fifo, "rb") as f:
                got["counts"] = counter(f, begin, end)

        reader = threading.Thread(target=read)
        reader.start()
        done = subprocess.run(["qemu-arm", "-cpu", "max", *opts, "-D", str(fifo), str(exe)], input=data,
                              capture_output=True)
        reader.join()
        if done.returncode != 0:
            raise RuntimeError(f"qemu-arm {method} failed ({done.returncode}): {done.stderr[-2000:]!r}")
        results[method] = (got["counts"], struct.unpack(f"<{5 * len(states)}i", done.stdout))
    out = []
    (c1, r1), (c2, _) = results["singlestep"], results["blocks"]
    if len(c1) != len(states) or len(c2) != len(states):
        raise RuntimeError(f"counted {len(c1)} / {len(c2)} calls of {len(states)}")
    for i, s in enumerate(states):
        rc, imp, sep, stack, evals = r1[5 * i: 5 * i + 5]
        out.append({**s, "rc": rc, "events": imp + sep, "impacts": imp, "stack": stack, "evaluations": evals,
                    "instructions": c1[i], "instructions_blocks": c2[i]})
    return out


def fit(calls: list[dict]) -> tuple[int, int]:
    """The bound instructions <= base + events x per_event over every call: base the most expensive call without
    events, per_event the largest (instructions - base) / events of the others (rounded up)."""
    base = max((c["instructions"] for c in calls if c["events"] == 0), default=0)
    per = max((math.ceil((c["instructions"] - base) / c["events"]) for c in calls if c["events"] > 0), default=0)
    return base, per


def fit_evaluations(calls: list[dict]) -> int | None:
    """The bound instructions <= per_evaluation x evaluations (info.evaluations, the step's own count of model
    evaluations, which it bounds by MAX_EVALUATIONS): the largest instructions / evaluations (rounded up)."""
    ratios = [math.ceil(c["instructions"] / c["evaluations"]) for c in calls if c["evaluations"] > 0]
    return max(ratios) if ratios else None


def by_events(calls: list[dict]) -> dict[int, int]:
    """The most expensive call for each number of events."""
    top: dict[int, int] = {}
    for c in calls:
        top[c["events"]] = max(top.get(c["events"], 0), c["instructions"])
    return dict(sorted(top.items()))


# ---------------------------------------------------------------- host time, stack and code
def host_time(b: Build, exe: Path, worst: list[dict], repeats: int) -> list[tuple[float, float]]:
    lines = [" ".join(repr(v) for v in [w["chi"], H, *w["x"]]) for w in worst]
    done = _run([str(exe), "time", str(repeats)], input="\n".join(lines) + "\n", text=True)
    return [(float(w[1]) / 1e3, float(w[2]) / 1e3) for w in (ln.split() for ln in done.stdout.splitlines())]


def static_stack_and_code(b: Build, tmp: Path) -> dict:
    obj = tmp / f"{b.prefix}_step_m4.o"
    _run([tools()["arm-none-eabi-gcc"], *M4, *CFLAGS, *_defs(b), "-ffunction-sections", "-fdata-sections",
          "-fstack-usage", "-fcallgraph-info=su", "-c", str(b.source), "-o", str(obj)], cwd=tmp)
    size = _run([tools()["arm-none-eabi-size"], str(obj)], text=True).stdout.splitlines()[1].split()
    text, data, bss = (int(v) for v in size[:3])
    ci = (tmp / f"{b.prefix}_step_m4.ci").read_text()
    node = r'node: \{ title: "([^"]+)" label: "[^"]*\\n[^"]*\\n(\d+) bytes'
    frames = {m[1]: int(m[2]) for m in re.finditer(node, ci)}
    edges: dict[str, list[str]] = {}
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci):
        edges.setdefault(m[1], []).append(m[2])

    def deepest(fn: str, seen=()) -> int:
        if fn in seen:
            return 0
        return frames.get(fn, 0) + max((deepest(t, (*seen, fn)) for t in edges.get(fn, ())), default=0)

    return {"text": text, "data": data, "bss": bss, "static_stack": deepest(f"{b.prefix}_step"),
            "frame": frames.get(f"{b.prefix}_step", 0)}


# ---------------------------------------------------------------- the whole bench
def measure(b: Build, quick: bool, tmp: Path) -> dict:
    host = host_exe(b, tmp)
    states, info = search(b, host, quick)
    calls = qemu_measure(b, m4_exe(b, tmp), states, tmp)
    worst = max(calls, key=lambda c: c["instructions"])
    base, per = fit(calls)
    by_eval = fit_evaluations(calls) if b.max_evaluations else None
    documented = BOUNDS.get(b.scene)
    top = sorted(calls, key=lambda c: -c["instructions"])[:3 if quick else 8]
    times = host_time(b, host, top, 21 if quick else 101)
    slowest = max(range(len(top)), key=lambda i: times[i][0])
    free = [c for c in calls if c["events"] == 0 and c["rc"] >= 0]
    return {"build": b, "info": info, "calls": calls, "worst": worst, "fit": (base, per), "documented": documented,
            "fit_evaluations": by_eval,
            "agree": max(abs(c["instructions"] - c["instructions_blocks"]) for c in calls),
            "bound_ok": all(c["instructions"] <= base + c["events"] * per for c in calls),
            "documented_ok": documented is None or all(
                c["instructions"] <= documented[0] + c["events"] * documented[1] for c in calls),
            "host_us": times[slowest][0], "host_base_us": times[slowest][1], "host_state": top[slowest],
            "stack": max(c["stack"] for c in calls), "free_max": max((c["instructions"] for c in free), default=0),
            **static_stack_and_code(b, tmp)}


def rows_of(r: dict) -> list[dict]:
    b, w = r["build"], r["worst"]
    base, per = r["fit"]
    target = b.scene == "paper"
    cap_bound = base + b.max_events * per
    mags = r["info"]["magnitudes"]

    def row(measure, value, goal=None, met=None):
        return {"measure": f"{b.prefix}: {measure}", "value": value, "goal": goal if target else None,
                "met": met if target else None}

    out = [
        row("calls measured on the M4F (qemu)", f"{len(r['calls'])} ({r['info']['chis']} chi x {r['info']['starts']} "
            f"starts x {len(mags)} magnitudes up to {mags[-1]:.0f} rad; {r['info']['host_calls']} host calls of "
            f"{r['info']['host_planned']} planned, runs ending at a refusal: {r['info']['runs_refused']})"),
        row("return codes of the measured calls", ", ".join(f"{k}: {v}" for k, v in sorted(
            {rc: sum(c["rc"] == rc for c in r["calls"]) for rc in {c["rc"] for c in r["calls"]}}.items()))),
        row("worst 1 ms call [instructions]", f"{w['instructions']} ({w['events']} events, rc {w['rc']}, chi "
            f"{w['chi']}, |theta| ~ {w['magnitude']:.0f})", f"<= {GOALS['instructions']}",
            w["instructions"] <= GOALS["instructions"]),
        row("instructions, second count (blocks) max |difference|", r["agree"], "0", r["agree"] == 0),
        row("worst event-free call [instructions]", r["free_max"]),
        row("most expensive call by events [instructions]", ", ".join(f"{e}: {m}" for e, m in
                                                                      by_events(r["calls"]).items())),
        row("fitted bound base + events x per_event", f"{base} + events x {per} (at max_events {b.max_events}: "
            f"{cap_bound}); holds on every call: {r['bound_ok']}", f"<= {GOALS['instructions']} at the cap",
            cap_bound <= GOALS["instructions"]),
    ]
    if r["fit_evaluations"]:
        per_eval = r["fit_evaluations"]
        most = max(c["evaluations"] for c in r["calls"])
        at_cap = per_eval * b.max_evaluations
        out.append(row("fitted bound evaluations x per_evaluation (info.evaluations)", f"evaluations x {per_eval} "
                       f"(most evaluations seen {most}; at MAX_EVALUATIONS {b.max_evaluations}: {at_cap})",
                       f"<= {GOALS['instructions']} at MAX_EVALUATIONS", at_cap <= GOALS["instructions"]))
    if r["documented"]:
        db, dp = r["documented"]
        out.append(row("documented bound (bench.worst_case.BOUNDS)", f"{db} + events x {dp}: holds "
                       f"{r['documented_ok']}", "holds", r["documented_ok"]))
    out += [
        row("host time of the slowest of the worst calls [us]", f"{r['host_us']:.3f} (baseline, a refused call: "
            f"{r['host_base_us']:.3f})", f"<= {GOALS['host_us']}", r["host_us"] <= GOALS["host_us"]),
        row("stack, painted, max over every call [B]", r["stack"], f"<= {GOALS['stack']}",
            r["stack"] <= GOALS["stack"]),
        row("stack, -fstack-usage call tree (without libm) [B]", r["static_stack"], f"<= {GOALS['stack']}",
            r["static_stack"] <= GOALS["stack"]),
        row("code of the step object (text + data) [B]", r["text"] + r["data"], f"<= {GOALS['code']}",
            r["text"] + r["data"] <= GOALS["code"]),
    ]
    return out


def run(quick: bool = False, scenes=SCENES, dump: Path | None = None) -> list[dict]:
    t = tools()
    missing = [k for k, v in t.items() if v is None]
    if missing:
        return [{"measure": "worst case on the Cortex-M4F", "value": f"not run: {', '.join(missing)} not installed "
                 "(apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-user)", "goal": None, "met": None}]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for b in find_builds(scenes):
            r = measure(b, quick, Path(tmp))
            rows += rows_of(r)
            if dump is not None:   # every measured call, for the record
                keys = ("chi", "start", "magnitude", "k", "x", "rc", "events", "impacts", "stack", "evaluations",
                        "instructions", "instructions_blocks")
                Path(dump).with_suffix(f".{b.prefix}.json").write_text(json.dumps(
                    [{k: c[k] for k in keys} for c in r["calls"]]))
    return rows


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    dump = Path(argv[argv.index("--dump") + 1]) if "--dump" in argv else None
    scenes = tuple(argv[argv.index("--scenes") + 1].split(",")) if "--scenes" in argv else SCENES
    if "--gen" in argv:   # another generated/ folder (e.g. a scene generated with --out)
        global GEN
        GEN = Path(argv[argv.index("--gen") + 1])
    rows = run(quick, scenes, dump=dump)
    width = max(len(r["measure"]) for r in rows)
    for r in rows:
        met = "" if r["met"] is None else ("met" if r["met"] else "NOT MET")
        goal = "" if r["goal"] is None else f"  goal {r['goal']}"
        print(f"{r['measure']:<{width}}  {r['value']}{goal}  {met}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
