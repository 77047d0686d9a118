"""FMU export of a scene: an FMI 2.0 or 3.0 Co-Simulation FMU around the scene's generated rigid-impact C step.

``selfimpact generate SCENE --fmu OUT.fmu [--fmi-version 3]``; docs/fmu.rst is the user's page. The step
(``<prefix>_step.c/.h``, derive/step.py) is rendered for the scene in memory by the generator (``emit.render``,
the code path of ``generate --out DIR``); its manifest's ``step`` entry names the build, the params struct's
fields, the inputs and the info fields, and this module builds the FMU from those alone, so it follows the
step as it changes:

- the params' defaults are read by compiling and running a probe that calls ``<prefix>_step_params_default``;
  their units, descriptions and documented ranges from the comments of the struct in the step's header;
- ``templates/fmu/fmi2.c.jinja`` or ``fmi3.c.jinja`` (the FMI functions, around the model part ``core.c.jinja``
  they share) and ``modelDescription.xml.jinja`` or ``modelDescription3.xml.jinja`` are rendered;
- the sources are compiled with the machine's C compiler into ``binaries/<platform>/<model>.so``; the zip holds
  the sources under ``sources/`` and is written byte for byte the same for the same inputs (sorted entries, fixed
  times), its guid derived from the scene's input hash and the FMU's own templates.

doStep(t, H) calls the step n = ceil(H / h_max) times with h = H / n (``h_max``: the parameter ``h_max``,
default ``INTERNAL_STEP``), so the run does not depend on the master's communication step beyond that.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import jinja2

#: s: the longest call of the step inside one doStep (the FMU's parameter ``h_max``, its default): the default
#: step of ``simulate --mode rigid --solver cstep``
INTERNAL_STEP = 1e-4
#: the FMI headers shipped beside the templates (Modelica Association, 2-clause BSD licence), by FMI version
HEADERS = {"2": ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
           "3": ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
#: the FMI versions an FMU can be made for (Co-Simulation)
VERSIONS = ("2", "3")
TEMPLATES = Path(__file__).resolve().parent.parent / "templates" / "fmu"
#: the platform folder of the binary: FMI 2.0's name of 64-bit Linux, FMI 3.0's <arch>-linux
PLATFORM = {"2": "linux64", "3": f"{platform.machine() or 'x86_64'}-linux"}
#: a fixed time for every zip entry (the zip format's earliest), so the archive's bytes depend on its contents only
ZIP_TIME = (1980, 1, 1, 0, 0, 0)
#: descriptions of the params fields every step has, for a header that gives none
KNOWN_FIELDS = {
    "resting_speed": "an impact leaving less opening speed, pressed, sticks",
    "contact_tolerance": "a gap within this of zero is on the stopper",
}


class FmuError(Exception):
    """A scene or a build the FMU cannot be made of; the message names what and why."""


@dataclass
class Param:
    name: str
    default: float
    unit: str
    description: str
    low: float | None = None
    low_op: str = ">="
    high: float | None = None
    high_op: str = "<="

    @property
    def range(self) -> str:
        lo = "" if self.low is None else f"{_num(self.low)} {'<=' if self.low_op == '>=' else '<'} "
        hi = "" if self.high is None else f" {'<=' if self.high_op == '<=' else '<'} {_num(self.high)}"
        return f"{lo}{self.name}{hi}"


@dataclass
class StepApi:
    """What the FMU needs of the scene's step: its names, sizes and files (from the manifest's ``step``)."""
    scene: str
    ident: str
    description: str
    input_sha256: str
    version: str
    prefix: str                  # C name prefix of the step: <prefix>(), <prefix>_params, <prefix>_info
    header: str
    source: str
    scalar: str
    nx: int
    inputs: list[str]
    params: list[str]
    info: list[str]
    links: list[str]
    stoppers: list[str]          # the step's stopper order (index i: bit i of info.sticking, info.stopper[k] = i)
    initial_state: list[float]
    t_end: float
    files: dict[str, str] = field(repr=False)

    @property
    def macro(self) -> str:
        return self.prefix.upper()


def step_api(sc) -> StepApi:
    """Render the scene (in memory) and read its step's entry of the manifest; the double build when there is
    one (the FMI Real is a double)."""
    from . import emit

    files = emit.render(sc)
    manifest = json.loads(files["manifest.json"])
    step = manifest.get("step")
    if not step:
        raise FmuError(f"scene {sc.name!r}: has no generated C step (the FMU wraps it); allowed: a scene with the "
                       "C target and stoppers whose step is generated (the manifest's 'step' entry), e.g. paper")
    builds = step["builds"]
    scalar = "double" if "double" in builds else sorted(builds)[0]
    build = builds[scalar]
    params = [p if isinstance(p, str) else p["name"] for p in step["params"]]
    return StepApi(scene=sc.name, ident=sc.ident, description=getattr(sc, "description", "") or "",
                   input_sha256=manifest["input_sha256"], version=emit.tool_version(), prefix=build["prefix"],
                   header=build["header"], source=build["source"], scalar=scalar, nx=int(step["nx"]),
                   inputs=list(step.get("inputs", [])), params=params, info=list(step.get("info", [])),
                   links=list(manifest.get("links", [])), stoppers=list(step.get("stoppers", [])),
                   initial_state=[float(v) for v in manifest["initial_state"]],
                   t_end=float(sc.t_end), files=files)


def _num(v: float) -> str:
    """A float as the shortest text that reads back to it (XML attributes and C literals alike)."""
    if not math.isfinite(v):
        raise FmuError(f"a non-finite value {v!r} cannot be written into the FMU")
    text = repr(float(v))
    return text


_NUMBER = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"


def _field_comment(header: str, scalar: str, name: str) -> str:
    m = re.search(rf"^\s*{scalar}\s+{re.escape(name)}\s*;\s*/\*(.*?)\*/", header, re.MULTILINE | re.DOTALL)
    return " ".join(m.group(1).split()) if m else ""


def _range(comment: str, name: str) -> tuple[float | None, str, float | None, str]:
    """The documented range of a field from its comment (``value`` may stand for its name): ``a <= name <= b``,
    ``name >= a``, ``a < name`` (before a bound that is not a number: the step checks that one)."""
    n = rf"(?:{re.escape(name)}|value)"
    m = re.search(rf"{_NUMBER}\s*(<=|<)\s*{n}\s*(<=|<)\s*{_NUMBER}", comment)
    if m:
        return float(m.group(1)), ">=" if m.group(2) == "<=" else ">", float(m.group(4)), m.group(3)
    m = re.search(rf"\b{n}\s*(>=|>)\s*{_NUMBER}", comment)
    if m:
        return float(m.group(2)), m.group(1), None, "<="
    m = re.search(rf"{_NUMBER}\s*(<=|<)\s*{n}\b", comment)     # a lower bound before a symbolic upper one
    if m:
        return float(m.group(1)), ">=" if m.group(2) == "<=" else ">", None, "<="
    return None, ">=", None, "<="


def _unit_of(name: str, comment: str) -> str:
    m = re.search(r"\[([^\]]*)\]", comment)
    if m:
        return m.group(1).strip()
    from . import symbols

    try:
        return symbols.unit_of(name.replace("_", ".", 1) if "_" in name else name)
    except KeyError:
        try:
            return symbols.unit_of(name)
        except KeyError:
            return ""


def _description(name: str, comment: str) -> str:
    text = re.sub(r"\[[^\]]*\]", "", comment)
    text = re.sub(r"\(default[^)]*\)", "", text)
    text = " ".join(text.split()).strip(" ;,")
    if not text:
        text = KNOWN_FIELDS.get(name, name)
    return text


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise FmuError("no C compiler found (CC, cc, gcc or clang); allowed: a machine with a C compiler on PATH")
    return cc


def _run(cmd: list[str], cwd: Path, what: str) -> str:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuError(f"{what} failed ({' '.join(cmd)}):\n{proc.stderr.strip() or proc.stdout.strip()}")
    return proc.stdout


def _defaults(api: StepApi, cc: str, work: Path) -> list[float]:
    """The params' defaults, as ``<prefix>_params_default`` fills them (a probe compiled and run)."""
    lines = [f'#include <stdio.h>\n#include "{api.header}"\nint main(void)\n{{\n    {api.prefix}_params p;',
             f"    {api.prefix}_params_default(&p);"]
    lines += [f'    printf("%.17g\\n", (double)p.{name});' for name in api.params]
    lines.append("    return 0;\n}\n")
    (work / "probe.c").write_text("\n".join(lines))
    exe = work / "probe"
    _run([cc, "-std=c99", "-O0", "-o", str(exe), "probe.c", api.source, "-lm"], work, "compiling the defaults probe")
    out = _run([str(exe)], work, "running the defaults probe").split()
    if len(out) != len(api.params):
        raise FmuError(f"the defaults probe printed {len(out)} values for {len(api.params)} fields")
    return [float(v) for v in out]


