"""Command-line verbs that run generated scenes (``simulate``). Imports only the runtime (no SymPy)."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

from selfimpact.choices import LINEAR_SOLVERS, MODES, SOLVERS
from selfimpact.usage import UsageError


def _setting(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"--set {text!r}: allowed NAME=VALUE, e.g. chi=0.8")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--set {text!r}: value {value!r} is not a number") from None
    return name.strip(), number


def _state(text: str) -> list[float]:
    """Comma-separated finite numbers; their count is checked against the scene (``_check_state``)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--x0 {text!r}: allowed comma-separated numbers (every link's angle, "
                                         "then every link's rate: theta1,theta2,omega1,omega2 for two links)") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"--x0 {text!r}: allowed finite numbers (every link's angle, then every "
                                         "link's rate: theta1,theta2,omega1,omega2 for two links)")
    return values


def _check_state(x0: list[float] | None, model) -> None:
    """--x0 has one angle and one rate per link of the scene."""
    if x0 is None or len(x0) == model.nx:
        return
    n = model.nq
    names = "theta1,theta2,omega1,omega2" if n == 2 else f"theta1..theta{n},omega1..omega{n}"
    raise UsageError(f"--x0 {','.join(f'{v:g}' for v in x0)!r}: {len(x0)} numbers; allowed {model.nx} finite "
                     f"numbers {names} for the scene's {n} links ({', '.join(model.links)})")


def _progress_options(parser) -> None:
    parser.add_argument("--progress", dest="progress", action="store_true", default=None,
                        help="force the progress bar (default: when stderr is a terminal)")
    parser.add_argument("--no-progress", dest="progress", action="store_false")


#: exit codes of ``selfimpact simulate``
EXIT_OK, EXIT_SOLVER, EXIT_USAGE, EXIT_CHECK, EXIT_SAVE = 0, 1, 2, 3, 4
SIMULATE_EPILOG = """example:
  selfimpact simulate paper --set chi=0.8 --t-end 5 --x0 -1,-1,0,0 --out runs/chi08.npz --plot
  selfimpact simulate paper --t-end 2 --csv runs/chi08.csv --mat runs/chi08.mat --animate runs/chi08.gif
  selfimpact simulate leg.toml --set chi=0.6 --t-end 2     # your own scene file

exit codes: 0 the run passed its checks (warnings are printed); 1 the integration failed (the partial run
is saved); 2 bad input (nothing is run or written); 3 the run broke a check (a physical law or a numerical
precondition: the numbers are wrong; saved with the verdict); 4 the run could not be written where asked
(the message says where it went instead); 130 / 143 stopped by SIGINT / SIGTERM (the run so far is saved,
marked interrupted)."""


REPRODUCE_EPILOG = """examples:
  selfimpact reproduce                       # the full run into report/ (about 1-2 min on 2 cores)
  selfimpact reproduce --quick --out quick/  # short horizons (about 15 s)"""

BENCH_EPILOG = """examples:
  selfimpact bench --quick                   # a reduced grid into bench-report/ (needs .[bench])
  selfimpact bench --out bench-full/
  selfimpact bench --chain-rigid --quick     # only leg3's rigid mode against scipy DOP853 (a few seconds)"""

STRESS_EPILOG = """examples:
  selfimpact stress --quick                  # 12 representative cases into stress-report/
  selfimpact stress --workers 2 --out stress-full/"""


