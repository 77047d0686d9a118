"""selfimpact: symbolic derivation and code generation for a self-impacting double pendulum.

The pipeline is the folder list: ``derive`` (SymPy) writes ``generated/``, ``runtime`` (CasADi,
numpy) reads it. Importing this package imports neither.
"""

__version__ = "0.1.0"