def _params(api: StepApi, defaults: list[float]) -> list[Param]:
    header = api.files[api.header]
    out = []
    for name, value in zip(api.params, defaults, strict=True):
        comment = _field_comment(header, api.scalar, name)
        low, low_op, high, high_op = _range(comment, name)
        out.append(Param(name, value, _unit_of(name, comment), _description(name, comment),
                         low, low_op, high, high_op))
    return out


#: the SI base exponents of the unit symbols the project writes (N m, kg m^2, rad/s, ...)
_BASE = {"kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1}, "N": {"kg": 1, "m": 1, "s": -2},
         "J": {"kg": 1, "m": 2, "s": -2}, "1": {}}


def _base_units(unit: str) -> list[tuple[str, int]] | None:
    """The FMI BaseUnit exponents of a unit text (``N m s/rad``: kg m^2 s^-1 rad^-1); None when unknown."""
    num, _, den = unit.partition("/")
    exps: dict[str, int] = {}
    for part, sign in ((num, 1), (den, -1)):
        for token in part.split():
            sym, _, power = token.partition("^")
            if sym not in _BASE:
                return None
            p = int(power) if power.lstrip("-").isdigit() else 1
            for k, v in _BASE[sym].items():
                exps[k] = exps.get(k, 0) + sign * p * v
    return [(k, v) for k, v in sorted(exps.items()) if v]


