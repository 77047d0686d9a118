"""The Sphinx docs build with warnings as errors (skipped when the docs extra is not installed)."""

import subprocess
import sys
from pathlib import Path

import pytest

# slow: about 45 s; CI builds the docs with -W itself (.ci/run)
pytestmark = pytest.mark.slow

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(DOCS),
                           str(tmp_path / "html")], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stderr.strip() == ""        # not a single warning
    api = (tmp_path / "html" / "api.html").read_text()
    for name in ("selfimpact.runtime.simulate", "SolverOptions", "max_num_steps", "energy_lost", "Verdict",
                 "summarise_run", "swing", "binding", "write_mat"):
        assert name in api, name
    sidecar = (tmp_path / "html" / "sidecar.html").read_text()
    assert "adhesion cut" in sidecar and "nominal_impact_duration_s" in sidecar
