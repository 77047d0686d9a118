"""``selfimpact sweep SPEC.toml [--scene SCENE] [--scheduler ADDRESS] [--workers N] [--out DIR] [--resume] [--quick]
[--refine N]`` and ``selfimpact sweep show DIR ROW`` (the ``simulate`` command that reproduces a row).

Exit codes: 0 when every run was recorded (failed runs included: they are rows with their error);
2 on bad input (the spec, an option, the output folder or a file in it, the scheduler address), with a message
naming the key or the file, the value and what is allowed, before anything runs; 4 when the dataset or its
figures could not be written after runs were computed (a full disk: the parts written before are whole, rerun
with --resume); 130 when interrupted (what finished is kept: rerun with --resume).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed a positive integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed a positive integer")
    return value


SWEEP_EPILOG = """examples:
  selfimpact sweep chi-scan --quick                    # the paper's chi scan, small, on a local cluster
  selfimpact sweep my-sweep.toml --workers 2 --out runs/sweep
  selfimpact sweep chi-scan --scene leg.toml --out leg-scan    # the same sweep on your own scene file
  selfimpact sweep chi-jump --refine 12                # then bisect where the attractor or impacts per cycle jump
  selfimpact sweep chi-scan --scheduler tcp://10.0.0.5:8786 --resume
  selfimpact sweep show sweep-chi-scan 17              # the simulate command that reproduces row 17"""


def add_parser(subparsers) -> None:
    s = subparsers.add_parser("sweep", help="run a parameter / start sweep on dask into a Parquet dataset",
                              epilog=SWEEP_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("spec", type=Path, help="sweep spec (TOML); shipped: chi-scan, chi-jump, start-map "
                   "(sweep/specs/); or `show DIR ROW`: print the simulate command that reproduces row ROW (its index "
                   "or key) of DIR")
    s.add_argument("rest", nargs="*", help=argparse.SUPPRESS)
    s.add_argument("--scene", metavar="SCENE", help="run the spec on this scene instead: a shipped name, a scene file "
                   "SCENE.toml (generated into the private cache by content) or a generated folder (./DIR)")
    s.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local cluster)")
    s.add_argument("--workers", type=_positive, metavar="N",
                   help="local cluster: N worker processes (default: one per core); with --scheduler: wait "
                        "for N workers")
    s.add_argument("--out", type=Path, metavar="DIR", help="dataset folder (default: sweep-<spec name>[-quick])")
    s.add_argument("--resume", action="store_true", help="run only the points not yet in DIR")
    s.add_argument("--force", action="store_true", help="replace an existing dataset in DIR")
    s.add_argument("--quick", action="store_true", help="the spec's small version: short horizon, few points")
    s.add_argument("--stride", type=_positive, default=1, metavar="K", help="run every K-th point only")
    s.add_argument("--refine", type=int, default=0, metavar="N",
                   help="after the grid, up to N rounds bisecting the intervals of one axis where neighbours differ "
                        "in attractor or in impacts per cycle (default 0: none)")
    s.add_argument("--refine-axis", metavar="NAME", help="the axis to refine (default: chi, else the first swept "
                   "parameter, else the first axis)")
    s.add_argument("--refine-resolution", type=float, default=1e-4, metavar="R",
                   help="stop bisecting an interval at R x the axis' span (default 1e-4)")
    s.add_argument("--refine-jump", type=float, default=3.0, metavar="J",
                   help="a change of at least J in the median impacts per cycle counts (default 3; a change of "
                        "attractor always counts)")
    s.add_argument("--figures-only", action="store_true", help="redraw the figures of DIR, run nothing")
    s.add_argument("--no-figures", action="store_true", help="do not draw figures at the end")
    s.add_argument("--timeout", type=float, default=20.0, metavar="S",
                   help="seconds to wait for the scheduler and its workers, from the first byte (default 20, at "
                        "most 86400)")
    s.set_defaults(func=cmd_sweep)


EXIT_WRITE = 4   # as simulate's: computed, but not (all) written
LOCATED_SHOWN = 12


def _show(args: argparse.Namespace, bad) -> int:
    """``sweep show DIR ROW``: the simulate command of one row, on stdout."""
    from . import dataset, show

    if len(args.rest) != 2:
        return bad(f"sweep show: {len(args.rest)} arguments ({' '.join(args.rest)[:200]!r}); allowed `selfimpact "
                   "sweep show DIR ROW` (a dataset folder and a row's index or key)")
    try:
        print(show.command_line(Path(args.rest[0]), args.rest[1]))
    except (dataset.DatasetError, show.RowError) as exc:
        return bad(f"sweep show: {exc}")
    return 0


def shipped_spec(path: Path) -> Path:
    """A spec path, or the name of a shipped spec (``chi-scan``, ``chi-jump``, ``start-map``)."""
    if path.exists() or path.suffix:
        return path
    from importlib import resources

    shipped = Path(str(resources.files("selfimpact.sweep") / "specs" / f"{path.name}.toml"))
    return shipped if shipped.is_file() else path


def _draw(figures, out: Path) -> None:
    paths = figures.draw(out)
    for stem in dict.fromkeys(p.with_suffix("") for p in paths):
        formats = [p.suffix for p in paths if p.with_suffix("") == stem]
        print(f"wrote {stem}{formats[0]}" + (f" ({', '.join(formats[1:])})" if formats[1:] else ""))


