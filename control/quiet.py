"""The solvers' own output, held back unless asked for, with CasADi's reports of non-finite evaluations counted.

CasADi writes through Python's ``sys.stdout`` and ``sys.stderr``: IPOPT's iteration log (``print_level`` > 0)
and, whenever one of the NLP's functions returns NaN or Inf at a point IPOPT tries, a warning such as
``solver:nlp_g failed: NaN detected for output g, at (row 44, col 0)``. IPOPT rejects such a trial point and
backtracks, so the warning is not an error; the swing problem's explicit RK4 rollouts overflow at IPOPT's
second-order corrections far from the physical motion (see ``ocp``), a few times in a typical solve. They are
counted here and shown only when the caller asks for the solver's output.
"""

from __future__ import annotations

import contextlib
import io
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass

#: CasADi's report of a function evaluation that gave NaN or Inf (oracle_function.cpp)
NONFINITE = re.compile(r"failed: (?:NaN|Inf) detected for output")


@dataclass
class Tally:
    """What the solvers wrote while held: the count of non-finite evaluations reported."""

    nonfinite: int = 0


class _Stream(io.TextIOBase):
    """A text stream that counts whole lines matching ``NONFINITE`` and forwards everything to ``target`` (or
    drops it when ``target`` is None)."""

    def __init__(self, target, tally: Tally):
        self.target, self.tally, self.partial = target, tally, ""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        lines = (self.partial + text).split("\n")
        self.partial = lines.pop()
        self.tally.nonfinite += sum(bool(NONFINITE.search(line)) for line in lines)
        if self.target is not None:
            self.target.write(text)
        return len(text)

    def flush(self) -> None:
        if self.target is not None:
            self.target.flush()

    def finish(self) -> None:
        """Count a last line written without its newline."""
        self.tally.nonfinite += bool(NONFINITE.search(self.partial))
        self.partial = ""
        self.flush()


@contextlib.contextmanager
def held(show: bool, tally: Tally | None = None) -> Iterator[Tally]:
    """Route ``sys.stdout`` and ``sys.stderr`` through counting streams for the duration of a solve.

    Parameters
    ----------
    show : bool
        Forward the solver's output to the streams in place (otherwise it is dropped).
    tally : Tally, optional
        Add to this tally (several solves counted together); a new one otherwise.

    Yields
    ------
    Tally
        Its ``nonfinite`` grows by one per CasADi report of a NaN or Inf evaluation.
    """
    tally = Tally() if tally is None else tally
    out = _Stream(sys.stdout if show else None, tally)
    err = _Stream(sys.stderr if show else None, tally)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            yield tally
    finally:
        out.finish()
        err.finish()
