"""Every back end against the others: SymPy lambdify, the generated CasADi module, compiled C.

Norm: for each function and state, max_i |a_i - b_i| / S <= 1e-12 with S = max(1, max_i |b_i|,
max_i |b_on_i|, max_i |b_abs_i|): b_on is the same function with every contact switch forced on
(tanh -> 1) and b_abs the same function with every sum replaced by the sum of its terms' magnitudes.
The switch U = (1 + tanh(r delta))/2 is accurate to ~1e-16 absolutely, not relatively, in its tail;
multiplied by k delta (up to 1e3 N m at k = 1e12) that absolute error is the honest scale of the
contact terms, and b_on measures it. b_abs is the textbook bound for rounding in a sum (eps times the
sum of the magnitudes): near contact the Jacobian adds terms like U'(delta) T_ct ~ r |T_ct| / 2
(4e14 at r = 1e10) that cancel to a result 1e4 times smaller, and two correct evaluation orders then
differ by eps times the terms, not by eps times the result. CasADi and C evaluate the same CSE'd statements and are also
compared with each other in the plain norm S = max(1, max |b|). Measured worst cases go in the note.
"""

import re
import subprocess

import numpy as np
import pytest
import sympy as sp

from selfimpact.derive import model, scene

from .conftest import GENERATED, c_model, gap_allowance, load_casadi_module, random_params, random_states, reference

N_STATES = 1000
TOL = 1e-12


def _states(rng, n, sc):
    """Random states; a third of them within 1e-9 rad of contact (either side)."""
    return random_states(rng, sc, n)


def _params(sc, rng):
    return random_params(sc, rng)


def _relerr(a, b):
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


#: the chain with a foot and inputs takes 44 s here (its symbolic functions lambdified at many states): run on demand;
#: arm4 (four links) and the two-link scenes cover chains and the paper in the default run
SLOW_SCENES = ("leg3",)


@pytest.fixture(scope="module", params=[pytest.param(n, marks=pytest.mark.slow) if n in SLOW_SCENES else n
                                        for n in scene.shipped()])
def backends(request, tmp_path_factory):
    sc = scene.load(request.param)
    specs = {f.name: f for f in model.functions(sc)}
    c = None
    if scene.Target.C in sc.targets:
        c = c_model(sc.name)
    cas = None
    if scene.Target.CASADI in sc.targets:
        cas = load_casadi_module(GENERATED / sc.name / f"{sc.ident}_casadi.py").build()
    return sc, specs, c, cas


