"""Run generated scenes: CasADi and numpy only (never SymPy or ``derive``).

State order everywhere: x = (theta1, theta2 [rad], omega1, omega2 [rad/s]); time in s.

    from selfimpact.runtime import Model, SolverOptions, simulate
    run = simulate("paper", {"chi": 0.8}, t_end=20.0)            # compliant, CVODES, sticking mode on
    run.impacts, run.summary, run.series["energy"]

Modules: ``model`` (load a generated scene, settings -> parameters), ``integrate`` (CVODES / IDAS),
``impacts`` (find and measure impacts), ``rigid`` (event-driven Newton impacts with sticking),
``sticking`` (compliant runs with the sticking mode), ``analysis`` / ``fit`` (cycles, eqs 22-23),
``simulate`` (all of it in one call), ``results`` (npz + JSON), ``plots``, ``reproduce`` / ``claims`` /
``paper_figures`` (the paper), ``stress`` (the stability suite), ``ocp`` (optimal control, identification),
``cbuild`` (compile and call the generated C).
"""

from .integrate import IntegrationError, SolverOptions
from .model import Model, SettingError
from .simulate import Run, SimulationError, simulate

__all__ = ["IntegrationError", "Model", "Run", "SettingError", "SimulationError", "SolverOptions", "simulate"]
