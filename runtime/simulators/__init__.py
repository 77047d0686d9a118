"""The simulators, one module per method behind one protocol (``base.Simulator``) and a registry
(``base.select(method, solver)``): ``compliant``, ``sticking``, ``rigid`` and ``cstep`` (the rigid mode by the
scene's generated C step). A simulator never imports another: the sticking mode asks the registry for the rigid
one it hands chatter cascades to."""

from . import compliant, cstep, rigid, sticking  # noqa: E402,F401  (each registers its methods)
from .base import METHODS, REGISTRY, Simulator, register, select

__all__ = ["METHODS", "REGISTRY", "Simulator", "register", "select"]
