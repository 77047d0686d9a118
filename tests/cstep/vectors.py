"""Golden vectors for the generated C step: the Python runtime's rigid mode (the reference the step
approximates) and the compliant k = 1e12 run (the physical reference), on the paper's scene.

Written to ``tests/data/cstep/<mode>.txt`` in a line format the C test reads with ``fscanf``:

    case NAME CHI T_END N_IMPACTS
    x0 THETA1 THETA2 OMEGA1 OMEGA2          [rad, rad/s]
    energy0 E0                              [J], T + V at the start
    impact T V_BEFORE V_AFTER ENERGY_AFTER   [s, rad/s, rad/s, J]   (N_IMPACTS lines)
    end

Regenerate (about a minute): ``python -m tests.cstep.vectors``. Energies are the mechanical energy T + V
(the rigid model's; for the compliant run at a free-flight sample after the contact, where the elastic
term is zero).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from selfimpact.runtime import simulate
from selfimpact.runtime.model import Model

OUT = Path(__file__).resolve().parents[1] / "data" / "cstep"
CHIS = (1.0, 0.8, 0.3, 1e-3)
#: (name, start): the paper's start (on the stopper at rest, free), a bent knee falling (chatter at
#: chi = 0.3, sticking at 1e-3), and a kicked swing
STARTS = (("paper", (-1.0, -1.0, 0.0, 0.0)), ("bent", (-0.5, -1.2, 0.0, 0.0)), ("kick", (0.3, -0.6, 3.0, 0.0)))
T_END = 2.0
K_PHYSICAL = 1e12


def _energies(run, energy) -> list[float]:
    """Mechanical energy after each impact: at a sample strictly between the contact's end and the next
    contact, else the previous one minus the impact's energy lost."""
    t, x = run.trajectory.t, run.trajectory.x
    out = []
    imps = run.impacts
    for i, imp in enumerate(imps):
        end = imp.t + imp.duration
        nxt = imps[i + 1].t if i + 1 < len(imps) else np.inf
        if imp.duration == 0.0:      # rigid: both sides of the event are sampled at imp.t; take the later
            at = np.nonzero(t == imp.t)[0]
            if len(at):
                out.append(energy(x[at[-1]]))
                continue
        inside = np.nonzero((t > end + 1e-9) & (t < nxt - 1e-9))[0]
        if len(inside):
            out.append(energy(x[inside[len(inside) // 2]]))
        else:
            out.append((out[-1] if out else energy(x[0])) - imp.energy_lost)
    return out


def case_text(name: str, chi: float, x0, mode: str, model: Model) -> str:
    settings = {"chi": chi} if mode == "rigid" else {"chi": chi, "k": K_PHYSICAL}
    run = simulate(model, settings, t_end=T_END, x0=x0, mode=mode)
    if not run.ok:
        raise RuntimeError(f"{name} chi={chi} {mode}: {run.trajectory.failure}")
    f = model.function("mechanical_energy")
    p = list(run.params.vector)

    def energy(x):
        return float(f(x, p))

    es = _energies(run, energy)
    lines = [f"case {name} {chi!r} {T_END!r} {len(run.impacts)}",
             "x0 " + " ".join(repr(float(v)) for v in x0), f"energy0 {energy(np.asarray(x0, float))!r}"]
    lines += [f"impact {i.t!r} {i.v_before!r} {i.v_after!r} {e!r}" for i, e in zip(run.impacts, es, strict=True)]
    return "\n".join(lines + ["end"]) + "\n"


def write(modes=("rigid", "compliant")) -> None:
    model = Model.load("paper")
    OUT.mkdir(parents=True, exist_ok=True)
    for mode in modes:
        text = [f"# selfimpact golden vectors, scene paper, mode {mode}"
                + (f", k = {K_PHYSICAL:g}" if mode == "compliant" else "") + "; see tests/cstep/vectors.py\n"]
        for name, x0 in STARTS:
            for chi in CHIS:
                text.append(case_text(name, chi, x0, mode, model))
                print(mode, name, chi, flush=True)
        (OUT / f"{mode}.txt").write_text("".join(text))


if __name__ == "__main__":
    write(tuple(sys.argv[1:]) or ("rigid", "compliant"))
