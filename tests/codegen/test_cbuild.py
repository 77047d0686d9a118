"""runtime.cbuild: every function of every shipped C build called through the emitted signatures.

References: the generated CasADi module where the scene has one, else (``embedded``) SymPy lambdify
of the derivation. Norms are those of test_backends: double C against CasADi in
max|a - b| / max(1, max|b|) <= 1e-12 (both evaluate the same CSE'd statements; measured ~1e-16);
against lambdify and for the float build the scale also takes the sum of the terms' magnitudes, the
rounding bound of a sum (near contact the contact terms cancel: k delta ~ 1e3 N m, and in the
Jacobian U'(delta) T ~ r |T| / 2).

The float build gets 1e-5 of that scale. Why: float's unit roundoff is 6e-8, and the longest
dependency chain of a CSE'd output is a few dozen roundings (ode_jac has ~170 operations in all),
a bound of a few 1e-6; on top, the state is rounded to float before both builds see it, but the
parameters enter the float build rounded (k = 1e12 and r = 1e10 are not floats), a relative 6e-8
that the switch r delta can amplify by |d U / d(r delta)| r delta <= 0.45. Measured worst (seed 3):
3e-7 (ode), 1.3e-7 (energy, knee_force). The floor of 1 in the scale (kept from test_backends) makes
the check of small outputs such as M ~ 1e-3 kg m^2 loose; test_contact_data checks M to 8 eps of |M|.
"""

import json
import os
import stat
import subprocess

import numpy as np
import pytest
import sympy as sp

from selfimpact.derive import model, scene
from selfimpact.runtime import cbuild
from selfimpact.runtime.model import Model, SettingError

from .conftest import GENERATED, c_model, load_casadi_module, random_params, random_states, reference

N_STATES = 300
TOL_DOUBLE = 1e-12
TOL_FLOAT = 1e-5


def _manifest(name):
    return json.loads((GENERATED / name / "manifest.json").read_text())


C_BUILDS = [(name, ctype) for name in scene.shipped() for ctype in _manifest(name).get("c_types", [])]


def _states(rng, n, sc):
    """Random states; a third within 1e-9 rad of contact (either side)."""
    return random_states(rng, sc, n)


def _params(sc, rng):
    return random_params(sc, rng)


def _lambdified(spec):
    """(value, scale) of a function from SymPy: scale = max(1, |b|, |b with switches on|, sum |terms|)."""
    bodies = [reference(spec), reference(spec, lambda out: out.replace(sp.tanh, lambda a: sp.Integer(1))),
              reference(spec, lambda out: out.replace(lambda e: e.is_Add,
                                                      lambda e: sp.Add(*[sp.Abs(t) for t in e.args])))]

    def evaluate(*flat):
        value, on, mag = (np.array(b(*flat), dtype=float).ravel() for b in bodies)
        return value, max(1.0, np.max(np.abs(value)), np.max(np.abs(on)), np.max(np.abs(mag)))

    return evaluate


@pytest.mark.parametrize("name, ctype", [pytest.param(n, t, marks=pytest.mark.slow) if n == "leg3" else (n, t)
                                         for n, t in C_BUILDS], ids=[f"{n}-{t}" for n, t in C_BUILDS])
