"""The ``selfimpact`` command line. Each verb imports only the stage it needs."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from selfimpact import cli_runtime
from selfimpact.sweep import cli as sweep_cli
from selfimpact.usage import UsageError


def _cmd_derive(args: argparse.Namespace) -> int:
    from selfimpact.derive import check

    if not args.check:
        from selfimpact.derive import lagrange

        t0 = time.perf_counter()
        eom = lagrange.double_pendulum()
        print("Mass-matrix form M(q) a + h(q, v) = Q, general links (d: COM distance, J: COM inertia):")
        print(f"M = {eom.mass_matrix}")
        print(f"h = {eom.bias}")
        print(f"derived in {time.perf_counter() - t0:.2f} s")
        return 0
    t0 = time.perf_counter()
    rows = check.check_all()
    print(check.format_table(rows))
    print("\n" + check.summary(rows, time.perf_counter() - t0))
    return 0 if all(r.ok for r in rows) else 1


def _cmd_restitution(args: argparse.Namespace) -> int:
    from selfimpact.derive import restitution

    geometry, where = _scene_geometry(args.scene)
    try:
        rep = restitution.report(geometry, args.k, c=args.c, chi=args.chi)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    if args.json:
        print(json.dumps({"geometry": where, **rep.as_dict()}, indent=2))
        return 0
    print(f"geometry            {where}")
    print(f"effective inertia   I   = {rep.inertia:.6g} kg m^2")
    print(f"stiffness           k   = {rep.k:.6g} N m/rad")
    print(f"damping             c   = {rep.c:.6g} N m s/rad")
    print(f"damping ratio       xi  = {rep.xi:.6g}  ({rep.branch})")
    print(f"restitution         chi = {rep.chi:.6g}")
    print(f"impact duration     dt  = {rep.duration:.6g} s")
    return 0


def _cmd_generate(args: argparse.Namespace) -> int:
    import warnings

    from selfimpact.derive import emit, scene

    names = args.scenes or scene.shipped()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", scene.SceneWarning)
        try:
            scenes = [scene.load(n) for n in names]  # validate every scene before writing anything
        except scene.SceneError as exc:
            raise UsageError(str(exc)) from exc
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if args.check:
        diffs = [d for sc in scenes for d in emit.stale(sc)]
        if diffs:
            sys.stdout.write("".join(diffs))
            print(f"generated/ is stale for {len(diffs)} file(s); run `selfimpact generate` and commit",
                  file=sys.stderr)
            return 1
        print(f"generated/ is up to date for {len(scenes)} scene(s): {', '.join(s.name for s in scenes)}")
        return 0
    if args.report:
        counts = {sc.name: emit.operation_counts(sc) for sc in scenes}
        funcs = sorted({f for c in counts.values() for t in c.values() for f in t})
        print(f"{'scene':<14} {'target':<7} " + " ".join(f"{f:>17}" for f in funcs))
        for name, by_target in counts.items():
            for target, ops in by_target.items():
                cells = " ".join(f"{ops.get(f, '-'):>17}" for f in funcs)
                print(f"{name:<14} {target:<7} {cells}")
        print("\n(operation counts after CSE, SymPy count_ops; '-': not emitted for that scene)")
        return 0
    for sc in scenes:
        t0 = time.perf_counter()
        out = emit.write(sc)
        print(f"{sc.name}: wrote {out.relative_to(emit.ROOT)}/ in {time.perf_counter() - t0:.1f} s")
    return 0


def _scene_geometry(name: str | None):
    from selfimpact.derive import geometry

    if name is None:
        return geometry.paper_geometry(), "paper (uniform rods, m = 0.1 kg, l = 0.1 m)"
    from selfimpact.derive import scene

    try:
        spec = scene.load(name)
    except scene.SceneError as exc:
        raise UsageError(str(exc)) from exc
    return spec.geometry, f"scene {spec.name}"


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="selfimpact", description=__doc__)
    sub = p.add_subparsers(dest="verb", required=True)

    d = sub.add_parser("derive", help="derive the equations; --check compares them with the paper")
    d.add_argument("--check", action="store_true", help="print the check table, exit 1 on a mismatch")
    d.set_defaults(func=_cmd_derive)

    gen = sub.add_parser("generate", help="emit CasADi and C code for scenes into generated/")
    gen.add_argument("scenes", nargs="*", help="scene names or TOML paths (default: every shipped scene)")
    mode = gen.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="fail with a diff when generated/ is stale")
    mode.add_argument("--report", action="store_true", help="print per-scene operation counts")
    gen.set_defaults(func=_cmd_generate)

    r = sub.add_parser("restitution", help="I_eff, xi, c, chi and impact duration for a geometry")
    r.add_argument("--scene", help="scene name or TOML path (default: the paper's geometry)")
    r.add_argument("--k", type=_finite, required=True, help="stopper stiffness [N m/rad]")
    g = r.add_mutually_exclusive_group(required=True)
    g.add_argument("--chi", type=_finite, help="target coefficient of restitution, 0 < chi <= 1")
    g.add_argument("--c", type=_finite, help="damping coefficient [N m s/rad], >= 0")
    r.add_argument("--json", action="store_true", help="print JSON")
    r.set_defaults(func=_cmd_restitution)

    cli_runtime.add_simulate(sub)
    cli_runtime.add_reproduce(sub)
    cli_runtime.add_bench(sub)
    cli_runtime.add_stress(sub)
    sweep_cli.add_parser(sub)
    return p


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string, in every verb, that takes a value."""
    out = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                out |= _value_options(sub)
        elif action.option_strings and action.nargs != 0:
            out |= set(action.option_strings)
    return out


def _numeric(text: str) -> bool:
    """Whether a token is a number (or a list of numbers, as --x0 takes): not an option."""
    try:
        [float(v) for v in text.split(",")]
    except ValueError:
        return False
    return True


def _join_negative_values(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``--x0 -1,-1,0,0`` -> ``--x0=-1,-1,0,0`` (and ``--dt-out -1e-3`` likewise), so that a value starting
    with a minus sign reaches the option (argparse would take it for an option, and say "expected one
    argument") and is then judged by the option itself."""
    takes = _value_options(parser)
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in takes and i + 1 < len(argv) and argv[i + 1][:1] == "-" and _numeric(argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(list(sys.argv[1:] if argv is None else argv), parser))
    try:
        return args.func(args)
    except UsageError as exc:
        print(f"selfimpact {args.verb}: error: {exc}", file=sys.stderr)
        return 2


def entry() -> None:
    try:
        sys.exit(main())
    except KeyboardInterrupt:     # Ctrl-C before a verb installs its own handling (imports, loading)
        print("selfimpact: interrupted", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    entry()
