"""Helpers for the sweep tests: small specs on the paper's scene, written to a temporary folder."""

import textwrap

import pytest

pytest.importorskip("distributed", reason="the sweep tests need the sweep extra: pip install -e '.[test,sweep]'")
pytest.importorskip("pyarrow", reason="the sweep tests need the sweep extra: pip install -e '.[test,sweep]'")


@pytest.fixture
def write_spec(tmp_path):
    """write_spec(body, name="s") -> path of a TOML spec with ``body`` (dedented)."""

    def write(body: str, name: str = "s"):
        path = tmp_path / f"{name}.toml"
        path.write_text(textwrap.dedent(body))
        return path

    return write
