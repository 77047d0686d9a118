"""`selfimpact bench --worst-case`: the float C step's worst case on the Cortex-M4F, printed and written to
WORST_CASE.md (slow: about 20 s per scene under qemu-arm)."""

import re
import shutil

import pytest

from selfimpact.cli import main


@pytest.mark.slow
def test_bench_worst_case_prints_and_writes_every_measure_with_its_goal(tmp_path, capsys):
    for tool in ("arm-none-eabi-gcc", "qemu-arm", "cc"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} is not installed")
    pytest.importorskip("scipy")
    assert main(["bench", "--worst-case", "--quick", "--out", str(tmp_path / "report")]) == 0
    out = capsys.readouterr().out
    text = (tmp_path / "report" / "WORST_CASE.md").read_text()
    for measure in ("paper_f32: worst 1 ms call [instructions]", "paper_f32: stack, painted",
                    "paper_f32: code of the step object"):
        assert measure in out and measure in text
    assert re.search(r"paper_f32: instructions, second count \(blocks\) max \|difference\|\s+0\s", text)
    # the two instruction counts agree on every call, and the documented bound holds on every measured call
    assert re.search(r"paper_f32: documented bound \(bench.worst_case.BOUNDS\)\s+.*holds True  goal holds  met", text)


def test_an_unwritable_report_folder_is_refused_before_the_search(capsys):
    pytest.importorskip("scipy")
    assert main(["bench", "--worst-case", "--quick", "--out", "/proc/selfimpact-bench"]) == 2
    err = capsys.readouterr().err
    assert "--out '/proc/selfimpact-bench': cannot be written" in err and err.count("\n") == 1