def _info_fields(api: StepApi) -> dict[str, bool]:
    """The int fields of the step's info struct, by name: True for one entry per stopper (an array)."""
    header = api.files[api.header]
    m = re.search(rf"typedef struct\s*\{{([^{{}}]*)\}}\s*{re.escape(api.prefix)}_info\s*;", header)
    if not m:
        raise FmuError(f"{api.header}: no typedef struct {{ ... }} {api.prefix}_info; found")
    body = re.sub(r"/\*.*?\*/", "", m.group(1), flags=re.DOTALL)
    return {f.group(1): bool(f.group(2)) for f in re.finditer(r"\bint\s+(\w+)\s*(\[[^\]]*\])?\s*;", body)}


def guid(api: StepApi, version: str = "2") -> str:
    """The FMU's guid (FMI 3.0: its instantiation token): a UUID made of the scene's input hash, the FMI version
    and the FMU's own templates and internal step."""
    h = hashlib.sha256(api.input_sha256.encode() + b"\0" + version.encode())
    for f in sorted(TEMPLATES.glob("*.jinja")):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    h.update(f"{INTERNAL_STEP!r}".encode())
    return "{" + str(uuid.UUID(h.hexdigest()[:32])) + "}"


def _env() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True, autoescape=False)


def variables(api: StepApi, params: list[Param]) -> dict:
    """The template variables of both files: every model variable with its value reference, the C fields."""
    n = api.nx // 2
    links = api.links if len(api.links) == n else [f"link {i + 1}" for i in range(n)]
    real, integer = [], []
    x0 = api.initial_state

    def var(kind, name, vr, description, causality, variability, initial, unit="", start=None, field_=None,
            settable=None, lo=None, hi=None):
        return {"type": kind, "name": name, "vr": vr, "description": description, "causality": causality,
                "variability": variability, "initial": initial, "unit": unit, "start": start,
                "field": field_, "settable": settable, "min": lo, "max": hi}

    for i in range(n):
        real.append(var("Real", f"theta{i + 1}", i, f"absolute angle of the {links[i]} link from the "
                        "downward vertical (state; set it before initialization to start elsewhere)", "output",
                        "continuous", "exact", "rad", _num(x0[i]), f"x[{i}]", "fixed"))
    for i in range(n):
        real.append(var("Real", f"omega{i + 1}", n + i, f"angular rate of the {links[i]} link (state)", "output",
                        "continuous", "exact", "rad/s", _num(x0[n + i]), f"x[{n + i}]", "fixed"))
    real.append(var("Real", "energy", api.nx, "mechanical energy T + V of the rigid model", "output", "continuous",
                    None, "J", None, "energy"))
    vr = api.nx + 1
    for p in params:
        real.append(var("Real", p.name, vr, p.description, "parameter", "fixed", "exact", p.unit if p.unit != "1"
                        else "", _num(p.default), f"p.{p.name}", "fixed",
                        None if p.low is None else _num(p.low), None if p.high is None else _num(p.high)))
        vr += 1
    real.append(var("Real", "h_max", vr, "longest call of the C step inside one doStep: a communication step H "
                    "is done in ceil(H / h_max) equal calls", "parameter", "fixed", "exact", "s",
                    _num(INTERNAL_STEP), "h_max", "fixed"))
    vr += 1
    for i, joint in enumerate(api.inputs):
        real.append(var("Real", f"u_{joint}", vr, f"joint torque at the {joint} joint, held over a communication "
                        "step", "input", "continuous", None, "N.m", "0.0", f"u[{i}]", "input"))
        vr += 1
    info = _info_fields(api)
    if "impacts" not in info:
        raise FmuError(f"{api.header}: {api.prefix}_info has no int field 'impacts' (the FMU counts them)")
    counters, updates = [], []
    # (info field, output, description, adds: the field's count, else 1 for a call that set the flag)
    extra = (("impacts", "impacts", "impacts since the start", True),
             ("separations", "separations", "ends of sticking since the start", True),
             ("capped", "capped_steps", "calls of the step that reached its event cap", False),
             ("projected", "projected_steps", "calls of the step that removed a penetration", False))
    for info_field, name, description, adds in extra:
        if info_field not in info:
            continue
        integer.append(var("Integer", name, len(integer), description, "output", "discrete", None, field_=name))
        if name != "impacts":
            counters.append(name)
        one = f"info.{info_field}[j]" if info[info_field] else f"info.{info_field}"
        inc = f"m->s.{name} += {one if adds else f'({one} ? 1 : 0)'};"
        if info[info_field]:     # one entry per stopper: their sum (a flag: any)
            inc = (f"for (j = 0; j < sizeof info.{info_field} / sizeof info.{info_field}[0]; j++) "
                   + (inc if adds else f"if ({one}) {{ m->s.{name} += 1; break; }}"))
        updates.append(inc)
    header = api.files[api.header]
    stoppers = api.stoppers if len(api.stoppers) > 1 else []
    per_impact = bool(stoppers) and info.get("stopper") is True     # info.stopper[k]: the stopper of impact k
    for i, name in enumerate(stoppers if per_impact else []):
        integer.append(var("Integer", f"impacts_{name}", 0, f"impacts at the {name} stopper since the start",
                       "output", "discrete", None, field_=f"impacts_by[{i}]"))
    if per_impact:
        updates.append("for (j = 0; j < (size_t)info.impacts && j < sizeof info.stopper / sizeof info.stopper[0]; "
                       f"j++) if (info.stopper[j] >= 0 && info.stopper[j] < {len(stoppers)}) "
                       "m->s.impacts_by[info.stopper[j]] += 1;")
    # info.sticking as the locked set, bit i for stopper i (a header that says so)
    bits = bool(stoppers) and info.get("sticking") is False and re.search(
        r"\bint\s+sticking\s*;\s*/\*[^*]*\bbit\b", header) is not None
    booleans = []
    if "sticking" in info:
        booleans.append(var("Boolean", "sticking", 0, "the links are stuck on a stopper (contact state at the end "
                            "of the last step; with several stoppers: on any)", "output", "discrete", None,
                            field_="sticking"))
        one = "info.sticking[j]" if info["sticking"] else "info.sticking"
        set_ = f"if ({one}) m->s.sticking = 1;"
        updates.append(f"for (j = 0; j < sizeof info.sticking / sizeof info.sticking[0]; j++) {set_}"
                       if info["sticking"] else set_)
    for i, name in enumerate(stoppers if bits else []):
        booleans.append(var("Boolean", f"sticking_{name}", 0, f"the {name} stopper is locked (at the end of the "
                            "last step)", "output", "discrete", None, field_=f"sticking_by[{i}]"))
        updates.append(f"m->s.sticking_by[{i}] = (info.sticking >> {i}) & 1;")
    # value references unique over all types (FMI 3.0 requires it; FMI 2.0 allows it)
    for i, v in enumerate(integer + booleans):
        v["vr"] = len(real) + i
    ordered = real + integer + booleans
    for v in ordered:
        v["type3"] = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}[v["type"]]
    outputs = [i + 1 for i, v in enumerate(ordered) if v["causality"] == "output"]
    initial_unknowns = [i + 1 for i, v in enumerate(ordered) if v["causality"] == "output" and v["initial"] is None]
    for v in ordered:
        if v["unit"] == "N m":
            v["unit"] = "N.m"
    units = sorted({v["unit"] for v in ordered if v["unit"]})
    unit_defs = [{"name": u, "base": _base_units(u.replace(".", " "))} for u in units]
    return {"reals": real, "integers": integer, "booleans": booleans, "variables": ordered, "outputs": outputs,
            "initial_unknowns": initial_unknowns, "time_vr": len(ordered),
            "outputs3": [ordered[i - 1]["vr"] for i in outputs],
            "initial_unknowns3": [ordered[i - 1]["vr"] for i in initial_unknowns], "units": unit_defs,
            "counters": counters, "info_updates": updates, "has_sticking": "sticking" in info,
            "nc_by": len(stoppers)}


