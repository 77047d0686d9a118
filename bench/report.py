"""Figures and REPORT.md of ``selfimpact bench`` (findings are computed from the rows, not written by hand)."""

from __future__ import annotations

import math
from pathlib import Path

from .workprecision import Row


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figures(rows: list[Row], out: Path) -> list[Path]:
    plt = _plt()
    paths = []
    cases = sorted({r.case for r in rows if r.sweep == "tolerance"})
    for case in cases:
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
        for ax, key, ref in ((axes[0], "err_state", "same model, rtol 1e-13"), (axes[1], "err_state_rigid", "rigid")):
            for m in sorted({r.method for r in rows if r.case == case and r.sweep == "tolerance"}):
                pts = [(r.wall, getattr(r, key), r.rtol) for r in rows
                       if r.case == case and r.sweep == "tolerance" and r.method == m and r.ok
                       and math.isfinite(getattr(r, key)) and getattr(r, key) > 0]
                if pts:
                    w, e, _ = zip(*sorted(pts, key=lambda p: -p[2]))
                    ax.loglog(w, e, "o-", ms=4, label=m)
            ax.set(xlabel="wall time [s] (median)", ylabel="max |x(T) - x_ref(T)| [rad, rad/s]",
                   title=f"reference: {ref}")
            ax.legend(fontsize=7)
        fig.suptitle(f"Work-precision, scene paper, {case}")
        fig.tight_layout()
        path = out / f"workprecision_{case.replace(' ', '_').replace('=', '')}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    stiff = [r for r in rows if r.sweep == "stiffness" and r.ok]
    if stiff:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for m in sorted({r.method for r in stiff}):
            for tol in sorted({r.rtol for r in stiff}):
                pts = sorted((float(r.case.split("k=")[1].split()[0]), r.wall) for r in stiff
                             if r.method == m and r.rtol == tol)
                if pts:
                    k, w = zip(*pts)
                    ax.loglog(k, w, "o-", label=f"{m}, rtol {tol:g}")
        ax.set(xlabel="k [N m/rad]", ylabel="wall time [s]", title="Cost against stopper stiffness, chi = 0.8")
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / "cost_vs_k.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


def _f(v, fmt=".2g"):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def findings(rows: list[Row]) -> list[str]:
    lines = []
    main = [r for r in rows if r.sweep == "tolerance" and r.case.startswith("chi=0.8")]
    tight = [r.err_state for r in main if r.ok and r.rtol <= 1e-10 and r.method != "rigid-events"
             and math.isfinite(r.err_state)]
    if tight:
        lines.append(f"- Error floor: at rtol <= 1e-10 every converging compliant method sits at {min(tight):.2g}.."
                     f"{max(tight):.2g} from the rtol-1e-13 reference after 13 impacts in 2 s: that is the "
                     "reference's own accuracy (impacts amplify timing errors), so targets below it are not judged.")
    for target in (1e-2, 1e-4, 1e-5):
        ok = [r for r in main if r.ok and math.isfinite(r.err_state) and r.err_state <= target]
        if ok:
            best = min(ok, key=lambda r: r.wall)
            lsoda = [r for r in ok if r.method == "scipy-LSODA"]
            vs = (f"; the fastest scipy (LSODA) reaching it takes {min(lsoda, key=lambda r: r.wall).wall:.3g} s"
                  if lsoda else "; no scipy method reaches it")
            lines.append(f"- State error <= {target:g} at chi = 0.8: fastest is **{best.method}** at rtol "
                         f"{best.rtol:g} ({best.wall:.3g} s, {best.steps} steps){vs}.")
        else:
            lines.append(f"- State error <= {target:g} at chi = 0.8: no method reached it.")
    stiff = [r for r in rows if r.sweep == "stiffness" and r.method == "cvodes-bdf5" and r.ok]
    if stiff:
        by = sorted({(float(r.case.split("k=")[1].split()[0]), r.rtol): r.steps for r in stiff}.items())
        lines.append("- Cost against k (cvodes-bdf5, steps): " + ", ".join(f"k {k:g} @ {t:g}: {s}" for (k, t), s in by)
                     + ".")
    steep = [r for r in rows if r.sweep == "steepness"]
    if steep:
        lines.append("- Cost and error against r (cvodes-bdf5, rtol 1e-10): " + ", ".join(
            f"{r.case.split()[-1]}: {r.steps} steps, error vs rigid {_f(r.err_state_rigid)}" for r in steep) + ".")
    fails = [r for r in rows if not r.ok]
    for r in fails:
        lines.append(f"- **{r.method}** failed at {r.case}, rtol {r.rtol:g}: {r.note}")
    wrong = [r for r in rows if r.ok and r.impacts >= 0 and r.impacts != r.impacts_ref and r.method != "rigid-events"]
    for r in wrong:
        lines.append(f"- **{r.method}** at {r.case}, rtol {r.rtol:g} found {r.impacts} impacts, the reference "
                     f"{r.impacts_ref} (state error {_f(r.err_state)}).")
    return lines


