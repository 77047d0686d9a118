"""A capped call accounts for every event it spent: impacts + separations + grazes = MAX_EVENTS on one stopper.

The state (found by the worst-case search, chi = 0.3, the links wound 19 turns) hits the knee twice and then meets
the gap again and again at no closing rate: a chatter whose bounces (~2e-7 rad) are below the gap's float
resolution there (7.6e-6 rad), closing at each pass's end; those crossings take no impulse, so they are no
impacts, but each costs model evaluations and counts towards the event cap. ``info.grazes`` counts them; before
it, 331 of 340 capped calls of the search reported fewer events than the cap. (The search's earlier states
stopped capping as the step changed: chi = 0 at 19 turns when a crossing had to rise above the gap's resolution
as well as contact_tolerance, chi = 0.3 at 39 turns when a touching stopper left closing within the impact's
rate slack was taken as at rest and locked.)"""

import shutil
import subprocess
from pathlib import Path

import pytest

GEN = Path(__file__).resolve().parents[2] / "generated"

DRIVER = r"""
#include <stdio.h>
#include STEP_H
int main(void) {
    PREFIX_(params) p;
    SCALAR x[4] = {X0}, y[4];
    PREFIX_(info) info;
    int rc;
    PREFIX_(params_default)(&p);
    p.chi = (SCALAR)0.3;
    rc = PREFIX(&p, x, (SCALAR)1e-3, y, &info);
    printf("%d %d %d %d %d %d\n", rc, info.impacts, info.separations, info.grazes, info.capped, MAX_EVENTS);
    return 0;
}
"""

STATE = "0x1.e2a162p+6, 0x1.e2a158p+6, 0x1.729774p+2, 0x1.764108p+2"


@pytest.mark.parametrize("prefix, scalar", [("paper_f32", "float"), ("paper", "double")])
def test_a_capped_call_counts_every_event_it_spent(tmp_path, prefix, scalar):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler (cc)")
    src = tmp_path / "graze.c"
    src.write_text(DRIVER)
    exe = tmp_path / "graze"
    suffix = "f" if scalar == "float" else ""
    x0 = ", ".join(v.strip() + suffix for v in STATE.split(","))
    cmd = ["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{GEN / 'paper'}",
           f"-DSTEP_H=\"{prefix}_step.h\"", f"-DPREFIX={prefix}_step", f"-DPREFIX_(n)={prefix}_step_##n",
           f"-DSCALAR={scalar}", f"-DX0={x0}", f"-DMAX_EVENTS={prefix.upper()}_STEP_MAX_EVENTS",
           str(src), str(GEN / "paper" / f"{prefix}_step.c"), "-lm", "-o", str(exe)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rc, impacts, separations, grazes, capped, max_events = map(int, subprocess.run(
        [str(exe)], capture_output=True, text=True, check=True).stdout.split())
    assert rc >= 0 and impacts >= 1
    if capped:   # the float build caps here (2 impacts, 6 grazes, measured); every event it spent is counted
        assert rc & 1 and impacts + separations + grazes == max_events
    else:
        assert impacts + separations + grazes < max_events
    if scalar == "float":
        assert capped and grazes > 0
