"""Initial states with a prescribed energy (the paper's Fig. 10 compares two with the same energy)."""

from __future__ import annotations

import numpy as np

from selfimpact.numeric import bisect_decreasing
from selfimpact.runtime.model import Model, Parameters


def same_energy_state(model: Model, params: Parameters, reference, angle: float = -0.8) -> np.ndarray:
    """(angle, angle, w, w): links aligned on the stopper, turning together, with the energy of
    ``reference`` [J]. w >= 0 [rad/s] by bisection (the energy grows with w^2)."""
    energy = model.function("energy")
    p = list(params.vector)
    target = float(energy(np.asarray(reference, dtype=float), p))
    base = float(energy([angle, angle, 0.0, 0.0], p))
    if base > target:
        raise ValueError(f"angle {angle} rad is above the reference energy {target:.6g} J; choose a lower one")
    w = bisect_decreasing(lambda w: -float(energy([angle, angle, w, w], p)), -target, 0.0, 1.0)
    return np.array([angle, angle, w, w])