def goals_table(goals: list[dict]) -> list[str]:
    from .goals import table

    if not goals:
        return []
    return table(goals) + [""] + [f"- {g['goal']}: {g['detail']}" for g in goals]


def markdown(rows: list[Row], extra: dict, figs: list[Path], quick: bool, wall: float) -> str:
    pc, dc = extra["per_call"], extra["derive"]
    lines = [f"# Work-precision benchmark{' (quick)' if quick else ''}", "",
             f"`selfimpact bench{' --quick' if quick else ''}`: {len(rows)} measurements in {wall:.0f} s, one process. "
             "Scene `paper` from (-1, -1, 0, 0); errors at the horizon against the same model at rtol 1e-13 "
             "and against the rigid event-driven model (k -> infinity) at rtol 1e-12; atol = rtol / 100; "
             "wall times are medians; ratios are against scipy LSODA at the same tolerance in this run. "
             "scipy gets the compiled generated C right-hand side and its analytic Jacobian through ctypes.", "",
             "## Issue 16 goals", "",
             "CPU time of this process, medians of repeats, the runs of each goal interleaved; ratios are what "
             "is compared (the machine is shared). What each row ran, and what bounds a goal not met:", ""]
    lines += goals_table(extra.get("goals", [])) + ["", "## Findings", ""] + findings(rows) + [
             "", "Recommended defaults (used by the runtime): CVODES BDF, max order 5, rtol 1e-10, atol 1e-12.", "",
             "## Per-call cost and generation", "",
             f"- generated C `paper_ode` in a C loop: {pc['c_loop_ns_per_call']:.1f} ns/call",
             f"- the same through ctypes from Python: {pc['c_via_ctypes_us_per_call']:.2f} us/call",
             f"- CasADi SX Function from Python: {pc['casadi_function_us_per_call']:.1f} us/call; mapped: "
             f"{pc['casadi_map_ns_per_point']:.0f} ns/point",
             f"- derive + generate the paper scene (cold, fresh interpreter): {dc['derive_and_generate_s']:.2f} s; "
             f"loading the generated CasADi module: {dc['load_generated_casadi_s'] * 1e3:.0f} ms", "",
             "## Sticking cost (issue 8)", "", "| chi | sticking mode | horizon [s] | reached [s] | wall [s] | steps | "
             "stick phases | rigid handovers | status |", "|---|---|---|---|---|---|---|---|---|"]
    for s in extra["sticking"]:
        lines.append(f"| {s['chi']:g} | {s['sticking_mode']} | {s['horizon']:g} | {s['reached']:.3g} | "
                     f"{s['wall']:.2f} | {s['steps']} | {s['stick_phases']} | {s['rigid_handovers']} | {s['status']} |")
    lines += ["", "## All measurements", "",
              "| sweep | case | method | rtol | ok | wall [s] | / LSODA | steps | RHS | err x | err E [J] | impacts "
              "(ref) | err t_imp [s] | err x vs rigid | err t_imp vs rigid | note |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.sweep} | {r.case} | {r.method} | {r.rtol:g} | {r.ok} | {_f(r.wall, '.3g')} | "
                     f"{_f(r.ratio_to_lsoda, '.2f')} | {r.steps} | {r.rhs} | {_f(r.err_state)} | {_f(r.err_energy)} | "
                     f"{r.impacts} ({r.impacts_ref}) | {_f(r.err_impact_time)} | {_f(r.err_state_rigid)} | "
                     f"{_f(r.err_impact_time_rigid)} | {r.note.replace('|', '/')[:120]} |")
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figs]
    return "\n".join(lines) + "\n"
