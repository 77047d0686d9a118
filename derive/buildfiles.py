"""Build files beside a scene's generated C: ``CMakeLists.txt`` (one static library per C build, for
``add_subdirectory``) and ``<ident>.mk`` (Make variables for a Makefile that ``include``s it).

Both list only what the scene has: its model builds (``c_builds`` of the manifest: double, float) and the
rigid-impact step of each (``step.builds``). Every library is C99, needs only ``<math.h>`` (libm) and puts
the scene's folder on its users' include path. The files hold no absolute path: CMake names the sources
relative to the folder, Make finds the folder from the path it was included by.
"""

from __future__ import annotations

from dataclasses import dataclass

import jinja2

from .scene import Scene

#: the build files' names (the Make snippet's is ``<ident>.mk``)
CMAKE = "CMakeLists.txt"
#: compiler flags every user of the generated C needs: ISO C99 (no GNU extensions; GCC then keeps a * b + c
#: two roundings, as the Python side's builds do, instead of contracting it to a fused multiply-add)
C_STANDARD = "99"
CFLAGS = "-std=c99"
LDLIBS = "-lm"


@dataclass(frozen=True)
class Library:
    """One C build as a library: the CMake target (the C prefix), its files, scalar type and role."""

    target: str
    source: str
    header: str
    scalar: str
    role: str          # "model" or "step"
    macro: str         # the Make variables' prefix (the C macro prefix)


def make_file(scene: Scene) -> str:
    return f"{scene.ident}.mk"


def libraries(c_builds: dict[str, dict[str, str]], step_builds: dict[str, dict[str, str]]) -> list[Library]:
    """The libraries of a scene, models first then steps, each in the manifest's ``c_types`` order (the dicts'
    order). ``c_builds``: the manifest's ``c_builds``; ``step_builds``: its ``step.builds`` (empty without a
    step)."""
    out = []
    for role, builds in (("model", c_builds), ("step", step_builds)):
        for scalar, build in builds.items():
            prefix = build["prefix"]
            out.append(Library(prefix, build["source"], build["header"], scalar, role, prefix.upper()))
    return out


def render(scene: Scene, env: jinja2.Environment, preamble, c_builds: dict, step_builds: dict) -> dict[str, str]:
    """File name -> text of the scene's two build files (none when the scene has no C build)."""
    libs = libraries(c_builds, step_builds)
    if not libs:
        return {}
    variables = {"scene": scene, "ident": scene.ident, "macro": scene.ident.upper(), "libraries": libs,
                 "make_file": make_file(scene), "c_standard": C_STANDARD, "cflags": CFLAGS, "ldlibs": LDLIBS}
    return {name: env.get_template(template).render(preamble=preamble(template, scene), **variables)
            for template, name in (("CMakeLists.txt.jinja", CMAKE), ("scene.mk.jinja", make_file(scene)))}


def describe(scene: Scene, c_builds: dict, step_builds: dict) -> dict:
    """The manifest's ``build_files`` entry: the two files and the CMake targets (= C prefixes) in order."""
    libs = libraries(c_builds, step_builds)
    if not libs:
        return {}
    return {"cmake": CMAKE, "make": make_file(scene), "targets": [lib.target for lib in libs]}
