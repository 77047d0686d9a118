"""The ``selfimpact`` command line. Each verb imports only the stage it needs."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from selfimpact import cli_runtime
from selfimpact.sweep import cli as sweep_cli
from selfimpact.usage import UsageError

#: the exit code of a verb that could not write (or read) a file: simulate's EXIT_SAVE
EXIT_WRITE = cli_runtime.EXIT_SAVE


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

    target = _restitution_target(args)
    k, c, chi, used = _restitution_inputs(args, target["contact"])
    try:
        rep = (restitution.report_at(target["inertia"], k, c=c, chi=chi) if target["inertia"] is not None
               else restitution.report(target["geometry"], k, c=c, chi=chi))
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    where = target["where"]
    if args.json:
        extra = {k_: target[k_] for k_ in ("stopper", "at") if target.get(k_) is not None}
        print(json.dumps({"geometry": where, **extra, "from_scene": used, **rep.as_dict()}, indent=2))
        return 0
    print(f"geometry            {where}")
    if target.get("at"):
        at = ", ".join(f"{v:.6g}" for v in target["at"])
        print(f"stopper             {target['stopper']}, at theta = ({at}) [rad]")
    if used:
        print(f"from the scene      {', '.join(used)} (override with --k, --chi or --c)")
    print(f"effective inertia   I   = {rep.inertia:.6g} kg m^2")
    print(f"stiffness           k   = {rep.k:.6g} N m/rad")
    print(f"damping             c   = {rep.c:.6g} N m s/rad")
    print(f"damping ratio       xi  = {rep.xi:.6g}  ({rep.branch})")
    print(f"restitution         chi = {rep.chi:.6g}")
    print(f"impact duration     dt  = {rep.duration:.6g} s")
    return 0


def _restitution_target(args: argparse.Namespace) -> dict:
    """What --scene, --stopper and --at name: the geometry (two-link format) or the effective inertia at a
    configuration (any chain, or a two-link scene with --at), the description, and the stopper's k, c, chi."""
    chain, stoppers, where, contact, legacy = _scene_geometry(args.scene)
    names = [sp_["name"] for sp_ in stoppers]
    if args.stopper is not None and args.stopper not in names:
        raise UsageError(f"--stopper {args.stopper!r}: {where} has " + (f"the stoppers {', '.join(names)}" if names
                                                                         else "no stopper"))
    if legacy and args.at is None:
        if args.stopper is not None and not names:
            raise UsageError(f"--stopper {args.stopper!r}: {where} has no stopper")
        return {"geometry": chain, "inertia": None, "where": where, "contact": contact,
                "stopper": names[0] if names else None}
    chain_ = chain.chain() if legacy else chain
    if not names:
        raise UsageError(f"{where}: the scene has no stopper; allowed: a scene with a stopper, or no --at")
    name = args.stopper or names[0]
    if args.stopper is None and len(names) > 1:
        raise UsageError(f"--stopper: required, {where} has several stoppers ({', '.join(names)})")
    sp_ = stoppers[names.index(name)]
    n = chain_.n
    q = tuple(args.at) if args.at is not None else tuple(sp_["start"][:n])
    if len(q) != n:
        raise UsageError(f"--at {','.join(f'{v:g}' for v in q)!r}: {len(q)} angles; allowed {n}, theta1..theta{n} "
                         f"[rad] of the scene's links")
    from selfimpact.derive.scene import stopper_direction

    e = stopper_direction(sp_["stopper"], n)
    return {"geometry": None, "inertia": chain_.effective_inertia(e, q), "where": where,
            "contact": sp_["contact"], "stopper": name, "at": list(q)}


