"""The documented cost bound of the float step on a Cortex-M4F (bench/worst_case.py, bench/CSTEP_RESULTS.md):
a reduced search (4 chi x 3 starts x 2 angle magnitudes, 400 calls each on the host, the kept calls under qemu-arm)
where every call's instructions must stay within base + events x per_event with the constants of
bench.worst_case.BOUNDS (events: impacts + separations in info) and within PER_EVALUATION x info.evaluations (the
step's own count of model evaluations, at most its header's MAX_EVALUATIONS); the two instruction counts (one line
per instruction under -singlestep; executed blocks times their lengths) must agree exactly -- they count the same
executed instructions, so any difference is a counting error. Skipped without arm-none-eabi-gcc or qemu-arm (CI
installs gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-user)."""

from __future__ import annotations

import shutil

import pytest

from selfimpact.bench import worst_case as wc

pytestmark = pytest.mark.slow


def _need_tools() -> None:
    missing = [t for t in ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-arm") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"{', '.join(missing)} not installed (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi "
                    "qemu-user)")


@pytest.mark.parametrize("scene", sorted(wc.BOUNDS))
def test_documented_bound_holds(tmp_path, scene):
    _need_tools()
    builds = wc.find_builds((scene,))
    if not builds:
        pytest.skip(f"generated/{scene} has no float step")
    r = wc.measure(builds[0], True, tmp_path)
    base, per = wc.BOUNDS[scene]
    calls = r["calls"]
    assert len(calls) > 50, "the reduced search kept too few calls to judge"
    # the search must reach the expensive calls (chatter at chi = 0.3 has several events in one call), or the bound
    # was not tested where it matters
    assert max(c["events"] for c in calls) >= 4, max(c["events"] for c in calls)
    assert r["agree"] == 0, [(c["instructions"], c["instructions_blocks"]) for c in calls
                             if c["instructions"] != c["instructions_blocks"]][:5]
    over = [c for c in calls if c["instructions"] > base + c["events"] * per]
    assert not over, "calls above the documented bound {} + events x {}: {}".format(
        base, per, [(c["instructions"], c["events"], c["rc"], c["chi"], [v.hex() for v in c["x"]]) for c in over[:5]])
    # the step's own bound: at most MAX_EVALUATIONS model evaluations, each within PER_EVALUATION instructions (the
    # call's fixed work included), so MAX_EVALUATIONS x PER_EVALUATION bounds every call
    b = builds[0]
    if b.max_evaluations and scene in wc.PER_EVALUATION:
        per_eval = wc.PER_EVALUATION[scene]
        assert all(0 < c["evaluations"] <= b.max_evaluations for c in calls if c["rc"] >= 0), \
            max(c["evaluations"] for c in calls)
        over = [c for c in calls if c["rc"] >= 0 and c["instructions"] > per_eval * c["evaluations"]]
        assert not over, [(c["instructions"], c["evaluations"], [v.hex() for v in c["x"]]) for c in over[:5]]
    # painted stack: the step's measured frame within the static call tree's (libm's sinf/cosf are reduced-angle
    # leaf calls: a few words), and within the 1 kB target
    assert 0 < r["stack"] <= 1024, r["stack"]