def render(api: StepApi, params: list[Param], version: str = "2") -> dict[str, str]:
    """Archive path -> text of the FMU's modelDescription.xml and sources (FMI ``version`` "2" or "3")."""
    env = _env()
    model = api.ident
    fmi_c = f"{model}_fmi{version}.c"
    v = variables(api, params)
    header = api.files[api.header]
    common = {
        "model": model, "scene": api.scene, "guid": guid(api, version), "version": api.version,
        "mark": "0x" + re.sub(r"[^0-9a-f]", "", guid(api, version))[:8],
        "input_sha256": api.input_sha256, "nx": api.nx, "nu": len(api.inputs), "S": api.scalar,
        "step": {"prefix": api.prefix, "macro": api.macro, "header": api.header},
        "h_max": {"name": "h_max", "default": _num(INTERNAL_STEP)},
        "x0": [_num(x) for x in api.initial_state],
        "params": [{"name": p.name, "low": None if p.low is None else _num(p.low), "low_op": p.low_op,
                    "high": None if p.high is None else _num(p.high), "high_op": p.high_op, "range": p.range}
                   for p in params],
        "strerror": re.search(rf"\b{re.escape(api.prefix)}_strerror\s*\(", header) is not None,
        "compiled": [fmi_c, api.source],
        "description": (f"scene {api.scene}: rigid-impact model (selfimpact's generated C step {api.prefix}, "
                        f"at most {_num(INTERNAL_STEP)} s per call)" + (f"; {api.description}" if api.description
                                                                        else "")),
        "stop_time": _num(api.t_end), "step_size": _num(1e-3),
        **v,
    }
    md = "modelDescription.xml.jinja" if version == "2" else "modelDescription3.xml.jinja"
    files = {"modelDescription.xml": env.get_template(md).render(**common),
             f"sources/{fmi_c}": env.get_template(f"fmi{version}.c.jinja").render(**common),
             f"sources/{api.header}": header, f"sources/{api.source}": api.files[api.source]}
    if version == "3":
        files["sources/buildDescription.xml"] = env.get_template("buildDescription.xml.jinja").render(**common)
    for h in HEADERS[version]:
        files[f"sources/{h}"] = (TEMPLATES / h).read_text()
    return files


