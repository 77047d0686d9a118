"""Optimal hip torque for a forward swing through a knee impact, then open loop on the stiff model.

    python examples/swing.py [--N 50] [--out examples-out/swing]

Writes REPORT.md and the solution's figure (``ocp.plot``: swing.png, .svg and .pdf) into --out.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from selfimpact.control import ocp
from selfimpact.runtime.model import Model


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=50, help="control intervals over the 0.5 s swing")
    ap.add_argument("--out", type=Path, default=Path("examples-out/swing"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    model = Model.load("swing")
    res = ocp.swing(model, N=args.N)
    stiff = ocp.resimulate(model, res, k=1e12, r=1e10)     # the stiff contact the paper uses
    same = ocp.resimulate(model, res, k=res.settings["k"], r=res.settings["r"])   # the NLP's model, adaptive
    # the NLP's motion at its RK4 substeps, the bounds, the stopper and the impacts; swing.png, .svg and .pdf
    ocp.plot(res, args.out / "swing", resimulations=[same, stiff])
    text = f"""# Swing problem

Direct multiple shooting (casadi.Opti + IPOPT, exact derivatives from the generated CasADi functions) on
scene `swing`: {res.settings}. Contact for the NLP: k = {res.settings['k']:g} N m/rad, r = {res.settings['r']:g}.

- IPOPT: {res.status} after {res.iterations} iterations, {res.solve_time:.2f} s ({res.nonfinite_evaluations} trial
  points rejected for an RK4 overflow); cost {res.cost:.6g} N^2 m^2 s;
  largest shooting gap {res.defect:.2g}; max |u| = {np.max(np.abs(res.u)):.4g} N m (bound {res.settings['u_max']:g});
  {res.contact_nodes} nodes in contact (peak penetration {res.max_penetration:.3g} rad): the swing goes through
  the knee impact.
- Open loop on the NLP's own contact (k = 10), CVODES: theta1(T) - target = {same.miss_theta1:.3g} rad,
  knee gap {same.miss_knee:.3g} rad, max |omega(T)| = {same.miss_rates:.3g} rad/s ({same.impacts} contact windows).
- Open loop on the stiff model (k = 1e12, r = 1e10): theta1(T) - target = {stiff.miss_theta1:.3g} rad,
  knee gap {stiff.miss_knee:.3g} rad, max |omega(T)| = {stiff.miss_rates:.3g} rad/s ({stiff.impacts} contact windows,
  {stiff.sticking_phases} sticking phases). The difference is the contact model's: at k = 10 an impact lasts ~8 ms
  and penetrates ~0.03 rad, at k = 1e12 it lasts 2.6e-8 s; an open-loop torque cannot correct for that.

![swing](swing.png)

The figure ([SVG](swing.svg), [PDF](swing.pdf)): the NLP's nodes (dots) and its RK4 substeps (lines), the open-loop
runs dashed (k = 10) and dotted (k = 1e12), the knee's gap with the stopper at 0 and the impacts dotted, the
torque with its bounds.
"""
    (args.out / "REPORT.md").write_text(text)
    print(text)
    return 0 if res.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
