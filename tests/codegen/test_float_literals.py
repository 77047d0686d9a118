"""The float build's literals: printers.float32_text is numpy's str of a float32, without numpy."""

import math
import random
import struct

import numpy as np
import pytest

from selfimpact.derive.printers import float32_text

EDGES = [0.0, -0.0, 1.0, -1.0, 0.1, 1 / 6, math.pi, 0.5, 100.0, 1269.855, 1e-4, 9.99999e-5, 1.5e-4, 999999.9,
         1e6, 1234567.0, 1e7, 16777216.0, 16777217.0, 1e10, 1e12, 1e16, 3.4028235e38, 1.17549435e-38, 1e-45,
         2.0**-23, 2.0**-52, float("inf"), float("-inf"), float("nan")]


@pytest.mark.parametrize("value", EDGES)
def test_edges(value):
    assert float32_text(value) == str(np.float32(value))


def test_random_bit_patterns_and_magnitudes():
    rng = random.Random(16)
    values = [struct.unpack("f", struct.pack("I", rng.getrandbits(32)))[0] for _ in range(20000)]
    values += [rng.choice((1, -1)) * 10 ** rng.uniform(-46, 38.5) for _ in range(20000)]
    bad = [(v, float32_text(v), str(np.float32(v))) for v in values if float32_text(v) != str(np.float32(v))]
    assert not bad, bad[:5]
