"""examples/firmware: the 1 kHz loop on the host, the Cortex-M4F firmware (size, stack, no double soft-float in the
float step), the firmware booted on the MPS2 AN386 board under qemu-system-arm against the host build (slow),
and the qemu-arm instruction count (slow).

Host against board: both run the same 2000 ticks (20,000 plant steps and 2000 controller steps of the float
step), in IEEE single precision on both, so the basic arithmetic rounds alike; the C libraries do not: of 40,000
sinf/cosf values on [-4, 4], 3,892 differ by one ulp between glibc (host) and newlib (board), none by more.
Those one-ulp differences, from the first tick on, accumulate: after 2 s the states differed by 1.1e-6 rad and
2.5e-5 rad/s (37 and 106 ulps; 1.4e-6 and 2.6e-5 with the step of one stopper before it), so the states are
compared to 1e-5 rad and 2e-4 rad/s (rates are up to ~5 rad/s: 2e-4 is 4e-5 of them, ~170 ulps); the worst
prediction error (measured: the same bits) to 1e-7 rad (of 2.1e-4 rad), and the counts (ticks, impacts,
warnings) exactly.
"""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[2] / "examples" / "firmware"
TICKS = 2000
ANGLE_TOL, RATE_TOL, WORST_TOL = 1e-5, 2e-4, 1e-7     # rad, rad/s, rad (module docstring)
#: a make run's limit [s]; qemu's own limit is the Makefile's QEMU_TIMEOUT (120 s; the run took ~1 s)
TIMEOUT = 300


def _make(tmp_path: Path, target: str, *options: str, status: int = 0) -> str:
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    done = subprocess.run(["make", "-s", "-C", str(FIRMWARE), f"BUILD={tmp_path}", target, *options],
                          capture_output=True, text=True, timeout=TIMEOUT)
    assert (done.returncode == 0) == (status == 0), f"make {target}:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def _bits(text: str) -> float:
    return struct.unpack("<f", struct.pack("<I", int(text, 16)))[0]


def _report(out: str) -> dict:
    """The firmware's report: counts, the worst error and the two states (floats from their IEEE bits)."""
    head = re.search(r"^(\d+) ticks, (\d+) plant impacts, worst one-tick prediction error \S+ \((0x[0-9a-f]{8})\) "
                     r"rad$", out, re.M)
    assert head, out
    states = {name: [_bits(b) for b in re.findall(r"\((0x[0-9a-f]{8})\)", line)]
              for name, line in re.findall(r"^(plant|x_hat) (.*)$", out, re.M)}
    warnings = re.search(r"^warnings: (\d+) capped, (\d+) projected$", out, re.M)
    status = re.search(r"^(?:host|qemu): exit status (\d+)$", out, re.M)
    fault = re.search(r"^fault in the (\w+)'s step at tick (\d+): (-\d+)(.*)$", out, re.M)
    assert warnings and status and set(states) == {"plant", "x_hat"}, out
    return {"ticks": int(head[1]), "impacts": int(head[2]), "worst": _bits(head[3]), **states,
            "warnings": (int(warnings[1]), int(warnings[2])), "status": int(status[1]),
            "fault": fault.groups() if fault else None}


def _host(tmp_path: Path, *options: str, status: int = 0) -> dict:
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    return _report(_make(tmp_path, "host", *options, status=status))


def test_host_loop_predicts_within_a_milliradian(tmp_path):
    r = _host(tmp_path)
    assert r["status"] == 0 and r["fault"] is None and r["ticks"] == TICKS
    # the leg falls onto its knee stopper: impacts happen (measured 14 in 2 s), and the observer's one-tick
    # prediction stays within the firmware's 1 mrad (measured 2.1e-4 rad, at the impacts)
    assert r["impacts"] >= 1 and 0.0 < r["worst"] < 1e-3, r


def test_host_reports_a_step_fault_and_fails(tmp_path):
    """A NaN encoder angle at tick 50: the controller's step refuses the state (ERR_STATE = -3, x_next = x),
    the loop stops there, prints the code and its text, and the program exits with status 1."""
    r = _host(tmp_path, "DEFS=-DTICKS=100 -DBROKEN_ENCODER_AT=50", status=1)
    assert r["status"] == 1 and r["ticks"] == 50
    who, tick, code, text = r["fault"]
    assert (who, tick, code) == ("controller", "50", "-3") and "not finite" in text, r["fault"]


def test_cortex_m4f_build_size_stack_and_no_double_soft_float(tmp_path):
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("arm-none-eabi-gcc is not installed (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")
    out = _make(tmp_path, "m4")
    assert "no __aeabi_d* symbols" in out and "SysTick_Handler in the vector table" in out
    step_text = int(re.search(r"^\s*(\d+)\s+\d+\s+\d+\s+\d+\s+\w+\s+\S*step_m4\.o$", out, re.M).group(1))
    assert step_text <= 16 * 1024, out
    # stack: the deepest chain of frames from the step's entry through its call graph (GCC's -fcallgraph-info;
    # no recursion, every frame static) within 1 KiB, libm's frames aside (measured 792 B; the sum of every
    # frame in the object, a cruder bound, is 1068 B)
    frames = [int(m) for m in re.findall(r"embedded_f32_step\.c:\d+:\d+:\S+\t(\d+)\tstatic", out)]
    assert frames, out
    assert _deepest((tmp_path / "step_m4.ci").read_text(), "embedded_f32_step") <= 1024, out
    # the firmware boots from its vector table at 0: the initial stack pointer at the top of RAM, then the
    # reset vector (a Thumb address: odd)
    elf = (tmp_path / "firmware_m4.elf").read_bytes()
    sp, reset = _vectors(elf)
    assert sp == 0x20400000 and reset & 1 == 1, (hex(sp), hex(reset))