def _compile(files: dict[str, str], model: str, cc: str, work: Path) -> bytes:
    src = work / "sources"
    src.mkdir()
    for name, text in files.items():
        if name.startswith("sources/"):
            (src / name.removeprefix("sources/")).write_text(text)
    compiled = sorted(n.removeprefix("sources/") for n in files if n.endswith(".c"))
    so = work / f"{model}.so"
    _run([cc, "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-I.", "-o", str(so), *compiled, "-lm"],
         src, f"compiling the FMU's sources with {cc}")
    return so.read_bytes()


def archive(files: dict[str, str], binary: bytes, model: str, version: str = "2") -> bytes:
    """The FMU's zip: sorted entries, a fixed time and mode, so equal contents give equal bytes."""
    import io

    entries = {name: text.encode() for name, text in files.items()}
    entries[f"binaries/{PLATFORM[version]}/{model}.so"] = binary
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            z.writestr(info, entries[name])
    return buf.getvalue()


def build(sc, out: Path, cc: str | None = None, version: str = "2") -> Path:
    """Write the FMI ``version`` ("2" or "3") Co-Simulation FMU of a loaded scene to ``out`` (replaced whole:
    written beside it, then renamed)."""
    if version not in VERSIONS:
        raise FmuError(f"--fmi-version {version!r}: allowed {' or '.join(VERSIONS)}")
    if sys.platform != "linux":
        raise FmuError(f"the FMU's binary is built for Linux only (this is {sys.platform})")
    out = Path(out)
    if out.suffix != ".fmu":
        raise FmuError(f"--fmu {str(out)!r}: allowed a file name ending in .fmu")
    if out.is_dir():
        raise FmuError(f"--fmu {str(out)!r}: is a folder; allowed a file name ending in .fmu")
    cc = cc or _compiler()
    api = step_api(sc)
    part = _reserve(out)   # the destination is checked before anything is compiled
    try:
        data = _package(api, cc, version)
        with open(part, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(part, 0o644)
        os.replace(part, out)
    except OSError as exc:
        raise FmuError(f"--fmu {str(out)!r}: could not be written ({exc.strerror or exc}); it is as it was "
                       "before; allowed a file in a folder you can write to") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(part)
    return out


def _reserve(out: Path) -> Path:
    """A new, uniquely named temporary beside ``out`` (never a file of the user's), or FmuError naming --fmu."""
    for folder in (out.parent, *out.parent.parents):
        if folder.exists() and not folder.is_dir():
            raise FmuError(f"--fmu {str(out)!r}: {str(folder)!r} is a file, not a folder; allowed a file in a "
                           "folder you can write to")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, part = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}-", suffix=".part")
        os.close(fd)
    except OSError as exc:
        raise FmuError(f"--fmu {str(out)!r}: its folder {str(out.parent)!r} cannot be written "
                       f"({exc.strerror or exc}); allowed a file in a folder you can write to") from None
    return Path(part)


