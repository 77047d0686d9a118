"""``selfimpact stress``: a grid of stiff and extreme cases, each passing or failing with a diagnostic.

Every case runs the compliant model (sticking mode on) unless it says otherwise, and is judged by:
- the solver: a failure is reported with its reason and where it happened;
- the run's own checks (``selfimpact.runtime.checks``, the same code as every ``simulate``): non-finite
  values, energy rise (E may not rise above its running minimum by more than max(1e-8, rtol) |E0| + 1e-9 J),
  the smooth-contact traps at the measured impact speeds, unphysical impacts, the chi_eff band;
- bookkeeping: the energy lost by the measured impacts (plus what the sticking switches removed) must
  account for the drop of E within 5 % (else impacts were missed or mis-measured);
- step-size collapse (more than 1e6 steps per simulated second);
- a stopper's gap below -2 pi (``joint_wrap``; the paper's knee leaving (-2 pi, 0]): the model does not wrap it,
  so a knee that turns a full turn open does not meet the stopper's other face (a real knee cannot do this; the
  model says so).
Outcome: ``pass``, ``warn`` (a trap noticed, results usable with care) or ``fail``.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

import numpy as np

from selfimpact.runtime.integrate import SolverOptions
from selfimpact.runtime.model import Model
from selfimpact.runtime.simulate import SimulationError, simulate

PAPER_X0 = (-1.0, -1.0, 0.0, 0.0)


@dataclass(frozen=True)
class Case:
    name: str
    group: str
    settings: dict
    scene: str = "stress"
    x0: tuple = PAPER_X0
    t_end: float = 2.0
    mode: str = "compliant"
    options: dict = field(default_factory=dict)
    float32: bool = False


def _links(m1=0.1, m2=0.1, l1=0.1, l2=0.1, com1=0.5, com2=0.5, point=False) -> dict:
    """Settings of two links: masses [kg], lengths [m], COM at a fraction of the length, uniform rods or
    point masses at the COM."""
    j = (lambda m, l: 0.0) if point else (lambda m, l: m * l * l / 12)
    return {"m1": m1, "m2": m2, "l1": l1, "l2": l2, "d1": com1 * l1, "d2": com2 * l2, "J1": j(m1, l1),
            "J2": j(m2, l2)}


def cases(quick: bool) -> list[Case]:
    g = _links()
    out = []
    for k in (1e2, 1e4, 1e6, 1e8, 1e10, 1e12, 1e13, 1e14, 1e15):
        out.append(Case(f"k={k:g}", "stiffness", {**g, "chi": 0.8, "k": k, "r": 1e10}))
    for r in (10.0, 1e2, 1e4, 1e6, 1e8, 1e10, 1e12, 1e14):
        out.append(Case(f"r={r:g}", "steepness", {**g, "chi": 0.8, "k": 1e12, "r": r}))
    for chi in (1.0, 0.999, 0.5, 0.1, 1e-3):
        out.append(Case(f"chi={chi:g}", "restitution", {**g, "chi": chi, "k": 1e12, "r": 1e10}))
    out.append(Case("c=0 with cut", "restitution", {**g, "c": 0.0, "k": 1e12, "r": 1e10}))
    out.append(Case("c=0 without cut", "restitution", {"c": 0.0, "k": 1e12, "r": 1e10}, scene="stress-nocut"))
    out.append(Case("chi=0.8 without cut", "restitution", {"chi": 0.8, "k": 1e12, "r": 1e10}, scene="stress-nocut"))
    for ratio in (1e-3, 1e-2, 0.1, 10.0, 100.0, 1e3):
        out.append(Case(f"m1/m2={ratio:g}", "mass ratio", {**_links(m1=0.1 * ratio), "chi": 0.8, "k": 1e12, "r": 1e10}))
    for ratio in (1e-2, 0.1, 10.0, 100.0):
        out.append(Case(f"l1/l2={ratio:g}", "length ratio",
                        {**_links(l1=0.1 * math.sqrt(ratio), l2=0.1 / math.sqrt(ratio)), "chi": 0.8, "k": 1e12,
                         "r": 1e10}))
    for name, links in (("COM at 0.2 l", _links(com1=0.2, com2=0.2)), ("COM at 0.9 l", _links(com1=0.9, com2=0.9)),
                        ("point masses", _links(com1=1.0, com2=1.0, point=True))):
        out.append(Case(name, "non-uniform links", {**links, "chi": 0.8, "k": 1e12, "r": 1e10}))
    base = {**g, "chi": 0.8, "k": 1e12, "r": 1e10}
    out += [
        Case("whirl over the top", "high energy", base, x0=(-1.0, -1.0, 30.0, 30.0)),
        Case("whirl, elastic", "high energy", {**base, "chi": 1.0}, x0=(-1.0, -1.0, 30.0, 30.0)),
        Case("knee turns open a full turn", "high energy", base, x0=(0.0, -0.5, 0.0, -60.0)),
        Case("grazing approach", "contact boundary", {**base, "chi": 0.5}, x0=(0.3, 0.3 - 1e-4, 0.0, 0.0)),
        Case("paper start (on the boundary)", "contact boundary", base),
        Case("start inside, 1e-8 rad", "contact boundary", base, x0=(-1.0, -1.0 + 1e-8, 0.0, 0.0)),
        Case("start inside, 1e-4 rad", "contact boundary", base, x0=(-1.0, -1.0 + 1e-4, 0.0, 0.0)),
        Case("start pressed, at rest", "contact boundary", {**base, "chi": 0.3}, x0=(0.5, 0.5, 0.0, 0.0)),
        Case("idas", "solver", base, options={"solver": "idas"}),
        Case("bdf order 2", "solver", base, options={"max_order": 2}),
        Case("rtol 1e-4", "solver", base, options={"rtol": 1e-4, "atol": 1e-6}),
        Case("rtol 1e-13", "solver", base, options={"rtol": 1e-13, "atol": 1e-15}),
        Case("rigid chi=0.8", "solver", base, mode="rigid"),
        Case("rigid chi=0.3", "solver", {**base, "chi": 0.3}, mode="rigid"),
        Case("rigid chi=1e-3", "solver", {**base, "chi": 1e-3}, mode="rigid"),
        Case("float32 C, k=1e12", "float32", base, float32=True),
        Case("float32 C, k=1e6", "float32", {**base, "k": 1e6, "r": 1e8}, float32=True),
        Case("float32 C, k=1e4", "float32", {**base, "k": 1e4, "r": 1e6}, float32=True),
    ]
    rng = np.random.default_rng(7)
    for i in range(4):
        th = rng.uniform(-1.5, 1.5)
        x0 = (th, th - rng.uniform(0, 1.5), rng.uniform(-5, 5), rng.uniform(-5, 5))
        out.append(Case(f"random start {i + 1}", "random", {**base, "chi": float(rng.uniform(0.05, 1.0))},
                        x0=tuple(float(v) for v in x0)))
    for chi in (0.8, 0.3):
        out.append(Case(f"k=1e6 chi={chi:g}", "soft contact", {**g, "chi": chi, "k": 1e6, "r": 1e8}))
    out.append(Case("long horizon 1000 s", "long horizon", base, t_end=1000.0))
    out.append(Case("long horizon 200 s, chi=0.3", "long horizon", {**base, "chi": 0.3}, t_end=200.0))
    if quick:
        keep = {"k=100", "k=1e+15", "r=10", "r=1e+14", "chi=0.001", "c=0 without cut", "m1/m2=0.001",
                "whirl over the top", "start inside, 1e-8 rad", "idas", "float32 C, k=1e12", "rigid chi=0.3"}
        out = [c for c in out if c.name in keep]
    return out


@dataclass
class Outcome:
    case: Case
    outcome: str
    steps: int
    wall: float
    energy_error: float
    impacts: int
    diagnostics: list[str]


def evaluate(case: Case) -> Outcome:
    model = Model.load(case.scene)
    if case.float32:
        return _float32(case, model)
    diags: list[tuple[str, str]] = []
    start = time.perf_counter()
    try:
        params = model.parameters(case.settings)
    except ValueError as exc:
        return Outcome(case, "fail", 0, 0.0, math.nan, 0, [f"rejected input: {exc}"])
    v = params.values
    try:
        # the contact-boundary cases start compressed on purpose (the rigid mode still refuses them)
        run = simulate(model, case.settings, x0=case.x0, t_end=case.t_end, mode=case.mode, start_inside=True,
                       options=SolverOptions(**case.options))
    except SimulationError as exc:
        run = exc.run
        diags.append(("fail", f"solver: {exc}"))
    # the run's own checks (runtime.checks, the same as every simulate): energy rise, non-finite values,
    # the contact traps at the measured speeds, unphysical impacts, chi_eff band
    for f in run.verdict.findings:
        if f.check != "solver" and f.severity in ("fail", "warn"):
            prefix = "trap: " if f.check in ("switch_too_soft", "adhesive_leak", "switch_step") else ""
            diags.append((f.severity, f"{prefix}{f.check}: {f.message}"))
    wall = time.perf_counter() - start
    tr = run.trajectory
    steps = int(tr.stats.get("nsteps", 0))
    e = run.series.get("energy", np.array([math.nan]))
    e0 = float(e[0])
    gain = float(np.max(e - np.minimum.accumulate(e))) if len(e) else math.nan
    elastic = v.get("c", 1.0) == 0.0
    energy_error = float(np.max(np.abs(e - e0)) / abs(e0)) if elastic else gain
    if not elastic and run.impacts and case.mode == "compliant" and tr.ok:
        booked = sum(im.energy_lost for im in run.impacts) + sum(s.energy_lost for s in run.stick_switches)
        booked += sum(h.energy_lost for h in run.handovers)
        drop = e0 - float(e[-1])
        if drop > 1e-6 and abs(booked - drop) > 0.05 * drop:
            diags.append(("warn", f"bookkeeping: impacts account for {booked:.4g} J of a {drop:.4g} J drop "
                          f"({100 * booked / drop:.0f} %): impacts missed or merged (chatter under load)"))
    if case.t_end > 0 and steps / case.t_end > 1e6:
        diags.append(("warn", f"step-size collapse: {steps} steps for {case.t_end:g} s"))
    if run.unresolved:
        diags.append(("warn", f"{len(run.unresolved)} contact windows not measured: {run.unresolved[0][2][:80]}"))
    worst = "fail" if any(s == "fail" for s, _ in diags) else "warn" if diags else "pass"
    return Outcome(case, worst, steps, wall, energy_error, len(run.impacts), [m for _, m in diags])


def _float32(case: Case, model: Model) -> Outcome:
    """The scene's generated float build of the C against its double build: the relative error of the
    right-hand side along a double-precision trajectory, near contact included."""
    from selfimpact.runtime.cbuild import CModel

    start = time.perf_counter()
    params = Model.load("paper").parameters({k: case.settings[k] for k in ("chi", "k", "r")})
    double = CModel("paper", params.vector)
    single = CModel("paper", params.vector, c_type="float")
    knee = Model.load("paper").contacts(params)[0]
    run = simulate("paper", {k: case.settings[k] for k in ("chi", "k", "r")}, t_end=0.3)
    from selfimpact.runtime.impacts import ImpactFinder
    from selfimpact.runtime.integrate import Integrator

    integ = Integrator(Model.load("paper"), params)
    im = ImpactFinder(integ).find(run.trajectory)[0] if run.impacts else None
    states = list(run.trajectory.x[::10])
    if im is not None:
        k = int(np.searchsorted(run.trajectory.t, im.t)) - 1
        lead = im.t - run.trajectory.t[k] - im.duration
        x_before = integ.sample(run.trajectory.x[k], lead, 1)[0][-1]
        xs, _, _ = integ.sample(x_before, 3 * im.duration, 600)
        states += list(xs)                  # through the contact, 200 samples per impact duration
        # and across the switch itself, whose width 1/r no sample of the contact needs to land in: the onset's
        # state moved along e / |e|^2 to gaps of -5/r .. 5/r (exact for the knee's gap, linear in q)
        onset = knee.project(np.asarray(x_before, dtype=float))
        e = knee.direction(onset)
        for g in np.linspace(-5.0, 5.0, 41) / case.settings["r"]:
            y = onset.copy()
            y[:len(e)] += e * g / float(e @ e)
            states.append(y)
    worst, worst_near, worst_contact, worst_cut = 0.0, 0.0, 0.0, 0.0
    # the adhesion cut U(T) switches over |T| ~ 1/r N m: a sample that lands inside that instant (the force
    # is ~0 there, so it moves nothing) sees float32 flip the switch; reported, not judged (which sample
    # lands there depends on where the impact's end falls on the grid to 1e-10 s)
    cut = 20.0 / case.settings["r"]
    for x in states:
        ref = double.ode(x)
        rel = float(np.max(np.abs(single.ode(x) - ref)) / max(1.0, np.max(np.abs(ref))))
        gap = knee.gap(x)[0]
        if gap > 0 and abs(knee.forces(np.asarray(x)[None, :], np.zeros((1, len(x))))[0, 0]) < cut:
            worst_cut = max(worst_cut, rel)
        elif gap > 0:
            worst_contact = max(worst_contact, rel)
        elif gap > -1e-3:
            worst_near = max(worst_near, rel)
        else:
            worst = max(worst, rel)
    diags = [f"float32 RHS error (relative to max(1, |f|)): {worst:.2g} with the knee open by > 1e-3 rad, "
             f"{worst_near:.2g} within 1e-3 rad of the stopper, {worst_contact:.2g} in contact ({worst_cut:.2g} at "
             f"the adhesion cut's switch, |T| < 20/r, not judged)"]
    resolution = np.spacing(np.float32(1.0))
    peak = im.max_penetration if im is not None else math.nan
    outcome = "pass"
    if max(worst_contact, worst_near) > 1e-2 or not np.isfinite(worst_contact):
        outcome = "warn"
        diags.append(f"precision runs out: the gap theta2 - theta1 has a float32 resolution of ~{resolution:.2g} rad "
                     f"at |theta| ~ 1, against a peak penetration of {peak:.2g} rad at k = {case.settings['k']:g}; "
                     f"and a switch 1/r = {1 / case.settings['r']:.2g} rad wide; float32 needs 1/r >> {resolution:.2g} "
                     "rad and r v / omega0 >> 1 together, e.g. k = 1e4, r = 1e6 (or use double)")
    return Outcome(case, outcome, 0, time.perf_counter() - start, worst, len(run.impacts), diags)


def run_all(quick: bool, workers: int | None = None, progress=None) -> list[Outcome]:
    todo = cases(quick)
    workers = workers or max(1, min(len(todo), os.cpu_count() or 1))
    out: list[Outcome] = []
    if workers == 1:
        for c in todo:
            out.append(evaluate(c))
            if progress:
                progress(len(out))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futs = [pool.submit(evaluate, c) for c in sorted(todo, key=lambda c: -c.t_end)]
            for f in as_completed(futs):
                out.append(f.result())
                if progress:
                    progress(len(out))
    order = {c.name: i for i, c in enumerate(todo)}
    return sorted(out, key=lambda o: order[o.case.name])


def report(outcomes: list[Outcome], quick: bool, wall: float) -> str:
    n = {k: sum(o.outcome == k for o in outcomes) for k in ("pass", "warn", "fail")}
    lines = [f"# Stability suite{' (quick)' if quick else ''}", "",
             f"`selfimpact stress{' --quick' if quick else ''}`: {len(outcomes)} cases in {wall:.0f} s: "
             f"{n['pass']} pass, {n['warn']} warn, {n['fail']} fail. Scene `stress` (every parameter free) unless "
             "stated; compliant model, CVODES rtol 1e-10, sticking mode on; horizon 2 s unless stated.", "",
             "| case | group | settings | outcome | steps | wall [s] | energy error | impacts | diagnostic |",
             "|---|---|---|---|---|---|---|---|---|"]
    for o in outcomes:
        c = o.case
        s = {k: v for k, v in c.settings.items() if k in ("chi", "c", "k", "r", "m1", "m2", "l1", "l2")}
        settings = ", ".join(f"{k}={v:.3g}" for k, v in s.items())
        extra = f"; x0={c.x0}" if c.x0 != PAPER_X0 else ""
        extra += f"; {c.t_end:g} s" if c.t_end != 2.0 else ""
        extra += f"; {c.mode}" if c.mode != "compliant" else ""
        extra += f"; {c.options}" if c.options else ""
        diag = "; ".join(o.diagnostics).replace("|", "/") or "-"
        lines.append(f"| {c.name} | {c.group} | {settings}{extra} | **{o.outcome}** | {o.steps} | {o.wall:.2f} | "
                     f"{o.energy_error:.2g} | {o.impacts} | {diag} |")
    return "\n".join(lines) + "\n"