def test_every_c_function_matches_the_reference(name, ctype):   # leg3 (34 s) on demand; arm4 covers chains
    sc = scene.load(name)
    manifest = _manifest(name)
    cm = c_model(name, ctype)
    assert set(cm.functions) == set(manifest["signatures"]["c"])
    specs = {f.name: f for f in model.functions(sc)}
    cas = None
    if scene.Target.CASADI in sc.targets:
        cas = load_casadi_module(GENERATED / name / f"{sc.ident}_casadi.py").build()
    rng = np.random.default_rng(3)
    worst = {}
    for fname, fn in cm.functions.items():
        reference = _lambdified(specs[fname])
        for x in _states(rng, N_STATES if sc.n == 2 else N_STATES // 3, sc):   # a chain's cost ~5x
            given = {"x": x, "xdot": rng.uniform(-1e3, 1e3, 2 * sc.n), "u": rng.uniform(-0.5, 0.5, len(sc.inputs)),
                     "p": _params(sc, rng)}
            args = [given[a["name"]] for a in fn.args]
            if ctype == "float":  # both builds see the same (float) state
                args = [np.float32(a).astype(np.float64) if a is not given["p"] else a for a in args]
            got = fn.raw(*args)
            assert got.shape == (fn.output["size"],)
            if ctype == "double" and cas is not None:
                want_cas = np.array(cas[fname](*args), dtype=float).ravel()
                err = np.max(np.abs(got - want_cas)) / max(1.0, np.max(np.abs(want_cas)))
                tol = TOL_DOUBLE
            else:
                want, scale = reference(*np.concatenate(args))
                err = np.max(np.abs(got - want)) / scale
                tol = TOL_DOUBLE if ctype == "double" else TOL_FLOAT
            worst[fname] = max(worst.get(fname, 0.0), err)
            assert err <= tol, (name, ctype, fname, repr(x), err)
    print(name, ctype, {k: f"{v:.1e}" for k, v in worst.items()})


@pytest.mark.parametrize("name", [n for n, t in C_BUILDS if t == "double"])
def test_convenience_methods_follow_the_signatures(name):
    """ode (with u = 0 where the scene has inputs), jac, energy, contact_torque, and a contact function
    by attribute, for every C scene: the same numbers as the CasADi model (or finite for C-only)."""
    sc = scene.load(name)
    params = _params(sc, np.random.default_rng(1))
    cm = cbuild.CModel(name, params)
    n = sc.n
    # every joint 1e-3 rad past straight, the last link the fastest
    x = np.concatenate([0.3 + 1e-3 * np.arange(n), [1.0] * (n - 1) + [-2.0]])
    xdot = cm.ode(x)
    assert xdot.shape == (2 * n,) and np.all(np.isfinite(xdot)) and np.any(xdot[n:] != 0)
    np.testing.assert_array_equal(xdot[:n], x[n:])
    if scene.Target.CASADI in sc.targets:
        m = Model.load(name)
        args = [x, *([np.zeros(len(sc.inputs))] if sc.inputs else []), params]
        np.testing.assert_allclose(xdot, np.array(m.function("ode")(*args)).ravel(), rtol=1e-13, atol=1e-13)
    if sc.jacobian:
        assert cm.jac(x).shape == (2 * n, 2 * n)
    if "energy" in cm.functions:
        assert np.isfinite(cm.energy(x))
    if "knee_gap" in cm.functions:
        (knee,) = [st for st in sc.stoppers if st.name == "knee"]
        delta, rate = cm.knee_gap(x)
        assert delta == pytest.approx(1e-3 - knee.angle, abs=1e-15)
        assert rate == x[n + 1] - x[n]
        if "contact_torque" in cm.functions and len(sc.stoppers) == 1:
            assert cm.contact_torque(x) == pytest.approx(float(cm.knee_torque(x)[0]), rel=1e-15)
        assert list(cm.knee_direction(x)) == [-1.0, 1.0] + [0.0] * (n - 2)


def test_wrong_arguments_are_refused_with_the_signature():
    cm = c_model("swing", params=np.array([1.0, 10.0, 1e3]))
    with pytest.raises(SettingError, match=r"swing_ode: argument x has 3 entries, expected 4 \(theta1"):
        cm.ode([0.0, 0.0, 0.0])
    with pytest.raises(SettingError, match=r"swing_ode takes 2 arguments besides p \(x, u\), got 1"):
        cm.function("ode")(np.zeros(4))
    with pytest.raises(SettingError, match=r"argument u has 2 entries, expected 1 \(hip\)"):
        cm.ode(np.zeros(4), [1.0, 2.0])
    with pytest.raises(SettingError, match=r"2 parameters given, expected 3 \(c, k, r\)"):
        cbuild.CModel("swing", [1.0, 2.0])
    with pytest.raises(SettingError, match="c_type 'float' is not built; it has double"):
        cbuild.CModel("swing", [1.0, 10.0, 1e3], c_type="float")
    with pytest.raises(SettingError, match="no generated C"):
        cbuild.CModel("stress", np.zeros(11))


def test_build_cache_is_private_and_verified(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setattr(cbuild, "CACHE", folder)
    lib = cbuild.build(GENERATED / "free" / "free.c")
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700 and os.stat(folder).st_uid == os.getuid()
    record = json.loads(lib.with_suffix(".json").read_text())
    assert record["library_sha256"] and record["flags"] == list(cbuild.FLAGS)
    assert cbuild.build(GENERATED / "free" / "free.c") == lib  # reused
    cbuild.CModel("free", _params(scene.load("free"), np.random.default_rng(0)), lib=lib)

    # a changed library is not loaded, and build() replaces it
    data = lib.read_bytes()
    # replaced, not written in place: the library is mapped by the CModel above, and writing into a mapped
    # shared object corrupts the running process (it crashed at interpreter exit, exit code 139)
    tampered = lib.with_name(lib.name + ".tampered")
    tampered.write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    os.replace(tampered, lib)
    with pytest.raises(SettingError, match="not loading it"):
        cbuild.CModel("free", np.zeros(9), lib=lib)
    assert cbuild.build(GENERATED / "free" / "free.c") == lib and lib.read_bytes() == data
    # a record for other flags does not match
    with pytest.raises(SettingError, match="not loading it"):
        cbuild.CModel("free", np.zeros(9), lib=lib, extra=("-O0",))

    os.chmod(folder, 0o755)  # one's own folder with a looser mode is tightened
    cbuild.cache_dir()
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700
    link = tmp_path / "link"
    link.symlink_to(folder)
    monkeypatch.setattr(cbuild, "CACHE", link)
    with pytest.raises(SettingError, match="symbolic link"):
        cbuild.cache_dir()
    if os.getuid() == 0:  # as root, simulate a folder planted by someone else
        other = tmp_path / "other"
        other.mkdir(mode=0o700)
        os.chown(other, 12345, 12345)
        monkeypatch.setattr(cbuild, "CACHE", other)
        with pytest.raises(SettingError, match="owned by uid 12345, not by you"):
            cbuild.cache_dir()


def test_headers_compile_as_cplusplus(tmp_path):
    """extern "C" guards: a C++ file calls the double and float builds of paper compiled as C."""
    import shutil

    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        pytest.skip("no C++ compiler")
    folder = GENERATED / "paper"
    objects = []
    for stem in ("paper", "paper_f32"):
        obj = tmp_path / f"{stem}.o"
        subprocess.run([cbuild.compiler(), "-std=c99", "-c", str(folder / f"{stem}.c"), "-I", str(folder),
                        "-o", str(obj)], check=True, capture_output=True, text=True)
        objects.append(str(obj))
    main = tmp_path / "main.cpp"
    main.write_text('#include "paper.h"\n#include "paper_f32.h"\n#include <cstdio>\nint main() {\n'
                    "  double x[4] = {0.1, 0.2, 1.0, -1.0}, p[3] = {1.0, 1e6, 1e3}, xd[4];\n"
                    "  float xf[4] = {0.1f, 0.2f, 1.0f, -1.0f}, pf[3] = {1.0f, 1e6f, 1e3f}, xdf[4];\n"
                    "  paper_ode(x, p, xd); paper_f32_ode(xf, pf, xdf);\n"
                    '  std::printf("%.9g %.9g\\n", xd[2], (double)xdf[2]);\n  return 0;\n}\n')
    exe = tmp_path / "main"
    subprocess.run([cxx, str(main), *objects, "-I", str(folder), "-o", str(exe), "-lm"], check=True,
                   capture_output=True, text=True)
    double, single = map(float, subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split())
    assert single == pytest.approx(double, rel=1e-5)
