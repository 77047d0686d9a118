"""``selfimpact bench``: work-precision across integrators, tolerances, stiffness and steepness.

Run on demand (never in the default tests, apart from a smoke test of ``--quick``); results of the full
run are recorded in the issue note and in ``bench/RESULTS.md``.
"""

from __future__ import annotations

import time
from pathlib import Path


def run(out: str | Path, quick: bool = False, progress=None) -> Path:
    from . import goals, percall, report, workprecision

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    bench = workprecision.Bench(quick, progress)
    rows = bench.run()
    extra = {"per_call": percall.per_call(quick), "derive": percall.derive_cost(),
             "sticking": workprecision.sticking_cost(quick)}
    extra["goals"] = goals.measure(quick, extra["derive"])
    workprecision.write(rows, extra, out)
    figs = report.figures(rows, out)
    text = report.markdown(rows, extra, figs, quick, time.perf_counter() - start)
    tmp = out / ".REPORT.md.tmp"
    tmp.write_text(text)
    tmp.replace(out / "REPORT.md")
    return out / "REPORT.md"
