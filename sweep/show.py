"""``selfimpact sweep show DIR ROW``: the ``selfimpact simulate`` command that reproduces one row bit for bit.

The command names everything the run was given: the scene as the row names it, ``--mode``, each setting as it was
given (``--set NAME=VALUE`` with ``repr(float)``, which reads back to the same double), the start (``--x0=``, so a
leading minus is no option), ``--t-end`` and every solver option (the spec's, the engine's defaults for the rest),
so that a default changed later does not change the run.
"""

from __future__ import annotations

import shlex
from pathlib import Path

from . import dataset

#: SolverOptions field -> simulate's option
OPTIONS = (("solver", "--solver"), ("rtol", "--rtol"), ("atol", "--atol"), ("max_step", "--max-step"),
           ("max_num_steps", "--max-steps"), ("max_order", "--max-order"), ("method", "--method"),
           ("linear_solver", "--linear-solver"), ("dt_out", "--dt-out"), ("step", "--step"))


class RowError(LookupError):
    """The row asked for is not in the dataset: the message names it and what is there."""


def find(folder: Path, which: str) -> dict:
    """The row whose index (an integer) or key (its 16 hex digits) is ``which``."""
    dataset.read_meta(folder)
    table = dataset.read_runs(folder)
    rows = table.to_pylist()
    text = which.strip()
    if text.lstrip("+").isdigit():
        index = int(text)
        found = [r for r in rows if r["index"] == index]
    else:
        found = [r for r in rows if r["key"] == text]
    if not found:
        indices = sorted(r["index"] for r in rows)
        span = f"{indices[0]}..{indices[-1]}" if indices else "none"
        raise RowError(f"row {which[:40]!r}: not in {folder} ({len(rows)} rows, indices {span}); allowed a row's "
                       "index or its key")
    return found[0]


def argv(row: dict) -> list[str]:
    """The simulate command line of a row, as a list."""
    from selfimpact.runtime import SolverOptions

    nq = sum(1 for k in row if k.startswith("theta") and k.endswith("_0"))
    x0 = [row[n] for n in dataset.starts0(nq)]
    out = ["selfimpact", "simulate", row["scene"], "--mode", row["mode"]]
    for item in row.get("settings_given") or []:
        out += ["--set", f"{item['name']}={float(item['value'])!r}"]
    out += [f"--x0={','.join(repr(float(v)) for v in x0)}", "--t-end", repr(float(row["t_end"]))]
    if row.get("start_inside"):
        out += ["--start-inside"]
    defaults = SolverOptions()
    for name, option in OPTIONS:
        value = row.get(f"opt_{name}")
        value = getattr(defaults, name) if value is None else value
        out += [option, repr(float(value)) if isinstance(value, float) else str(value)]
    return out


def command_line(folder: Path, which: str) -> str:
    return shlex.join(argv(find(folder, which)))