def _restitution_inputs(args: argparse.Namespace, contact: dict | None):
    """k and one of c, chi: the options where given, else the scene's (``contact``: its k, c, chi)."""
    if contact is None:
        missing = [o for o, v in (("--k", args.k), ("--chi or --c", args.chi if args.c is None else args.c))
                   if v is None]
        if missing:
            raise UsageError(f"{' and '.join(missing)}: required without --scene (allowed: k > 0 N m/rad, "
                             "0 < chi <= 1 or c >= 0 N m s/rad)")
        return args.k, args.c, args.chi, []
    used = []
    k = args.k
    if k is None:
        if contact.get("k") is None:
            raise UsageError(f"--k: required, the scene has no stopper stiffness ({contact['where']}); "
                             "allowed: k > 0 N m/rad")
        k, used = contact["k"], ["k"]
    c, chi = args.c, args.chi
    if c is None and chi is None:
        if contact.get("chi") is not None:
            chi, used = contact["chi"], [*used, "chi"]
        elif contact.get("c") is not None:
            c, used = contact["c"], [*used, "c"]
        else:
            raise UsageError(f"--chi or --c: required, the scene gives neither ({contact['where']}); "
                             "allowed: 0 < chi <= 1 or c >= 0 N m s/rad")
    return k, c, chi, used


def _cmd_generate(args: argparse.Namespace) -> int:
    import warnings

    from selfimpact.derive import emit, printers, scene

    names = args.scenes or scene.shipped()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", scene.SceneWarning)
        try:
            scenes = [scene.load(_scene_argument(n, scene)) for n in names]  # every scene before writing anything
            roots = [_out_root(args.out, sc, emit) for sc in scenes]
            if not (args.check or args.report or args.fmu):     # those write nothing into generated/
                _check_destinations(names, scenes, roots, emit, scene.SceneError, args.out is not None)
        except scene.SceneError as exc:
            raise UsageError(str(exc)) from exc
        except OSError as exc:    # a folder in the way that cannot be read
            raise UsageError(f"--out {str(args.out or './generated')!r}: cannot read {exc.filename!r} "
                             f"({exc.strerror or exc}); allowed: a folder you can read and write") from None
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if args.fmu is not None or args.fmi_version is not None:     # the scene's FMU only (derive/fmu.py)
        from selfimpact.derive import fmu

        return fmu.command(args, scenes)
    try:
        return _generate(args, scenes, roots, emit)
    except printers.UnsupportedFunction as exc:
        raise UsageError(str(exc)) from exc


def _scene_argument(text: str, scene) -> str:
    """A scene argument as the scene reader takes it: a scene file (``*.toml``, which must exist) or a shipped
    scene's name (a scene name, never a path: ``../x`` would read ``scenes/../x.toml``)."""
    if text.endswith(".toml"):
        if "\0" in text or not Path(text).is_file():
            raise scene.SceneError(f"{text!r}: no such scene file; allowed: a shipped scene name "
                                   f"({', '.join(scene.shipped())}) or a scene file SCENE.toml")
        return text
    if not scene.NAME.fullmatch(text) or text not in scene.shipped():
        raise scene.SceneError(f"{text!r}: no shipped scene of that name; allowed: a shipped scene name "
                               f"({', '.join(scene.shipped())}) or a scene file SCENE.toml")
    return text


def _check_destinations(names, scenes, roots, emit, SceneError, given: bool) -> None:
    """Refuse, before anything is written, an output folder that cannot be made or written, two scenes of one
    call that would write one folder, and a folder in the way that the generator may not replace
    (``emit.check_destination``). ``given``: the roots are --out's."""
    for root in dict.fromkeys(roots):
        made = next(p for p in (root, *root.parents) if p.exists() or p.is_symlink() or p == Path(p.anchor))
        label = f"--out {str(root)!r}" if given else f"{root}/"
        if not made.is_dir():
            raise SceneError(f"{label}: {made} is a file, not a folder; allowed: a folder, or a new one in a folder")
        if not os.access(made, os.W_OK | os.X_OK):
            raise SceneError(f"{label}: {'it' if made == root else made} is not writable; allowed: a folder you "
                             "can write to")
    seen: dict[Path, int] = {}
    for i, (sc, root) in enumerate(zip(scenes, roots)):
        folder = (root / sc.name).resolve()
        if folder in seen:
            j = seen[folder]
            raise SceneError(f"{names[j]} and {names[i]}: both are scene {sc.name!r} and would write "
                             f"{root / sc.name}/ (the second would replace the first); allowed: each scene of one "
                             "call its own name (rename one, or generate them with different --out folders)")
        seen[folder] = i
    for sc, root in zip(scenes, roots):
        emit.check_destination(sc, root)