def _package(api, cc: str, version: str) -> bytes:
    """The FMU's bytes: its defaults probed, its files rendered, its binary compiled, all zipped."""
    with tempfile.TemporaryDirectory(prefix="selfimpact-fmu-") as tmp:
        work = Path(tmp)
        probe = work / "probe"
        probe.mkdir()
        (probe / api.header).write_text(api.files[api.header])
        (probe / api.source).write_text(api.files[api.source])
        params = _params(api, _defaults(api, cc, probe))
        files = render(api, params, version)
        binary = _compile(files, api.ident, cc, work)
        return archive(files, binary, api.ident, version)


def command(args, scenes) -> int:
    """``selfimpact generate SCENE --fmu OUT.fmu``: one scene, nothing else written."""
    from selfimpact.usage import UsageError

    if args.fmu is None:
        raise UsageError(f"--fmi-version {args.fmi_version}: the version of an FMU; allowed only with --fmu OUT.fmu")
    if len(scenes) != 1:
        raise UsageError(f"--fmu {str(args.fmu)!r}: takes exactly one scene ({len(scenes)} given); allowed: "
                         "selfimpact generate SCENE --fmu OUT.fmu")
    if args.check or args.report or args.out is not None:
        given = "--check" if args.check else "--report" if args.report else "--out"
        raise UsageError(f"--fmu with {given}: --fmu writes the FMU only; allowed: --fmu alone")
    from . import printers

    version = str(getattr(args, "fmi_version", None) or "2")
    try:
        path = build(scenes[0], args.fmu, version=version)
    except (FmuError, printers.UnsupportedFunction) as exc:
        raise UsageError(str(exc)) from None
    print(f"{scenes[0].name}: wrote {path} (FMI {version}.0 Co-Simulation, {PLATFORM[version]}, "
          f"h_max = {INTERNAL_STEP:g} s)")
    return 0
