"""The engine: run generated scenes with CasADi and numpy only (never SymPy or ``derive``).

State order everywhere: x = (theta1 .. thetaN [rad], omega1 .. omegaN [rad/s]), the scene's links proximal to
distal (``Model.nq``, ``Model.nx`` from the generated module; the paper's two links: theta1, theta2, omega1,
omega2); time in s.

    from selfimpact.runtime import Model, SolverOptions, simulate
    run = simulate("paper", {"chi": 0.8}, t_end=20.0)            # compliant, CVODES, sticking mode on
    run.impacts, run.phases, run.series["energy"]

Modules: ``model`` (load a generated scene, settings -> parameters), ``contact`` (a scene's contacts
through their generated functions), ``result`` (the one result type every simulator returns, and its
error), ``integrate`` (CVODES / IDAS), ``impacts`` (find and measure impacts), ``events`` (locate a
zero crossing between samples), ``rigid`` (event-driven Newton impacts with sticking), ``sticking``
(compliant runs with the sticking mode), ``simulate`` (all of it in one call), ``results`` (npz +
JSON), ``cbuild`` (compile and call the generated C), ``progress``. The stages on top: ``analysis``,
``paper``, ``stress``, ``control``.
"""

from .integrate import SolverOptions
from .model import Model, SettingError
from .result import IntegrationError, SimResult
from .simulate import Run, SimulationError, simulate

__all__ = ["IntegrationError", "Model", "Run", "SettingError", "SimResult", "SimulationError", "SolverOptions",
           "simulate"]
