"""Fixtures shared by every test folder."""

import pytest

from selfimpact.runtime.model import Model


@pytest.fixture(scope="session")
def paper():
    """The generated ``paper`` scene (loaded once per session)."""
    return Model.load("paper")
