"""The plain compliant run: the scene's smooth contacts integrated by CVODES or IDAS (``runtime.integrate``)."""

from __future__ import annotations

from ..integrate import Integrator, SolverOptions
from ..plant import Plant
from ..result import SimResult
from .base import register


@register("compliant", ("cvodes", "idas"))
class CompliantSimulator:
    """One 'compliant' phase from x0 to t_end; the impacts are measured afterwards on ``measurer``."""

    mode = "compliant"

    def __init__(self, plant: Plant, options: SolverOptions | None = None):
        self.measurer = Integrator(plant.model, plant.params, options, u=plant.u)
        self.options = self.measurer.options

    def run(self, x0, t_end: float, t0: float = 0.0, progress=None) -> SimResult:
        return self.measurer.run(x0, t_end, t0=t0, progress=progress)

    def describe(self) -> dict:
        return {"simulator": "compliant", "solver": self.options.solver,
                "contacts": len(self.measurer.contacts)}