def _deepest(graph: str, entry: str) -> int:
    """The largest sum of stack frames [bytes] along a call chain from function ``entry``, in GCC's call graph
    (``-fcallgraph-info=su``, VCG text: nodes labelled with their frame, edges caller -> callee). A function of
    another object (libm's) counts 0; a cycle (recursion) fails."""
    frame, callees = {}, {}
    for title, label in re.findall(r'node: \{ title: "([^"]+)" label: "([^"]+)"', graph):
        size = re.search(r"\\n(\d+) bytes", label)
        frame[title] = int(size[1]) if size else 0
    for caller, callee in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', graph):
        callees.setdefault(caller, set()).add(callee)

    def deepest(node: str, path: tuple[str, ...]) -> int:
        assert node not in path, f"recursion: {' -> '.join(path + (node,))}"
        return frame.get(node, 0) + max((deepest(c, path + (node,)) for c in callees.get(node, ())), default=0)

    (root,) = [t for t in frame if t.rpartition(":")[2] == entry]
    return deepest(root, ())


def _vectors(elf: bytes) -> tuple[int, int]:
    """The first two words of the loadable segment at address 0 of a 32-bit little-endian ELF."""
    phoff, = struct.unpack_from("<I", elf, 0x1C)
    phentsize, phnum = struct.unpack_from("<HH", elf, 0x2A)
    for k in range(phnum):
        kind, offset, vaddr, paddr, filesz = struct.unpack_from("<IIIII", elf, phoff + k * phentsize)
        if kind == 1 and paddr == 0 and filesz >= 8:
            return struct.unpack_from("<II", elf, offset)
    raise AssertionError("no loadable segment at address 0")


def _qemu(tmp_path: Path, *options: str, status: int = 0) -> tuple[dict, str]:
    for tool in ("arm-none-eabi-gcc", "qemu-system-arm", "timeout"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed (apt-get install -y qemu-system-arm)")
    out = _make(tmp_path, "qemu", *options, status=status)
    assert "firmware: 1 kHz loop on SysTick" in out, out
    return _report(out), out


@pytest.mark.slow
def test_qemu_boots_and_matches_the_host(tmp_path):
    """The firmware boots on the emulated Cortex-M4F (vector table, .data and .bss, FPU on, SysTick at 1 kHz
    driving the loop), prints through semihosting and exits with its status; its numbers are the host's to the
    module docstring's tolerances."""
    host = _host(tmp_path / "host")
    board, out = _qemu(tmp_path / "board")
    assert board["status"] == 0 and board["fault"] is None, out
    # -icount: 1 ms of emulated time is 1e6 instructions, and a period takes ~5e4: no tick may come late
    assert re.search(r"^late ticks: 0$", out, re.M), out
    for key in ("ticks", "impacts", "warnings"):
        assert board[key] == host[key], (key, board[key], host[key])
    assert abs(board["worst"] - host["worst"]) <= WORST_TOL, (board["worst"], host["worst"])
    for name in ("plant", "x_hat"):
        for i, (b, h) in enumerate(zip(board[name], host[name])):
            assert abs(b - h) <= (ANGLE_TOL if i < 2 else RATE_TOL), (name, i, b, h)


@pytest.mark.slow
def test_qemu_reports_a_step_fault_and_exits_with_failure(tmp_path):
    board, out = _qemu(tmp_path, "DEFS=-DTICKS=100 -DBROKEN_ENCODER_AT=50", status=1)
    assert board["status"] == 1 and board["ticks"] == 50, out
    who, tick, code, text = board["fault"]
    assert (who, tick, code) == ("controller", "50", "-3") and "not finite" in text, out


@pytest.mark.slow
def test_qemu_instruction_count(tmp_path):
    for tool in ("arm-none-eabi-gcc", "qemu-arm"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed")
    out = _make(tmp_path, "count")
    counts = {(m[0], m[1]): (int(m[2]), int(m[3])) for m in
              re.findall(r"calls=(\d) free_flight=(\d) events=(\d+) instructions=(\d+)", out)}
    base = counts[("0", "0")][1]
    header = (FIRMWARE.parents[1] / "generated" / "embedded" / "embedded_f32_step.h").read_text()
    max_events = int(re.search(r"#define EMBEDDED_F32_STEP_MAX_EVENTS (\d+)", header)[1])
    # measured with the step for any set of stoppers (active-set LCPs, the input, range and energy checks): a
    # free-flight 1 ms step 3.6k instructions, the chatter step (6 events) 26.9k; the step of a single stopper
    # before it took 2.3k and 20.5k (8 events; bench/CSTEP_RESULTS.md). The cap bounds every call: 3.3k
    # instructions for the call and for each event it allows
    assert counts[("1", "1")][1] - base < 4000
    events, worst = counts[("1", "0")]
    assert 1 <= events <= max_events and worst - base < 3300 * (max_events + 1)
