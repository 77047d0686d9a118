"""``selfimpact reproduce``: rerun the paper's simulations, redraw its figures and tables, judge its claims.

Every run is the compliant model of the ``paper`` scene (k = 1e12 N m/rad, r = 1e10, CVODES at the
runtime defaults, the sticking mode on) unless a row says otherwise; the rigid event-driven mode is
the k -> infinity cross-check. chi = 0 has no finite damping: it is realised as chi = 1e-3
(c = 2.68e5 N m s/rad, overdamped, xi = 15.7). Runs go to a process pool, one per core.

Horizons. The figures of section 3.1 show 20 s (Figs. 6 and 9: "25 cycles", "after 20 s"); the longest
run the paper shows is Figs. 12-13's "133 cycles", which at the period of 0.74-0.75 s is 98-100 s, and
Table 2's time constants (tau up to 24 s) need several tau of data. The asymptotic-zone claims (mean
period, Tables 1-2, R^2) are therefore judged on ``LONG`` = 100 s runs (133 complete cycles for every
chi in 0.6..0.9). Those runs use the rigid event-driven mode: over 100 s at chi = 0.8 it gives the
compliant k = 1e12 run's period and fits to 0.2 % (0.7375 against 0.7374 s; beta 0.549 against 0.548)
at half its CPU time, and at chi = 0.6-0.7 the compliant run's chatter would cost several times more.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from selfimpact.analysis import output
from selfimpact.runtime.model import Model
from selfimpact.runtime.simulate import Run, SimulationError, simulate

from . import values as pv
from .energy_levels import same_energy_state

CHI_ZERO = 1e-3
FIG5_CHIS = (0.9, 0.8, 0.7, 0.6)
LONG = pv.PAPER_HORIZON  # s: the horizon of Figs. 12-13 (133 cycles), for the asymptotic-zone claims


@dataclass(frozen=True)
class Job:
    name: str
    settings: dict
    t_end: float
    mode: str = "compliant"
    x0: tuple | None = None
    impacts: bool = True
    options: dict = field(default_factory=dict)


@dataclass
class Outcome:
    job: Job
    run: Run
    error: str | None
    wall: float


def plan(quick: bool) -> list[Job]:
    """The runs behind every figure, table and claim (quick: shorter and fewer, same structure)."""
    T = 4.0 if quick else 20.0
    jobs = [Job("chi=1", {"chi": 1.0}, T)]
    jobs += [Job(f"chi={c:g}", {"chi": c}, T) for c in FIG5_CHIS]
    jobs.append(Job("chi=0", {"chi": CHI_ZERO}, 8.0 if quick else 100.0))
    grid = fine_grid(quick)
    done = {1.0, *FIG5_CHIS}
    jobs += [Job(f"grid chi={c:g}", {"chi": c}, T, impacts=False) for c in grid if c not in done]
    jobs.append(Job("grid chi=0", {"chi": CHI_ZERO}, T, impacts=False))
    jobs.append(Job("fig10 second start", {"chi": 0.8}, T, x0="same-energy"))
    if quick:
        jobs.append(Job("rigid chi=0.8", {"chi": 0.8}, T, mode="rigid"))
    else:
        # the paper's horizon; the sensitivity table's "rigid chi=0.8" row is this run cut at T
        jobs += [Job(f"long chi={c:g}", {"chi": c}, LONG, mode="rigid") for c in FIG5_CHIS]
    jobs.append(Job("rigid chi=0.4", {"chi": 0.4}, T, mode="rigid"))
    jobs.append(Job("chi=0.4", {"chi": 0.4}, T))
    for r in ((1e8, 1e12) if quick else (1e8, 1e9, 1e11, 1e12)):
        jobs.append(Job(f"r={r:g}", {"chi": 0.8, "r": r}, T, impacts=False))
    for rtol in ((1e-8,) if quick else (1e-8, 1e-12)):
        jobs.append(Job(f"rtol={rtol:g}", {"chi": 0.8}, T, impacts=False, options={"rtol": rtol, "atol": rtol * 1e-2}))
    jobs.append(Job("k=1e9", {"chi": 0.8, "k": 1e9, "r": 1e10}, T, impacts=False))
    return jobs


def fine_grid(quick: bool) -> list[float]:
    if quick:
        return [0.2, 0.5, 0.7, 0.8, 0.9, 1.0]
    coarse = [round(0.05 * i, 2) for i in range(1, 21)]
    fine = [round(0.72 + 0.02 * i, 2) for i in range(9)]
    return sorted(set(coarse + fine))


def _execute(job: Job) -> Outcome:
    from selfimpact.runtime.integrate import SolverOptions

    model = _model()
    x0 = None
    if job.x0 == "same-energy":
        x0 = same_energy_state(model, model.parameters(job.settings), pv.INITIAL_STATE)
    elif job.x0 is not None:
        x0 = job.x0
    start = time.perf_counter()
    try:
        run = simulate(model, job.settings, t_end=job.t_end, x0=x0, mode=job.mode, impacts=job.impacts,
                       options=SolverOptions(**job.options))
        error = None
    except SimulationError as exc:
        run, error = exc.run, str(exc)
    return Outcome(job, run, error, time.perf_counter() - start)


_MODEL: Model | None = None


def _model() -> Model:
    global _MODEL
    if _MODEL is None:
        _MODEL = Model.load("paper")
    return _MODEL


def run_all(jobs: list[Job], workers: int | None = None, progress=None) -> dict[str, Outcome]:
    """Run every job (in parallel), return outcomes by name. ``progress(done_seconds)``."""
    workers = workers or max(1, min(len(jobs), os.cpu_count() or 1))
    out: dict[str, Outcome] = {}
    done = 0.0
    # longest first, so that the pool is not left waiting on one long run at the end
    order = sorted(jobs, key=_cost, reverse=True)
    if workers == 1:
        for job in order:
            out[job.name] = _execute(job)
            done += job.t_end
            if progress:
                progress(done)
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(_execute, job): job for job in order}
        for fut in as_completed(futures):
            res = fut.result()
            out[res.job.name] = res
            done += res.job.t_end
            if progress:
                progress(done)
    return out


def _cost(job: Job) -> float:
    """Relative CPU cost, for scheduling (measured: chatter below chi 0.75 costs ~3x, rigid ~0.5x)."""
    chatter = 3.0 if job.settings.get("chi", 1) <= 0.75 else 1.0
    return job.t_end * chatter * (0.5 if job.mode == "rigid" else 1.0)


def reproduce(out_dir: str | Path, quick: bool = False, workers: int | None = None, progress=None) -> Path:
    """Run everything, write ``out_dir/REPORT.md``, figures (PNG, with SVG and PDF beside it) and their data
    (CSV/npz). Each file is written whole or not at all (a figure's the same bytes for the same runs), REPORT.md
    last; a file that cannot be written raises ``output.WriteError`` naming it (a folder that cannot take a file,
    before any run)."""
    from . import claims
    from . import figures as paper_figures

    out = output.check_folder(Path(out_dir))      # before the runs, not after them
    jobs = plan(quick)
    start = time.perf_counter()
    outcomes = run_all(jobs, workers, progress)
    wall = time.perf_counter() - start
    model = _model()
    start = time.perf_counter()
    try:
        figures = paper_figures.draw_all(outcomes, model, out, quick)
        rows = claims.judge(outcomes, model, quick)
        post = time.perf_counter() - start
        text = claims.report(outcomes, rows, figures, quick, wall, workers or os.cpu_count() or 1, post)
        claims.write_tables(outcomes, rows, out)
        return output.write_text(out / "REPORT.md", text)     # last: a new REPORT.md means every file is new
    except output.WriteError as exc:
        raise output.WriteError(f"{exc}; the report is incomplete: {out / 'REPORT.md'} was not written by this "
                                "run") from exc
