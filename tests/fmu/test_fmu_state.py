"""An FMU state handed back by a master (fmi2SetFMUstate, after fmi2DeSerializeFMUstate) is checked before the
instance takes it: a state of another build, bytes that are no state, a state the step refuses (a NaN or an angle
out of its range) and parameters out of range are fmi2Error, logged by name, and leave the instance as it was.
The parameters' range messages come once per parameter and name the numbers they compare.

FMPy runs in a child process: a crash in the FMU or in FMPy's logger fails the test instead of the test run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("fmpy")

from selfimpact.derive import fmu, scene  # noqa: E402

CHILD = r'''
import json, math, struct, sys, tempfile, zipfile
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

path = sys.argv[1]
md = read_model_description(path)
where = tempfile.mkdtemp()
zipfile.ZipFile(path).extractall(where)
vr = {v.name: v.valueReference for v in md.modelVariables}
out = {}


def slave():
    s = FMU2Slave(guid=md.guid, unzipDirectory=where, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="a")
    s.instantiate(loggingOn=True)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    return s


s = slave()
s.exitInitializationMode()
t = 0.0
for _ in range(50):
    s.doStep(t, 0.01)
    t += 0.01
saved = s.getFMUstate()
blob = bytes(s.serializeFMUstate(saved))
s.doStep(t, 0.3)
out["reference"] = s.getReal([vr["theta1"], vr["omega2"], vr["energy"]]) + s.getInteger([vr["impacts"]])
s.setFMUstate(saved)
out["size"] = len(blob)


def attempt(name, data):
    state = s.deSerializeFMUstate(data)
    try:
        s.setFMUstate(state)
        out[name] = "accepted"
    except Exception:
        out[name] = "refused"
    s.freeFMUstate(state)
    print("CASE " + name, flush=True)


def with_double(offset, value):
    b = bytearray(blob)
    b[offset:offset + 8] = struct.pack("<d", value)
    return bytes(b)


attempt("good", blob)
attempt("mark", bytes([blob[0] ^ 1]) + blob[1:])
attempt("zeros", bytes(len(blob)))
attempt("nan_theta1", with_double(8, math.nan))      # x[0] follows the 4-byte mark, aligned to 8
attempt("big_omega2", with_double(8 + 3 * 8, 1e9))
attempt("mode", blob[:-4] + struct.pack("<i", 77))     # the mode is the struct's last field
# after every refusal the instance is where the good state put it: the same 0.3 s again, bit for bit
s.doStep(t, 0.3)
out["after"] = s.getReal([vr["theta1"], vr["omega2"], vr["energy"]]) + s.getInteger([vr["impacts"]])
s.terminate()
s.freeInstance()

# parameters out of range at the end of initialization: one message each, with the numbers
s = slave()
s.setReal([vr["chi"]], [math.nan])
s.setReal([vr["h_max"]], [1.0])
try:
    s.exitInitializationMode()
    out["init"] = "accepted"
except Exception:
    out["init"] = "refused"
s.freeInstance()
print("RESULT " + json.dumps(out), flush=True)
'''


@pytest.fixture(scope="module")
def paper_fmu(tmp_path_factory) -> Path:
    return fmu.build(scene.load("paper"), tmp_path_factory.mktemp("fmu-state") / "paper.fmu")


@pytest.fixture(scope="module")
def child(paper_fmu, tmp_path_factory) -> tuple[dict, str]:
    script = tmp_path_factory.mktemp("child") / "child.py"
    script.write_text(CHILD)
    p = subprocess.run([sys.executable, str(script), str(paper_fmu)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    assert line, p.stdout[-2000:]
    return json.loads(line[-1][len("RESULT "):]), p.stdout


def test_a_state_is_checked_before_the_instance_takes_it(child):
    out, log = child
    # pinned: which states are taken
    assert {k: out[k] for k in ("good", "mark", "zeros", "nan_theta1", "big_omega2", "mode")} == {
        "good": "accepted", "mark": "refused", "zeros": "refused", "nan_theta1": "refused", "big_omega2": "refused",
        "mode": "refused"}
    assert out["after"] == out["reference"]
    assert log.count("not a state of this FMU build") == 2                       # mark, zeros
    assert log.count("the state is refused by the step (code -3") == 2           # NaN, 1e9 rad/s
    assert "its mode, time or counters are out of range" in log
    assert log.count("the instance is unchanged") == 2


def test_parameters_out_of_range_are_named_once_with_their_numbers(child):
    out, log = child
    assert out["init"] == "refused"
    assert log.count("chi = NaN") + log.count("chi = nan") == 1
    # h_max's limit is the step header's number, not the name of its macro
    assert "h_max = 1: allowed 0 < h_max <= 0.01 [s]" in log and "_H_MAX" not in log