def add_simulate(sub) -> None:
    s = sub.add_parser("simulate", help="integrate a generated scene, find impacts, analyse, save",
                       epilog=SIMULATE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("scene", help="shipped scene name (generated/<name>/), a scene file SCENE.toml (generated on "
                   "demand into ~/.cache/selfimpact/scenes/) or a generated folder (./DIR)")
    s.add_argument("--set", dest="settings", action="append", type=_setting, default=[], metavar="NAME=VALUE",
                   help="a free parameter of the scene (paper: chi or c, k, r; a chain's stopper: knee.chi, knee.k, "
                   "...; with one stopper also chi, k, ...); repeat for several")
    s.add_argument("--t-end", type=float, help="end time [s] (default: the scene's)")
    s.add_argument("--x0", type=_state, help="initial state theta1,theta2,omega1,omega2 [rad, rad/s] (a chain: "
                   "every link's angle, then every link's rate; default: the scene's); negative values work as they "
                   "are: --x0 -1,-1,0,0")
    s.add_argument("--solver", default="cvodes", choices=SOLVERS,
                   help="integrator: cvodes | idas (compliant), cvodes | cstep (rigid: the generated C step)")
    s.add_argument("--step", type=float, default=1e-4,   # SolverOptions().step (a test holds them equal)
                   help="fixed step of --solver cstep [s]; --dt-out must be a whole multiple of it")
    s.add_argument("--mode", default="compliant", choices=MODES,
                   help="compliant (the scene's contact) or rigid (event-driven Newton impacts)")
    s.add_argument("--rtol", type=float, default=1e-10)
    s.add_argument("--atol", type=float, default=1e-12)
    s.add_argument("--max-step", type=float, default=math.inf, help="largest step [s]")
    s.add_argument("--max-steps", type=int, default=200_000, help="steps allowed per output interval")
    s.add_argument("--max-order", type=int, default=5, help="BDF order limit 1..5")
    s.add_argument("--method", default="bdf", choices=("bdf", "adams"), help="multistep method (adams: cvodes only)")
    s.add_argument("--linear-solver", default="qr", choices=LINEAR_SOLVERS)
    s.add_argument("--dt-out", type=float, default=1e-3, help="output grid spacing [s]")
    s.add_argument("--no-impacts", action="store_true", help="skip measuring each impact")
    s.add_argument("--start-inside", action="store_true",
                   help="let a compliant run start with a stopper compressed (refused otherwise)")
    s.add_argument("--out", type=Path, help="save the run: RUN.npz (arrays and metadata) plus RUN.json (the "
                   "metadata, readable); an existing result is kept unless --force")
    s.add_argument("--force", action="store_true", help="replace an existing --out result or export")
    s.add_argument("--csv", type=Path, metavar="FILE.csv", help="export the samples (t, state, series, with units "
                   "in the header) to FILE.csv and the impacts to FILE_impacts.csv")
    s.add_argument("--mat", type=Path, metavar="FILE.mat",
                   help="export samples and impacts as MATLAB .mat (needs scipy)")
    s.add_argument("--animate", type=Path, metavar="FILE.gif|FILE.mp4",
                   help="animate the links, the stopper and the energy with a time cursor (MP4 needs ffmpeg)")
    s.add_argument("--plot", nargs="?", const=True, default=None, metavar="DIR",
                   help="write PNG figures (into DIR, default: beside --out or the current folder)")
    _progress_options(s)
    s.set_defaults(func=cmd_simulate)


def add_reproduce(sub) -> None:
    r = sub.add_parser("reproduce", help="rerun the paper: figures, tables, and a verdict on each claim",
                       epilog=REPRODUCE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("--out", type=Path, default=Path("report"), help="report folder (default: report/)")
    r.add_argument("--quick", action="store_true", help="short horizons, fewer runs (about a minute)")
    r.add_argument("--workers", type=int, help="parallel runs (default: one per core)")
    _progress_options(r)
    r.set_defaults(func=cmd_reproduce)


def add_bench(sub) -> None:
    b = sub.add_parser("bench", help="work-precision benchmark across integrators, tolerances, k and r",
                       epilog=BENCH_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    b.add_argument("--out", type=Path, default=Path("bench-report"), help="report folder (default: bench-report/)")
    b.add_argument("--quick", action="store_true", help="a reduced grid (about a minute)")
    b.add_argument("--chain-rigid", action="store_true", help="only the rigid mode on leg3 against scipy DOP853 "
                   "with events, and the paper scene's 20 s runs (bench/chain_rigid.py): CHAIN_RIGID.md into --out")
    b.add_argument("--worst-case", action="store_true", help="only the generated float C step's worst case on a "
                   "Cortex-M4F (instructions under qemu-arm over chi x starts x angle magnitudes, host time, stack, "
                   "code; bench/worst_case.py): WORST_CASE.md into --out (--quick: about 20 s per scene)")
    _progress_options(b)
    b.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:

    try:
        import scipy  # noqa: F401
    except ImportError:
        raise UsageError("bench compares against scipy: pip install -e '.[bench]'") from None
    _check_folder(args.out)
    if args.worst_case:
        from selfimpact.bench import worst_case

        try:   # the report's folder before the search (minutes), not after it
            args.out.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=args.out).close()
        except OSError as exc:
            raise UsageError(f"--out {str(args.out)!r}: cannot be written ({exc.strerror or exc}); allowed a folder "
                             "you can write to") from None
        rows = worst_case.run(quick=args.quick)
        width = max(len(r["measure"]) for r in rows)
        lines = [f"{r['measure']:<{width}}  {r['value']}" + ("" if r["goal"] is None else f"  goal {r['goal']}")
                 + ("" if r["met"] is None else ("  met" if r["met"] else "  NOT MET")) for r in rows]
        text = "\n".join(lines)
        print(text)
        from selfimpact.analysis.output import write_text

        title = f"# Worst case of the generated float C step (selfimpact bench --worst-case{' --quick' * args.quick})"
        path = write_text(args.out / "WORST_CASE.md", f"{title}\n\n```\n{text}\n```\n")
        print(f"wrote {path}")
        return 0
    if args.chain_rigid:
        from selfimpact.bench import chain_rigid

        path, text = chain_rigid.run(args.out, quick=args.quick)
        print(text)
        print(f"wrote {path}")
        return 0
    from selfimpact import bench
    from selfimpact.bench.workprecision import Bench
    from selfimpact.runtime.progress import Progress

    bar = Progress(Bench(args.quick).count(), "bench", args.progress)
    path = bench.run(args.out, quick=args.quick, progress=bar)
    bar.close()
    from selfimpact.bench.goals import table

    goals = json.loads((args.out / "results.json").read_text()).get("goals", [])
    print("\n".join(table(goals)))
    print(f"wrote {path}")
    return 0


def add_stress(sub) -> None:
    s = sub.add_parser("stress", help="stiff and extreme cases, each passing or failing with a diagnostic",
                       epilog=STRESS_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("--out", type=Path, default=Path("stress-report"), help="report folder (default: stress-report/)")
    s.add_argument("--quick", action="store_true", help="12 representative cases")
    s.add_argument("--workers", type=int, help="parallel cases (default: one per core)")
    _progress_options(s)
    s.set_defaults(func=cmd_stress)


def cmd_stress(args: argparse.Namespace) -> int:
    import time

    from selfimpact.runtime.progress import Progress
    from selfimpact.stress import suite as stress

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers = {args.workers}: allowed a positive integer")
    _check_folder(args.out)
    todo = stress.cases(args.quick)
    bar = Progress(len(todo), "stress", args.progress)
    t0 = time.perf_counter()
    outcomes = stress.run_all(args.quick, args.workers, bar)
    bar.close()
    args.out.mkdir(parents=True, exist_ok=True)
    text = stress.report(outcomes, args.quick, time.perf_counter() - t0)
    tmp = args.out / ".REPORT.md.tmp"
    tmp.write_text(text)
    tmp.replace(args.out / "REPORT.md")
    n = {k: sum(o.outcome == k for o in outcomes) for k in ("pass", "warn", "fail")}
    print(f"wrote {args.out / 'REPORT.md'}: {len(outcomes)} cases, {n['pass']} pass, {n['warn']} warn, "
          f"{n['fail']} fail")
    return 0


def _check_folder(out: Path) -> None:
    import os


    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {str(out)!r}: exists and is not a folder")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise UsageError(f"--out {str(out)!r}: folder {str(parent)!r} does not exist or is not writable")


def cmd_reproduce(args: argparse.Namespace) -> int:

    from selfimpact.paper import reproduce
    from selfimpact.runtime.progress import Progress

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers = {args.workers}: allowed a positive integer")
    out = args.out
    _check_folder(out)
    jobs = reproduce.plan(args.quick)
    bar = Progress(sum(j.t_end for j in jobs), "reproduce", args.progress)
    path = reproduce.reproduce(out, quick=args.quick, workers=args.workers, progress=bar)
    bar.close()
    text = path.read_text()
    verdicts = next(line for line in text.splitlines() if line.startswith("**Verdicts:**"))
    print(f"wrote {path} ({verdicts.replace('**', '')})")
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from selfimpact import analysis
    from selfimpact.runtime import interrupt, results
    from selfimpact.runtime.integrate import SolverOptions
    from selfimpact.runtime.model import Model, SettingError
    from selfimpact.runtime.progress import Progress
    from selfimpact.runtime.simulate import SimulationError, check_horizon, simulate

    try:
        model = Model.load(args.scene)
        _check_state(args.x0, model)
        settings = {}
        for name, value in args.settings:
            if name in settings:
                raise SettingError(f"--set {name} given twice ({settings[name]!r} and {value!r})")
            settings[name] = value
        options = SolverOptions(solver=args.solver, rtol=args.rtol, atol=args.atol, max_step=args.max_step,
                                max_num_steps=args.max_steps, max_order=args.max_order, method=args.method,
                                linear_solver=args.linear_solver, dt_out=args.dt_out, step=args.step).check()
        t_end = model.t_end if args.t_end is None else args.t_end
        check_horizon(t_end, options.dt_out)
        if args.out is not None:
            _check_out(args.out, args.force)
        plot_folder = _plot_folder(args, model.scene)
        _check_exports(args)
        model.parameters(settings)   # validate before the long part
    except (SettingError, OSError) as exc:
        raise UsageError(str(exc)) from exc
    bar = Progress(t_end, f"{model.scene} {args.mode}", args.progress)
    failed = None
    with interrupt.handle_signals():
        try:
            run = simulate(model, settings, t_end=t_end, x0=args.x0, options=options, mode=args.mode,
                           impacts=not args.no_impacts, start_inside=args.start_inside, progress=bar)
        except SettingError as exc:
            bar.close()
            raise UsageError(str(exc)) from exc
        except SimulationError as exc:
            run, failed = exc.run, exc
        bar.close()
        summary = analysis.summarise_run(run)
        _print_summary(run, summary)
        _print_verdict(run)
        saved = True
        if args.out is not None:
            saved = _save(results, run, args.out, {"summary": summary.as_dict() if summary else None}, args.force)
        saved = _export(run, args) and saved
        if plot_folder is not None:
            from selfimpact.analysis import plots

            try:
                for path in plots.figures(run, plot_folder[0], plot_folder[1], summary):
                    print(f"figure {path}")
            except OSError as exc:
                print(f"selfimpact simulate: error: the figures could not be written: {exc}", file=sys.stderr)
                saved = False
        signal_name = interrupt.requested()
    if run.status == "interrupted" or signal_name:
        name = signal_name or run.trajectory.failure.reason.split()[2]
        print(f"selfimpact simulate: interrupted by {name} at t = {run.trajectory.t[-1]:.9g} s; "
              + ("the run so far is saved, marked interrupted" if args.out and saved else "nothing saved"),
              file=sys.stderr)
        return interrupt.EXIT_CODES.get(name, 130)
    if failed is not None:
        print(f"selfimpact simulate: error: {failed}; kept the run up to t = {run.trajectory.t[-1]:.9g} s",
              file=sys.stderr)
        return EXIT_SOLVER
    if not saved:
        return EXIT_SAVE
    if run.verdict.status == "fail":
        names = ", ".join(sorted({f.check for f in run.verdict.findings if f.severity == "fail"}))
        print(f"selfimpact simulate: the run broke its checks ({names}): its numbers cannot be trusted",
              file=sys.stderr)
        return EXIT_CHECK
    return EXIT_OK


def _save(results, run, out: Path, extra: dict, force: bool) -> bool:
    """Save, or say where the result went instead when the requested place fails."""
    import tempfile

    try:
        npz, side = results.save(run, out, extra, force=force)
        print(f"saved {npz} and {side}")
        return True
    except OSError as exc:
        print(f"selfimpact simulate: error: {exc}", file=sys.stderr)
    folder = Path(tempfile.mkdtemp(prefix="selfimpact-unsaved-"))
    try:
        npz, side = results.save(run, folder / out.name, extra)
        print(f"selfimpact simulate: the run is saved instead as {npz} and {side}", file=sys.stderr)
    except OSError as exc:
        folder.rmdir() if not any(folder.iterdir()) else None
        print(f"selfimpact simulate: error: it could not be saved anywhere ({exc}); it is lost", file=sys.stderr)
    return False


def _plot_folder(args, scene: str) -> tuple[Path, str] | None:
    """Where --plot writes (folder, file stem), checked before the run: the folder exists or its parent does
    (only the folder itself is created), it is writable, and no figure is replaced unless --force."""
    if args.plot is None:
        return None
    from selfimpact.analysis.plots import figure_names
    from selfimpact.runtime.results import OutputError

    folder = Path(args.plot) if args.plot is not True else (args.out.parent if args.out else Path("."))
    stem = args.out.stem if args.out else f"{scene}_{args.mode}"
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--plot {str(folder)!r}: exists and is not a folder")
    base = folder if folder.is_dir() else folder.parent
    if not base.is_dir() or not os.access(base, os.W_OK):
        raise OutputError(f"--plot {str(folder)!r}: {str(base)!r} is not a writable folder (only the last folder "
                          "of the path is created)")
    if not args.force:
        for name in figure_names(stem):
            if (folder / name).exists():
                raise OutputError(f"--plot {str(folder)!r}: {name} exists; add --force to replace it")
    return folder, stem


def _check_exports(args) -> None:
    from selfimpact.analysis import animate, export

    if args.csv is not None:
        export.check_path(args.csv, (".csv",), args.force, "--csv")
    if args.mat is not None:
        export.check_mat(args.mat, args.force, "--mat")
    if args.animate is not None:
        animate.check_animation(args.animate, args.force, "--animate")
    named = [p.resolve() for p in (args.csv, args.mat, args.animate, args.out) if p is not None]
    if len(set(named)) < len(named):
        raise UsageError("--out, --csv, --mat and --animate name the same file: give each its own")


def _export(run, args) -> bool:
    """Write the requested exports; say which could not be written."""
    from selfimpact.analysis import animate, export

    ok = True
    for path, write in ((args.csv, lambda p: export.write_csv(run, p, args.force)),
                        (args.mat, lambda p: (export.write_mat(run, p, args.force),)),
                        (args.animate, lambda p: (animate.animate(run, p, force=args.force),))):
        if path is None:
            continue
        try:
            print("exported " + " and ".join(str(w) for w in write(path)))
        except OSError as exc:
            print(f"selfimpact simulate: error: {exc}", file=sys.stderr)
            ok = False
    return ok


def _print_verdict(run) -> None:
    """Every finding of the run's checks, by name and number; mode switches; the verdict."""
    for f in run.verdict.findings:
        label = {"fail": "check failed", "warn": "warning"}.get(f.severity, f.severity)
        print(f"  {label}: {f.check}: {f.message}")
    if run.switches:
        sticks = run.stick_switches
        hand = run.handovers
        t_stick = sum(p.t1 - p.t0 for p in run.phases if p.mode.endswith("stick"))
        t_rigid = sum(p.t1 - p.t0 for p in run.phases if p.mode.startswith("rigid-"))
        back = not run.phases or not run.phases[-1].mode.startswith("rigid-")
        print(f"  mode switches: {len(sticks)} into sticking ({t_stick:.4g} s locked), {len(hand)} chatter cascades "
              f"handed to the rigid mode ({t_rigid:.4g} s rigid)"
              + (", each back to the compliant model at separation" if back else
                 ", the last still rigid at the end of the run (the links had not separated)"))
    print(f"  checks: {run.verdict.status}")


def _check_out(path: Path, force: bool = False) -> None:
    from selfimpact.runtime.results import OutputError, check_output, sidecar_path

    check_output(path, "--out")
    if not force:
        for existing in (path, sidecar_path(path)):
            if existing.exists():
                raise OutputError(f"--out {str(path)!r}: {str(existing)!r} exists; add --force to replace it, "
                                  "or choose another name")


def _print_summary(run, s) -> None:
    tr = run.trajectory
    v = run.params.values
    given = ", ".join(f"{k} = {val:.6g}" for k, val in run.params.given.items())
    cstep = run.mode == "rigid" and run.options.solver == "cstep"
    engine = run.options.solver if run.mode == "compliant" else f"events, {'C step' if cstep else 'cvodes'}"
    print(f"scene {run.scene}, {run.mode} ({engine}), {given or 'no free parameters'}")
    if "chi" in v and "c" in v:
        print(f"  c = {v['c']:.6g} N m s/rad, chi = {v['chi']:.6g}"
              + (f", nominal impact duration {run.nominal_duration:.4g} s" if run.nominal_duration else ""))
    for spec in run.contact_specs if len(run.contact_specs) > 1 or not run.two_link else ():
        roles = spec.get("parameters", {})
        chi = v.get(f"{spec['name']}.chi")
        damping = (f"chi = {chi:.6g}" if chi is not None else
                   f"c = {v.get(roles.get('c', ''), float('nan')):.6g} N m s/rad")
        print(f"  stopper {spec['name']} ({spec.get('side', 'upper')} limit of the {spec.get('joint_name', '?')} "
              f"joint at {v.get(roles.get('angle', ''), float('nan')):.6g} rad): k = "
              f"{v.get(roles.get('k', ''), float('nan')):.6g} N m/rad, {damping}")
    for name, gap in run.start_projected.items():
        print(f"  start moved onto the {name} stopper: {gap:.3g} rad inside it (within the start tolerance)")
    if cstep:
        print(f"  t = 0 .. {tr.t[-1]:.6g} s in {tr.wall:.2f} s wall: {tr.stats.get('nsteps', 0)} fixed steps of "
              f"{run.options.step:g} s, {tr.stats.get('events', 0)} events, {tr.stats.get('capped', 0)} at the event "
              f"cap, {tr.stats.get('projected', 0)} projected")
    else:
        print(f"  t = 0 .. {tr.t[-1]:.6g} s in {tr.wall:.2f} s wall: {tr.stats.get('nsteps', 0)} steps, "
              f"{tr.stats.get('nfevals', 0)} RHS evaluations, {tr.stats.get('netfails', 0)} error-test failures, "
              f"{tr.stats.get('nncfails', 0)} Newton failures")
    if s is not None:
        print(f"  impacts {s.impacts}, cycles {s.cycles}, mean period (asymptotic zone) {s.mean_period:.4f} s")
        print(f"  energy {s.energy_initial:.8g} -> {s.energy_final:.8g} J, H(end) = {s.momentum_final:.6g} kg m^2/s")
        env, fr = s.envelope, s.frequency
        if env.get("converged"):
            print(f"  eq 22 envelope: A = {env['A']:.5g}, alpha = {env['alpha']:.4g}, beta = {env['beta']:.4g}, "
                  f"R^2 = {env['R2']:.5f}")
        if fr.get("converged"):
            print(f"  eq 23 frequency: B = {fr['B']:.4g}, C = {fr['C']:.4g}, tau = {fr['tau']:.4g}, "
                  f"R^2 = {fr['R2']:.4f}")
    single = [im for im in run.impacts if not im.sustained]
    names = list(dict.fromkeys(im.contact for im in single))
    if single and len(run.contact_specs) <= 1:
        chis = [im.chi for im in single]
        print(f"  measured chi_eff over {len(chis)} impacts: {min(chis):.6f} .. {max(chis):.6f}")
    elif single:
        for name in names:
            chis = [im.chi for im in single if im.contact == name]
            print(f"  {name}: {len(chis)} impacts, measured chi_eff {min(chis):.6f} .. {max(chis):.6f}")
    sustained = len(run.impacts) - len(single)
    if sustained:
        print(f"  {sustained} sustained contacts (links pressed together for > 10 impact durations)")
    if run.unresolved:
        print(f"  {len(run.unresolved)} contact windows could not be re-integrated to measure them, "
              f"first at t = {run.unresolved[0][0]:.6g} s: {run.unresolved[0][2]}")