def _out_root(out: Path | None, sc, emit) -> Path:
    """Where a scene's folder goes: --out, else the toolkit's generated/ for a shipped scene, else
    ./generated beside the user (never into the installed package)."""
    if out is not None:
        if out.exists() and not out.is_dir():
            from selfimpact.derive.scene import SceneError

            raise SceneError(f"--out {str(out)!r}: exists and is not a folder")
        return out
    return emit.GENERATED if sc.shipped else Path("generated")


def _shown(path: Path) -> str:
    """A path as the user can find it: relative to the current folder when inside it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path.resolve())


def _generate(args: argparse.Namespace, scenes, roots, emit) -> int:
    if args.check:
        diffs = [d for sc, root in zip(scenes, roots) for d in emit.stale(sc, root)]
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
    import warnings

    done = []
    for sc, root in zip(scenes, roots):
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                out = emit.write(sc, root)
        except emit.SceneError as exc:    # the folder changed while the scene was rendered
            raise UsageError(str(exc)) from None
        except OSError as exc:     # not bad input (that was refused above): a full disk, a folder gone read-only
            before = f"; written before it: {', '.join(done)}" if done else ""
            print(f"selfimpact generate: error: {root / sc.name}/ could not be written ({exc.strerror or exc}); "
                  f"nothing was changed there{before}; allowed: a folder you can write to, with free space",
                  file=sys.stderr)
            return EXIT_WRITE
        for w in caught:
            print(f"warning: {w.message}", file=sys.stderr)
        done.append(sc.name)
        print(f"{sc.name}: wrote {_shown(out)}{os.sep} in {time.perf_counter() - t0:.1f} s")
    return 0


def _scene_geometry(name: str | None):
    """(geometry or chain, stoppers, description, the first stopper's k/c/chi or None, two-link format) of
    --scene: a shipped name, a scene file or a generated folder (read from its manifest; nothing of it runs).
    Each stopper: {"name", "stopper" (a scene.Stopper), "contact" (its k, c, chi), "start" (the scene's
    initial state)}."""
    from selfimpact.derive import geometry

    if name is None:
        return geometry.paper_geometry(), [], "paper (uniform rods, m = 0.1 kg, l = 0.1 m)", None, True
    from selfimpact.derive import scene

    if not name.endswith(".toml") and ("/" in name or name.startswith(".")):
        return _folder_geometry(Path(name))
    try:
        spec = scene.load(name)
    except scene.SceneError as exc:
        raise UsageError(str(exc)) from exc
    where = f"scene {spec.name}"
    stoppers = [{"name": sp_.name, "stopper": sp_, "start": spec.initial_state,
                 "contact": {"where": where, "k": sp_.k, "c": sp_.c, "chi": sp_.chi}} for sp_ in spec.stoppers]
    first = stoppers[0]["contact"] if stoppers else {"where": where, "k": None, "c": None, "chi": None}
    return (spec.geometry if spec.legacy else spec.chain), stoppers, where, first, spec.legacy


def _folder_geometry(folder: Path):
    from selfimpact.derive import geometry, restitution, scene

    manifest = folder / "manifest.json"
    try:
        data = json.loads(manifest.read_text())
    except OSError as exc:
        raise UsageError(f"--scene {str(folder)!r}: no generated folder ({manifest}: {exc.strerror or exc}); "
                         "allowed: a shipped scene name, a scene file SCENE.toml or a generated folder") from None
    except ValueError as exc:
        raise UsageError(f"--scene {str(folder)!r}: {manifest.name} is not JSON ({exc})") from None

    def bad(key: str, value, allowed: str):
        return UsageError(f"--scene {str(folder)!r}: {manifest.name}: {key} = {value!r}: allowed {allowed}")

    def field(table, key: str, kind, allowed: str, default=None, where: str = ""):
        value = table.get(key, default) if isinstance(table, dict) else None
        if not isinstance(value, kind) or isinstance(value, bool):
            raise bad(where + key, value, allowed)
        return value

    field({"manifest": data}, "manifest", dict, "a JSON object")
    values = {**field(data, "baked", dict, "an object of parameter values"),
              **field(data, "nominal", dict, "an object of parameter values", {})}
    legacy = "phi_s" in values
    n = sum(1 for key in values if key.startswith("l") and key[1:].isdigit())
    contacts = field(data, "contacts", list, "a list of stoppers", [])
    names = field(data, "links", list, f"a list of the {n} links' names", ["upper", "lower"] if legacy else
                  [f"link{j}" for j in range(1, n + 1)])
    if len(names) != n or not all(isinstance(v, str) for v in names):
        raise bad("links", names, f"{n} names (the folder's parameters give {n} links)")
    start = field(data, "initial_state", list, f"{2 * n} numbers", [-1.0] * n + [0.0] * n)
    if len(start) != 2 * n or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in start):
        raise bad("initial_state", start, f"{2 * n} finite numbers (every link's angle, then every link's rate)")
    try:
        links = [geometry.Link(values[f"m{i}"], values[f"l{i}"], values[f"d{i}"], values[f"J{i}"], name=c_name)
                 for i, c_name in enumerate(names, start=1)]
        if legacy:
            geo = geometry.Geometry(*links, gravity=values["g"], stopper_angle=values["phi_s"])
        else:
            geo = geometry.Chain(tuple(links), values["g"])
        geo.check_regular()
        stoppers = []
        for j, ct in enumerate(contacts):
            where = f"contacts[{j}]"
            field({where: ct}, where, dict, "an object describing a stopper")
            name = field(ct, "name", str, "a stopper's name", where=f"{where}.")
            if not scene.PART_NAME.fullmatch(name):
                raise bad(f"{where}.name", name, "a stopper's name (a letter, then letters, digits and _)")
            joint = field(ct, "joint", int, f"a joint index 0 .. {n - 1}", 1, where=f"{where}.")
            if not (0 <= joint < n) or (legacy and joint != 1):
                raise bad(f"{where}.joint", joint, "1 (the knee)" if legacy else f"a joint index 0 .. {n - 1}")
            side = field(ct, "side", str, "'upper' or 'lower'", "upper", where=f"{where}.")
            if side not in ("upper", "lower"):
                raise bad(f"{where}.side", side, "'upper' or 'lower'")
            roles = field(ct, "parameters", dict, "an object of role -> parameter name",
                          {"angle": "phi_s", "k": "k", "c": "c", "r": "r"}, where=f"{where}.")
            chi = values.get(f"{name}.chi", values.get("chi") if legacy else None)
            if chi is None and roles.get("xi") in values:          # a chain's baked chi is stored as its xi
                chi = restitution.chi_of_xi(float(values[roles["xi"]]))
            c = values.get(roles.get("c", ""), None)
            sp_ = scene.Stopper(name, joint, side, float(values.get(roles.get("angle", ""), 0.0)),
                                float(values.get(roles.get("k", ""), 1e12)), c, chi,
                                float(values.get(roles.get("r", ""), 1e10)))
            stoppers.append({"name": name, "stopper": sp_, "start": tuple(start),
                             "contact": {"where": f"generated folder {folder}", "k": sp_.k,
                                         "chi": chi, "c": None if chi is not None else c}})
    except (ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"--scene {str(folder)!r}: {manifest.name} does not describe a geometry ({exc})") from None
    where = f"scene {data.get('scene', folder.name)} (generated folder {folder})"
    first = stoppers[0]["contact"] if stoppers else {"where": where, "k": None, "c": None, "chi": None}
    return geo, stoppers, where, first, legacy


def _angles(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed comma-separated angles [rad]") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: allowed finite angles [rad]")
    return values


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


DERIVE_EPILOG = """examples:
  selfimpact derive            # print M(q) and h(q, v) for general links
  selfimpact derive --check    # compare with the paper's eqs 1-3, 5-21, 26-33; exit 1 on a mismatch"""

GENERATE_EPILOG = """examples:
  selfimpact generate                          # every shipped scene, into the toolkit's generated/
  selfimpact generate --check                  # exit 1 with a diff when generated/ is stale (CI)
  selfimpact generate leg.toml                 # your scene: writes ./generated/leg/
  selfimpact generate leg.toml --out models/   # writes models/leg/

DIR/<scene>/ is written only when it is new, empty, or a folder generate made for that scene (its
manifest.json lists every file in it); anything else is refused by name, and no file of yours is deleted.
The new folder is staged beside the old one and swapped in whole. A scene file's folder never replaces a
shipped scene's (a scene named 'paper' needs --out or another name). simulate and restitution also take
the scene file itself (generated on demand into a private per-user cache, ~/.cache/selfimpact/scenes/<key>/)."""

RESTITUTION_EPILOG = """examples:
  selfimpact restitution --k 1e12 --chi 0.8              # the paper's geometry
  selfimpact restitution --scene leg.toml                # the scene's geometry, k and chi (or c)
  selfimpact restitution --scene paper --k 1e9 --json    # override the scene's k
  selfimpact restitution --scene leg3 --stopper knee --at -0.6,-0.6,0.97   # a chain's stopper at a configuration

A chain's effective inertia I = 1/(e^T M(q)^-1 e) depends on the configuration (for N >= 3 links, or a hip
stopper): the restitution relation holds per impact at the configuration where it happens."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="selfimpact", description=__doc__)
    sub = p.add_subparsers(dest="verb", required=True)

    d = sub.add_parser("derive", help="derive the equations; --check compares them with the paper",
                       epilog=DERIVE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    d.add_argument("--check", action="store_true", help="print the check table, exit 1 on a mismatch")
    d.set_defaults(func=_cmd_derive)

    gen = sub.add_parser("generate", help="emit CasADi and C code for scenes into generated/",
                         epilog=GENERATE_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    gen.add_argument("scenes", nargs="*", help="shipped scene names or scene files SCENE.toml (default: every "
                     "shipped scene)")
    gen.add_argument("--out", type=Path, metavar="DIR", help="write DIR/<scene>/ (default: the toolkit's "
                     "generated/ for a shipped scene, ./generated/ for a scene file)")
    mode = gen.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="fail with a diff when generated/ is stale")
    mode.add_argument("--report", action="store_true", help="print per-scene operation counts")
    gen.add_argument("--fmu", type=Path, metavar="OUT.fmu", help="write the scene's Co-Simulation FMU (its "
                     "rigid-impact C step, compiled for Linux) to OUT.fmu, nothing else")
    gen.add_argument("--fmi-version", choices=("2", "3"), help="FMI version of --fmu (default: 2)")
    gen.set_defaults(func=_cmd_generate)

    r = sub.add_parser("restitution", help="I_eff, xi, c, chi and impact duration for a geometry",
                       epilog=RESTITUTION_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("--scene", help="shipped scene name, scene file SCENE.toml or generated folder (./DIR); its "
                   "k and chi or c are used unless given (default: the paper's geometry)")
    r.add_argument("--k", type=_finite, help="stopper stiffness [N m/rad] (default: the scene's)")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--chi", type=_finite, help="target coefficient of restitution, 0 < chi <= 1 (default: the "
                   "scene's)")
    g.add_argument("--c", type=_finite, help="damping coefficient [N m s/rad], >= 0 (default: the scene's)")
    r.add_argument("--stopper", help="the stopper of a scene with several (default: its only one)")
    r.add_argument("--at", type=_angles, metavar="THETA1,THETA2,...",
                   help="the configuration [rad] (every link's angle) at which a chain's stopper's effective inertia "
                   "is taken (default: the scene's start; a two-link knee: on the stopper, eq 20)")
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
    except OSError as exc:    # a file that could not be written (a full disk, a read-only folder) or read
        print(f"selfimpact {args.verb}: error: {exc}", file=sys.stderr)
        return EXIT_WRITE


def entry() -> None:
    try:
        sys.exit(main())
    except KeyboardInterrupt:     # Ctrl-C before a verb installs its own handling (imports, loading)
        print("selfimpact: interrupted", file=sys.stderr)
        sys.exit(130)


if __name__ == "__main__":
    entry()
