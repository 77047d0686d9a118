"""The scenes' CasADi Functions are built once per generated module and then loaded from the private cache of
serialized Functions: the same Functions (bit for bit), a rebuild for a changed module or a broken entry."""

from __future__ import annotations

import importlib.util
import os
import stat

import numpy as np
import pytest

from selfimpact.runtime import model as model_mod
from selfimpact.runtime.model import GENERATED, Model


def _module(scene: str):
    where = next((GENERATED / scene).glob("*_casadi.py"))
    spec = importlib.util.spec_from_file_location(f"test_speed_{scene}", where)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module, where


class _Counting:
    """The generated module with its ``build`` counted."""

    def __init__(self, module):
        self.module, self.calls = module, 0

    def build(self):
        self.calls += 1
        return self.module.build()


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "functions"
    monkeypatch.setattr(model_mod, "FUNCTION_CACHE", folder)
    return folder


@pytest.mark.parametrize("scene", ["paper", "leg3"])
def test_the_cached_functions_are_the_built_ones_bit_for_bit(cache, scene):
    module, where = _module(scene)
    counting = _Counting(module)
    first = model_mod._built(counting, where)
    again = model_mod._built(counting, where)
    assert counting.calls == 1                          # the second load came from the cache
    assert [p.suffix for p in cache.iterdir()] == [".casadi"]
    assert stat.S_IMODE(os.stat(cache).st_mode) == 0o700
    assert list(again) == list(first)
    rng = np.random.default_rng(3)
    for name, f in first.items():
        g = again[name]
        assert g.name_in() == f.name_in() and g.name_out() == f.name_out()
        args = [rng.uniform(-1.0, 1.0, f.sparsity_in(i).shape) for i in range(f.n_in())]
        for a, b in zip(f.call(args), g.call(args)):
            # the same SX algorithm: equal to the last bit (NaN where the built one is NaN)
            assert np.array_equal(np.array(a), np.array(b), equal_nan=True), name


def test_a_changed_module_or_a_broken_entry_is_rebuilt(cache, tmp_path):
    module, where = _module("paper")
    counting = _Counting(module)
    model_mod._built(counting, where)
    entry = next(cache.iterdir())
    entry.write_text("not a serialized function")
    funcs = model_mod._built(counting, where)
    assert counting.calls == 2 and "ode" in funcs
    assert model_mod._built(counting, where) and counting.calls == 2      # the broken entry was replaced
    edited = tmp_path / where.name
    edited.write_bytes(where.read_bytes() + b"\n# edited\n")
    model_mod._built(counting, edited)
    assert counting.calls == 3 and len(list(cache.iterdir())) == 2


def test_no_usable_cache_folder_means_building_every_time(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setattr(model_mod, "FUNCTION_CACHE", blocker / "functions")   # cannot be created
    module, where = _module("paper")
    counting = _Counting(module)
    model_mod._built(counting, where)
    model_mod._built(counting, where)
    assert counting.calls == 2


def test_a_model_from_the_cache_simulates_as_one_built(cache):
    from selfimpact.runtime import simulate

    built = simulate(Model.load("paper"), {"chi": 0.8}, t_end=0.3, impacts=False)   # builds and fills the cache
    cached = simulate(Model.load("paper"), {"chi": 0.8}, t_end=0.3, impacts=False)  # loads from it
    assert np.array_equal(built.x, cached.x) and np.array_equal(built.t, cached.t)