def cmd_sweep(args: argparse.Namespace) -> int:
    def bad(message: str) -> int:
        print(f"selfimpact sweep: error: {message}", file=sys.stderr)
        return 2

    def unwritten(message: str) -> int:
        print(f"selfimpact sweep: error: {message}", file=sys.stderr)
        return EXIT_WRITE

    try:
        from . import cluster, dataset, figures, refine, runner
        from . import spec as spec_mod
    except ImportError as exc:
        return bad(f"{exc.name or exc}: not installed; `selfimpact sweep` needs the sweep extra "
                   "(pip install -e \".[sweep]\")")

    if str(args.spec) == "show" and (args.rest or not args.spec.exists()):
        return _show(args, bad)
    if args.rest:
        return bad(f"unexpected arguments {' '.join(args.rest)[:200]!r} after the spec; allowed one spec, or "
                   "`selfimpact sweep show DIR ROW`")

    if args.resume and args.force:
        return bad("--resume and --force: allowed one of them (--resume keeps the dataset, --force replaces it)")
    cores = os.cpu_count() or 1
    if not args.scheduler and args.workers and args.workers > max(8, 4 * cores):
        return bad(f"--workers {args.workers}: a local cluster of that many processes on {cores} cores; allowed "
                   f"1..{max(8, 4 * cores)} (or --scheduler ADDRESS with workers of its own)")
    try:
        timeout = cluster.check_timeout(args.timeout)
        if args.scheduler:
            cluster.check_address(args.scheduler)
    except cluster.ClusterError as exc:
        return bad(str(exc))
    try:
        sp = spec_mod.load(shipped_spec(args.spec))
    except spec_mod.SpecError as exc:
        return bad(str(exc))
    except (OSError, ValueError) as exc:   # a path the OS refuses to look at (too long, NUL)
        return bad(f"spec {str(args.spec)[:200]!r}: cannot be read ({exc.__class__.__name__}: {exc}); allowed a "
                   "readable TOML file or a shipped spec's name (chi-scan, chi-jump, start-map)")
    try:
        if args.scene is not None:
            sp = sp.with_scene(args.scene)
    except spec_mod.SpecError as exc:
        return bad(str(exc))
    out = args.out or Path(f"sweep-{sp.name}{'-quick' if args.quick else ''}")
    if args.figures_only:
        try:
            dataset.read_meta(out)
            dataset.writable(out, f"--figures-only --out {str(out)!r}")
            _draw(figures, out)
        except dataset.DatasetError as exc:
            return bad(f"--figures-only: {exc}" if not str(exc).startswith("--figures-only") else str(exc))
        except dataset.WriteError as exc:
            return unwritten(str(exc))
        return 0
    try:
        from selfimpact.runtime import Model, SettingError

        try:
            scene_x0 = Model.load(sp.scene).initial_state
        except SettingError as exc:
            return bad(f"scene = {sp.scene!r}: {exc}")
        if sp.continuation is not None and (args.refine or args.stride > 1):
            return bad(f"{'--refine' if args.refine else '--stride'} with [continuation]: a continued run starts "
                       "from its neighbour's end state, so its line runs whole and in order; allowed one of them")
        points = sp.plan(scene_x0, quick=args.quick, stride=args.stride)
        refining = refine.check(sp, points, args.refine, args.refine_axis, args.refine_resolution,
                                args.refine_jump)
        info = runner.meta(sp, len(points), digest=runner.scene_sha256(sp), quick=args.quick, stride=args.stride,
                           x0=sp.x0 if sp.x0 is not None else scene_x0, refine_options=refining)
        names, identities = runner.prepare(sp, points)   # every point checked before a cluster starts
        runner.check_dataset(sp, points, out, identities, runner.schema(names, points), resume=args.resume,
                             force=args.force, info=info)   # and the folder it writes into
        with runner.connect(args.scheduler, args.workers, timeout=timeout) as client:
            outcome = runner.run(sp, points, client, out, resume=args.resume, force=args.force, info=info,
                                 refine_options=refining)
    except (spec_mod.SpecError, dataset.DatasetError, runner.ClusterError) as exc:
        return bad(str(exc))
    except dataset.WriteError as exc:
        return unwritten(f"{exc}")
    except KeyboardInterrupt:
        print(f"\nselfimpact sweep: interrupted; the finished runs are in {out}: rerun with --resume",
              file=sys.stderr)
        return 130
    verdicts = ", ".join(f"{k} {v}" for k, v in sorted(outcome.verdicts.items())) or "none"
    print(f"sweep {sp.name}: {outcome.done} runs in {outcome.wall:.1f} s ({outcome.skipped} were already there), "
          f"{outcome.failed} failed; verdicts: {verdicts}; dataset {out}")
    if refining is not None:
        print(f"refinement on {refining.axis}: {outcome.refined} runs in {outcome.rounds} rounds (down to "
              f"{refining.width:.3g}); {len(outcome.located)} intervals where neighbours differ:")
        for change in outcome.located[:LOCATED_SHOWN]:
            print(f"  {change.describe(refining.axis)}")
        if len(outcome.located) > LOCATED_SHOWN:
            print(f"  ... {len(outcome.located) - LOCATED_SHOWN} more (selfimpact.sweep.refine.changes lists them)")
    if not args.no_figures and outcome.done + outcome.skipped:
        try:
            _draw(figures, out)
        except (dataset.DatasetError, dataset.WriteError) as exc:
            return unwritten(f"the figures could not be drawn: {exc}; the runs are kept in {out} (redraw with "
                             "--figures-only)")
    return 0
