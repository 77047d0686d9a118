"""Shared runs for the runtime tests (each computed once per session; all cheap, < 1 s each). The
``paper`` model fixture is tests/conftest.py's."""

import pytest

from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.simulate import simulate


@pytest.fixture(scope="session")
def run_08(paper):
    """The paper's scene, chi = 0.8, 2 s, CVODES at the runtime defaults."""
    return simulate(paper, {"chi": 0.8}, t_end=2.0)


@pytest.fixture(scope="session")
def run_08_idas(paper):
    return simulate(paper, {"chi": 0.8}, t_end=2.0, options=SolverOptions(solver="idas"))


@pytest.fixture(scope="session")
def rigid_08(paper):
    return simulate(paper, {"chi": 0.8}, t_end=2.0, mode="rigid")
