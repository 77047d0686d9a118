"""paper/energy_levels.py: Fig. 10's second start has exactly the reference's energy, links aligned on the
stopper and turning together (the energy is checked to 1e-12 relative: the bisection runs to 1e-15 in w)."""

import numpy as np
import pytest

from selfimpact.paper.energy_levels import same_energy_state


def test_the_second_start_has_the_references_energy(paper):
    params = paper.parameters({"chi": 0.8})
    energy = paper.function("energy")
    p = list(params.vector)
    reference = (-1.0, -1.0, 0.0, 0.0)
    x = same_energy_state(paper, params, reference)
    assert x[0] == x[1] == -0.8 and x[2] == x[3] > 0
    assert float(energy(x, p)) == pytest.approx(float(energy(np.array(reference), p)), rel=1e-12)
    # another angle, another rate, the same energy; a faster reference needs a faster start
    y = same_energy_state(paper, params, reference, angle=-0.5)
    assert y[0] == -0.5 and y[2] > x[2]
    assert float(energy(y, p)) == pytest.approx(float(energy(np.array(reference), p)), rel=1e-12)
    z = same_energy_state(paper, params, (-1.0, -1.0, 1.0, 1.0))
    assert z[2] > x[2]


def test_an_angle_above_the_reference_energy_is_refused(paper):
    params = paper.parameters({"chi": 0.8})
    with pytest.raises(ValueError, match="angle -1.5 rad is above the reference energy"):
        same_energy_state(paper, params, (-1.0, -1.0, 0.0, 0.0), angle=-1.5)
    # at the reference's own angle and rest the rate is zero
    x = same_energy_state(paper, params, (-1.0, -1.0, 0.0, 0.0), angle=-1.0)
    assert x[2] == pytest.approx(0.0, abs=1e-7)
