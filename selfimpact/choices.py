"""Names the command line offers as choices, in a module that imports nothing: the runtime package imports
CasADi (~0.1-0.2 s), which ``selfimpact generate`` never needs. The runtime validates with the same tuples."""

#: the integrators: cvodes and idas for the compliant mode (cvodes also the rigid mode's default); cstep, the
#: rigid mode run by the scene's generated C step at a fixed step (``SolverOptions.step``)
SOLVERS = ("cvodes", "idas", "cstep")
#: CasADi's linear solvers for the integrators' Newton matrix ("ldl" needs a symmetric one, which an
#: integrator's never is: it fails at init)
LINEAR_SOLVERS = ("qr", "csparse", "lsqr")
#: simulation modes
MODES = ("compliant", "rigid")
