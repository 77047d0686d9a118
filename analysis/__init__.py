"""Analysis stage on top of the engine: cycles, periods, impacts per cycle, the paper's fits (eqs 22-23)
and figures of a run. Imports ``selfimpact.runtime`` only.

    from selfimpact import analysis
    summary = analysis.summarise_run(run)
"""

from .attractor import Attractor, Section, classify, section_of
from .cycles import Cycles, Summary, cycles, envelope_fit, frequency_fit, summarise, summarise_run, upward_crossings

__all__ = ["Attractor", "Section", "classify", "section_of",
           "Cycles", "Summary", "cycles", "envelope_fit", "frequency_fit", "summarise", "summarise_run",
           "upward_crossings"]
