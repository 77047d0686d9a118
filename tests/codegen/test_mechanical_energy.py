"""The emitted mechanical energy T + V (the rigid mode's energy) against eqs 1-2 typed in from the paper."""

import numpy as np

from selfimpact.runtime import Model


def test_mechanical_energy_is_eq_1_and_the_energy_without_the_stopper():
    m = Model.load("paper")
    params = m.parameters({"chi": 0.8, "r": 10.0})        # a soft switch: the elastic term is large off contact
    p = list(params.vector)
    v = params.values
    m1, m2, l1, l2, g = v["m1"], v["m2"], v["l1"], v["l2"], v["g"]
    rng = np.random.default_rng(7)
    knee = m.contacts(params)[0]
    for x in rng.uniform(-3, 3, size=(50, 4)):
        th1, th2, w1, w2 = x
        T = (m1 * l1**2 * w1**2 / 6
             + m2 / 2 * (l2**2 * w2**2 / 3 + l1**2 * w1**2 + l1 * l2 * w1 * w2 * np.cos(th1 - th2)))
        V = -m1 * g * l1 * np.cos(th1) / 2 - m2 * g * (l1 * np.cos(th1) + l2 * np.cos(th2) / 2)
        mech = float(m.function("mechanical_energy")(x, p))
        # 1e-14 relative to the terms' size: a handful of roundings in about ten operations
        scale = abs(T) + abs(V)
        assert abs(mech - (T + V)) <= 1e-14 * scale
        total = float(m.function("energy")(x, p))
        elastic = knee.elastic_energy(x)
        # energy = T + V + elastic; the elastic term here reaches ~1e12 J, so compare at its rounding
        assert abs(total - mech - elastic) <= 1e-14 * (abs(total) + abs(elastic) + scale)
