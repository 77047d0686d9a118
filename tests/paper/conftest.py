"""One ``reproduce --quick`` shared by the reproduction's tests (its runs take ~15 s on 2 workers)."""

import csv

import pytest

from selfimpact.analysis import output
from selfimpact.paper import reproduce as rp

from .figure_checks import inspecting


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory):
    """One ``reproduce --quick``: {"outcomes" (its runs, kept for judging and drawing them again), "out" (the
    folder), "text" (REPORT.md), "rows" (claims.csv), "figures" (each figure inspected as its PNG was written,
    by name: figure_checks.inspect)}."""
    out = tmp_path_factory.mktemp("report")
    kept, seen = {}, {}
    real = rp.run_all

    def run_all(*args, **kwargs):
        kept.update(real(*args, **kwargs))
        return kept

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rp, "run_all", run_all)
        mp.setattr(output, "write", inspecting(output, seen))
        path = rp.reproduce(out, quick=True, workers=2)
    with open(out / "claims.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {"outcomes": kept, "out": out, "text": path.read_text(), "rows": rows, "figures": seen}


@pytest.fixture(scope="session")
def quick_reproduction(quick_run):
    """``(outcomes, (out, REPORT.md text, claims rows))`` of the shared ``reproduce --quick``."""
    return quick_run["outcomes"], (quick_run["out"], quick_run["text"], quick_run["rows"])
