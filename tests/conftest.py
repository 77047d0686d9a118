"""Fixtures shared by every test package."""

import pytest

from selfimpact.runtime.model import Model


@pytest.fixture(scope="session")
def paper():
    """The paper's generated scene (c, k, r free)."""
    return Model.load("paper")