def test_backends_agree(backends):
    sc, specs, c, cas = backends
    rng = np.random.default_rng(7)
    # a chain's functions cost ~5x a two-link scene's to evaluate: fewer states (still ~20 near each stopper)
    states = _states(rng, N_STATES if sc.n == 2 else N_STATES // 4, sc)
    nu = len(sc.inputs)
    worst = 0.0
    for name, spec in specs.items():
        # the restitution relation is checked against its derivation in tests/derive and test_chi_free
        if not (set(spec.targets) & {t.value for t in sc.targets}) or spec.name in (
                "restitution", "contact_end", "effective_inertia", "damping_ratio", "damping"):
            continue
        # the reference evaluates the gap first too (numpy, un-CSE'd SymPy expressions otherwise)
        ref = reference(spec)
        ref_on = reference(spec, lambda out: out.replace(sp.tanh, lambda a: sp.Integer(1)))
        ref_abs = reference(spec, lambda out: out.replace(lambda e: e.is_Add,
                                                          lambda e: sp.Add(*[sp.Abs(t) for t in e.args])))
        # the draws as before (per state: u, p, xdot), the reference on every state at once
        draws = [(rng.uniform(-0.5, 0.5, nu), _params(sc, rng), rng.uniform(-10, 10, 2 * sc.n)) for _ in states]
        argv = {"x": states, "u": np.array([d[0] for d in draws]).reshape(len(states), nu),
                "p": np.array([d[1] for d in draws]).reshape(len(states), -1), "xdot": np.array([d[2] for d in draws])}
        columns = [c for a in spec.args for c in argv[a.name].T]
        want_all = np.array(ref(*columns), dtype=float).T                       # (states, outputs)
        scale_all = np.maximum.reduce([np.ones(len(states)), np.max(np.abs(want_all), axis=1),
                                       np.max(np.abs(np.array(ref_on(*columns), dtype=float)), axis=0),
                                       np.max(np.abs(np.array(ref_abs(*columns), dtype=float)), axis=0)])
        # a gap off zero by a stopper's angle is rounded (theta - theta_parent - angle): inside the switch
        # the outputs move with that rounding, however they are evaluated (zero for the paper's phi_s = 0)
        scale_all = scale_all + gap_allowance(ref, spec, columns, sc) / TOL
        for i, x in enumerate(states):
            args = [argv[a.name][i] for a in spec.args]
            p = argv["p"][i]
            want, scale = want_all[i], scale_all[i]
            got_cas = got_c = None
            if cas is not None and name in cas:
                got_cas = np.array(cas[name](*args)).ravel()
                err = np.max(np.abs(got_cas - want)) / scale
                worst = max(worst, err)
                assert err <= TOL, (name, "casadi", i, repr(x), p)
            if c is not None and "c" in spec.targets:
                got_c = c.function(name).raw(*args)
                err = np.max(np.abs(got_c - want)) / scale
                worst = max(worst, err)
                assert err <= TOL, (name, "c", i, repr(x), p)
            if got_cas is not None and got_c is not None:
                assert _relerr(got_c, got_cas) <= TOL, (name, "c vs casadi", i, repr(x), p)
    print(f"{sc.name}: worst relative difference {worst:.2e}")


@pytest.mark.parametrize("name", ["paper"])
def test_restitution_functions_match_derive(name):
    from selfimpact.derive import restitution

    cas = load_casadi_module(GENERATED / name / f"{name}_casadi.py").build()
    for xi in (0.0, 0.01, 0.5, 0.9995, 1.0, 1.0004, 2.0, 30.0):
        assert float(cas["restitution"](xi)) == pytest.approx(restitution.chi_of_xi(xi), rel=1e-14)
    inertia = restitution.inertia_of(scene.load(name).geometry)
    assert float(cas["effective_inertia"].call([])[0]) == pytest.approx(inertia, rel=1e-14)


def test_no_nan_or_inf_in_extreme_ranges(tmp_path):
    """|theta| <= 10 rad, |omega| <= 1e3 rad/s, k up to 1e14, r up to 1e12: every back end finite.
    tanh saturates instead of overflowing (the logistic form would overflow here)."""
    c = c_model("paper")
    cas = load_casadi_module(GENERATED / "paper" / "paper_casadi.py").build()
    rng = np.random.default_rng(11)
    x = np.column_stack([rng.uniform(-10, 10, 2000), rng.uniform(-10, 10, 2000),
                         rng.uniform(-1e3, 1e3, 2000), rng.uniform(-1e3, 1e3, 2000)])
    for xi in x:
        p = np.array([rng.uniform(0, 1e6), 10 ** rng.uniform(2, 14), 10 ** rng.uniform(0, 12)])
        for name in ("ode", "energy", "contact_torque", "ode_jac"):
            assert np.all(np.isfinite(c.function(name).raw(xi, p))), (name, xi, p)
        assert np.all(np.isfinite(np.array(cas["ode"](xi, p))))


def test_c_compiles_with_sanitizers(tmp_path):
    """Once with -fsanitize=address,undefined: a driver made from manifest.json's signatures calls
    every function of every C build (float ones included) of every scene."""
    import json

    from selfimpact.runtime import cbuild

    cc = cbuild.compiler()
    for name in scene.shipped():
        manifest = json.loads((GENERATED / name / "manifest.json").read_text())
        for build in manifest.get("c_builds", {}).values():
            scalar, prefix = build["scalar"], build["prefix"]
            calls = []
            for f, sig in manifest["signatures"]["c"].items():
                decl = [f"{scalar} {a['name']}_{f}[{a['size']}] = {{" + ", ".join(["0.3"] * a["size"]) + "};"
                        for a in sig["args"]]
                (out,) = sig["outputs"]
                decl.append(f"{scalar} out_{f}[{out['size']}];")
                call = f"{prefix}_{f}(" + ", ".join([f"{a['name']}_{f}" for a in sig["args"]] + [f"out_{f}"]) + ");"
                check = f"for (int i = 0; i < {out['size']}; ++i) if (!isfinite(out_{f}[i])) return 1;"
                calls.append("\n".join(decl + [call, check]))
            driver = tmp_path / f"main_{prefix}.c"
            driver.write_text(f'#include <math.h>\n#include "{build["header"]}"\nint main(void) {{\n' +
                              "\n".join(calls) + "\nreturn 0;\n}\n")
            exe = tmp_path / prefix
            subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-g",
                            "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                            f"-I{GENERATED / name}", str(GENERATED / name / build["source"]), str(driver),
                            "-o", str(exe), "-lm"], check=True, capture_output=True, text=True)
            subprocess.run([str(exe)], check=True, capture_output=True, text=True)


def test_emitted_files_follow_the_rules():
    """C99 with only <math.h>, fixed preamble, no dates or absolute paths."""
    for name in scene.shipped():
        for f in (GENERATED / name).iterdir():
            text = f.read_text()
            assert "/work/" not in text and "2026" not in text, f
            if f.suffix in (".c", ".h", ".py"):
                assert "Do not modify" in text.split("\n", 3)[0] + text.split("\n", 3)[2], f
            if f.suffix == ".c":
                includes = [ln for ln in text.splitlines() if ln.startswith("#include")]
                assert includes == ["#include <math.h>", f'#include "{f.stem}.h"'], includes
                assert "malloc" not in text, f
                # file-scope helper functions may be static (the step's); static data (global state) may not
                assert not re.search(r"\bstatic\b[^;{=(]*[;=]", text), f
