"""The FMU export (derive/fmu.py, ``selfimpact generate SCENE --fmu OUT.fmu``): an FMI 2.0 Co-Simulation FMU of the
scene's rigid-impact C step, checked with FMPy against ``selfimpact simulate SCENE --mode rigid``.

Each FMU is built once per module (about 3 s: the scene rendered in memory, a defaults probe, one compile).
"""

from __future__ import annotations

import ctypes
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from selfimpact import cli  # noqa: E402
from selfimpact.derive import fmu, scene  # noqa: E402

#: J: the FMU (fixed-step RK4 at h_max = 1e-4 s, events located on the step's cubic) against the event-driven
#: CVODES reference (rtol 1e-10) on the paper's scene. Measured: 5e-12 J at 2 s, 6e-10 J at 20 s. The energy
#: is ~0.1 J and each impact at chi = 0.8 removes ~1e-3 J, so a wrong restitution, a missed or a doubled
#: impact is 1e3 times above the tolerance, while the integrators' own errors are 1e3 times below it.
ENERGY_TOL = 1e-6
T_SHORT = 2.0    # s: 13 impacts at chi = 0.8, 14 at chi = 0.9, the knee never stuck


def _build(tmp_path_factory, name: str, version: str = "2") -> Path:
    try:
        return fmu.build(scene.load(name), tmp_path_factory.mktemp(f"fmu-{name}") / f"{name}.fmu", version=version)
    except fmu.FmuError as exc:
        if "has no generated C step" in str(exc):
            pytest.skip(f"{name}: no C step yet ({exc})")
        raise


@pytest.fixture(scope="module")
def paper_fmu(tmp_path_factory) -> Path:
    return _build(tmp_path_factory, "paper")


@pytest.fixture(scope="module")
def swing_fmu(tmp_path_factory) -> Path:
    return _build(tmp_path_factory, "swing")


@pytest.fixture(scope="module")
def paper_fmu3(tmp_path_factory) -> Path:
    return _build(tmp_path_factory, "paper", "3")


def _reference(tmp_path: Path, name: str, t_end: float, *settings: str, solver: tuple[str, ...] = ()) -> dict:
    """``selfimpact simulate NAME --mode rigid`` through the CLI, saved and read back: the last state and energy,
    the impact count. ``solver``: more options (``--solver cstep``)."""
    out = tmp_path / f"{name}.npz"
    argv = ["simulate", name, "--mode", "rigid", "--t-end", repr(t_end), "--out", str(out), *solver]
    for s in settings:
        argv += ["--set", s]
    assert cli.main(argv) == 0
    with np.load(out) as d:
        return {"energy": float(d["series_energy"][-1]), "x": d["x"][-1].copy(), "impacts": len(d["impact_t"]),
                "contacts": [str(c) for c in d["impact_contact"]]}


def _run(path: Path, t_end: float, interval: float = 1e-3, **start) -> np.ndarray:
    return simulate_fmu(str(path), stop_time=t_end, output_interval=interval, start_values=start)


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as z:
        return {n: z.read(n) for n in z.namelist()}


def test_fmpy_validates_both(paper_fmu, swing_fmu):
    assert validate_fmu(str(paper_fmu)) == []
    assert validate_fmu(str(swing_fmu)) == []


def test_layout_and_variables(paper_fmu):
    members = _members(paper_fmu)
    manifest = json.loads(fmu.step_api(scene.load("paper")).files["manifest.json"])
    step = manifest["step"]["builds"]["double"]
    assert {"modelDescription.xml", "binaries/linux64/paper.so", "sources/paper_fmi2.c",
            f"sources/{step['source']}", f"sources/{step['header']}", "sources/fmi2Functions.h"} <= set(members)
    md = read_model_description(str(paper_fmu))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "paper"
    assert md.guid == fmu.guid(fmu.step_api(scene.load("paper")))
    by = {v.name: v for v in md.modelVariables}
    for i, (theta, omega) in enumerate(zip(["theta1", "theta2"], ["omega1", "omega2"])):
        assert (by[theta].causality, by[theta].unit, float(by[theta].start)) == ("output", "rad",
                                                                                 manifest["initial_state"][i])
        assert (by[omega].causality, by[omega].unit) == ("output", "rad/s")
    assert (by["energy"].causality, by["energy"].unit) == ("output", "J")
    assert by["impacts"].type == "Integer" and by["sticking"].type == "Boolean"
    # every params field of the step is a parameter, in the manifest's order, with the step's default
    params = [p if isinstance(p, str) else p["name"] for p in manifest["step"]["params"]]
    assert [v.name for v in md.modelVariables if v.causality == "parameter"] == [*params, "h_max"]
    assert float(by["chi"].start) == manifest["nominal"]["chi"] == 0.8
    assert (float(by["chi"].min), float(by["chi"].max)) == (0.0, 1.0)
    assert float(by["h_max"].start) == fmu.INTERNAL_STEP
    assert all(v.description for v in md.modelVariables)
    assert not [v for v in md.modelVariables if v.causality == "input"]     # the paper's scene is passive


def test_inputs_are_the_scenes_joint_torques(swing_fmu):
    md = read_model_description(str(swing_fmu))
    inputs = [(v.name, v.unit, v.start) for v in md.modelVariables if v.causality == "input"]
    assert inputs == [(f"u_{j}", "N.m", "0.0") for j in scene.load("swing").inputs] == [("u_hip", "N.m", "0.0")]


def _state(r: np.ndarray, n: int) -> np.ndarray:
    return np.array([r[f"theta{i + 1}"][-1] for i in range(n)] + [r[f"omega{i + 1}"][-1] for i in range(n)])


@pytest.fixture(scope="module")
def leg3_fmu(tmp_path_factory) -> Path:
    return _build(tmp_path_factory, "leg3")


#: (scene, horizon [s], impacts): leg3 up to 1 s, before its knee chatters onto the stopper at ~1.4 s (there the
#: count of the last impacts below resolution differs between the event-driven reference and the fixed-step C
#: step: 53 and 55 at 2 s, the energy still within 4e-8 J; the C step through the CLI counts 55 as the FMU)
EVENT_DRIVEN = [("paper", T_SHORT, 13), ("leg3", 1.0, 8)]


@pytest.mark.parametrize(("name", "t_end", "impacts"), EVENT_DRIVEN, ids=[c[0] for c in EVENT_DRIVEN])
def test_matches_the_rigid_cli(request, tmp_path, name, t_end, impacts):
    path = request.getfixturevalue(f"{name}_fmu")
    ref = _reference(tmp_path, name, t_end)
    r = _run(path, t_end)
    assert r["time"][-1] == pytest.approx(t_end, abs=1e-12)
    assert r["impacts"][-1] == ref["impacts"] == impacts
    assert abs(r["energy"][-1] - ref["energy"]) < ENERGY_TOL
    # rad, rad/s: the states after the impacts (their measured difference: 1e-8 and below)
    np.testing.assert_allclose(_state(r, len(ref["x"]) // 2), ref["x"], atol=1e-6)


@pytest.mark.parametrize("name", ["paper", "leg3"])
def test_is_the_cli_c_step(request, tmp_path, name):
    """The FMU runs the same C step as ``simulate --mode rigid --solver cstep --step 1e-4``: the same impacts,
    the chatter included, and the same end state up to the rounding of H / n (measured: 4e-14 rad/s, 7e-15 J)."""
    path = request.getfixturevalue(f"{name}_fmu")
    ref = _reference(tmp_path, name, T_SHORT, solver=("--solver", "cstep", "--step", repr(fmu.INTERNAL_STEP)))
    r = _run(path, T_SHORT)
    assert r["impacts"][-1] == ref["impacts"]
    assert abs(r["energy"][-1] - ref["energy"]) < 1e-9
    np.testing.assert_allclose(_state(r, len(ref["x"]) // 2), ref["x"], atol=1e-8)
    if name == "leg3":    # several stoppers: the impacts and the locked set per stopper, in the step's order
        stoppers = [s.name for s in scene.load("leg3").stoppers]
        counts = {s: int(r[f"impacts_{s}"][-1]) for s in stoppers}
        assert counts == {s: ref["contacts"].count(s) for s in stoppers}
        assert counts == {"hip_flexion": 0, "knee": 4, "ankle_dorsi": 0, "ankle_plantar": 51}   # measured
        # the foot ends locked on its plantarflexion stopper, as the run's 51 impacts there end
        assert [bool(r[f"sticking_{s}"][-1]) for s in stoppers] == [False, False, False, True]
        assert bool(r["sticking"][-1])


def test_chi_set_through_fmpy_changes_the_run_as_the_cli(paper_fmu, tmp_path):
    ref = _reference(tmp_path, "paper", T_SHORT, "chi=0.9")
    nominal = _run(paper_fmu, T_SHORT)
    r = _run(paper_fmu, T_SHORT, chi=0.9)
    assert r["impacts"][-1] == ref["impacts"] == 14
    assert abs(r["energy"][-1] - ref["energy"]) < ENERGY_TOL
    assert abs(r["energy"][-1] - nominal["energy"][-1]) > 1e-3     # 6.7e-3 J: chi = 0.9 keeps more energy


def test_an_invalid_chi_is_an_error_not_a_run(paper_fmu):
    messages = []
    with pytest.raises(Exception, match="fmi2ExitInitializationMode failed"):
        simulate_fmu(str(paper_fmu), stop_time=0.1, start_values={"chi": 2.0},
                     logger=lambda env, name, status, category, message: messages.append((status, message)))
    # 3: fmi2Error; the range from the step header's comment (or, were it not stated there, the step's own check)
    errors = [m.decode() for s, m in messages if s == 3]
    assert errors == ["chi = 2: outside its range 0.0 <= chi <= 1.0"] or (
        len(errors) == 1 and "refused by the step (code -5" in errors[0]), errors


def test_a_start_inside_the_stopper_is_refused_by_the_step(paper_fmu):
    messages = []
    # theta2 - theta1 = 0.1 rad puts the knee 0.1 rad into its stopper (-0.1 rad is open), far beyond the step's
    # projection limit
    with pytest.raises(Exception, match="fmi2ExitInitializationMode failed"):
        simulate_fmu(str(paper_fmu), stop_time=0.1, start_values={"theta1": -1.0, "theta2": -0.9},
                     logger=lambda env, name, status, category, message: messages.append(message.decode()))
    assert any("refused by the step (code -" in m for m in messages), messages


def test_a_step_warning_is_logged_and_the_run_goes_on(paper_fmu):
    """chi = 0.5: the knee chatters at t = 0.405 s and a call of the step reaches its event cap (8 events): that
    call's warning is logged (fmi2Warning) and counted, the run completes."""
    messages = []
    r = simulate_fmu(str(paper_fmu), stop_time=0.5, output_interval=1e-3, start_values={"chi": 0.5},
                     logger=lambda env, name, status, category, message: messages.append((status, message.decode())))
    warnings = [m for s, m in messages if s == 1]     # 1: fmi2Warning
    assert len(warnings) == r["capped_steps"][-1] == 1
    assert "the step from t = 0.405" in warnings[0] and "returned 1" in warnings[0]
    assert not [m for s, m in messages if s >= 3] and r["time"][-1] == pytest.approx(0.5)


def test_an_internal_step_beyond_the_steps_limit_is_refused(paper_fmu):
    messages = []
    with pytest.raises(Exception, match="fmi2ExitInitializationMode failed"):
        simulate_fmu(str(paper_fmu), stop_time=0.1, start_values={"h_max": 1.0},
                     logger=lambda env, name, status, category, message: messages.append(message.decode()))
    assert messages == ["h_max = 1: allowed 0 < h_max <= 0.01 [s]"]     # the header's limit as a number


def test_a_step_error_inside_do_step_is_fmi2error_with_its_message(swing_fmu):
    # the hip torque jumps to 1e5 N m at t = 0.05 s: beyond the step's input range
    inp = np.array([(0.0, 0.0), (0.05, 0.0), (0.05, 1e5), (1.0, 1e5)], dtype=[("time", float), ("u_hip", float)])
    messages = []
    with pytest.raises(Exception, match="fmi2DoStep failed with status 3"):
        simulate_fmu(str(swing_fmu), stop_time=0.2, output_interval=1e-3, input=inp,
                     logger=lambda env, name, status, category, message: messages.append((status, message.decode())))
    errors = [m for s, m in messages if s == 3]
    assert len(errors) == 1 and "the step from t = 0.05" in errors[0] and "returned -" in errors[0], messages


def test_a_held_torque_drives_the_swing(swing_fmu):
    """A constant hip torque does work: the energy at 1 s rises with the torque (measured: -0.116 J at
    0 N m, 1.60 J at 0.1 N m)."""
    energies = []
    for u in (0.0, 0.1):
        inp = np.array([(0.0, u), (1.0, u)], dtype=[("time", float), ("u_hip", float)])
        r = simulate_fmu(str(swing_fmu), stop_time=1.0, output_interval=1e-3, input=inp)
        energies.append(r["energy"][-1])
    assert energies[1] > energies[0] + 1.0


def test_energy_is_of_the_state_set_before_initialization(paper_fmu, tmp_path):
    """A start set through FMPy is the run's start: the energy at t = 0 is T + V there (theta1 = theta2 = -0.5 rad
    at rest: V = -m g (d1 cos th1 + l1 cos th1 + d2 cos th2) = -0.1 * 9.81 * 0.2 cos(0.5) = -0.17218 J)."""
    r = _run(paper_fmu, 0.01, theta1=-0.5, theta2=-0.5)
    expected = -0.1 * 9.81 * (0.05 + 0.1 + 0.05) * np.cos(0.5)
    assert r["theta1"][0] == -0.5 and r["energy"][0] == pytest.approx(expected, rel=1e-12)


def test_the_master_step_does_not_change_the_run(paper_fmu):
    """H = 1e-3 s and 1e-2 s both run the step at h = 1e-4 s: the same calls, up to the rounding of H / n."""
    fine = _run(paper_fmu, T_SHORT, 1e-3)
    coarse = _run(paper_fmu, T_SHORT, 1e-2)
    assert fine["impacts"][-1] == coarse["impacts"][-1]
    for name in ("theta1", "theta2", "omega1", "omega2", "energy"):
        assert coarse[name][-1] == pytest.approx(fine[name][-1], abs=1e-9)


def test_fmu_state_rolls_back(paper_fmu, tmp_path):
    """fmi2GetFMUstate / fmi2SetFMUstate: a master that goes back gets the same step again, bit for bit."""
    md = read_model_description(str(paper_fmu))
    unzipped = tmp_path / "paper"
    with zipfile.ZipFile(paper_fmu) as z:
        z.extractall(unzipped)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="paper", instanceName="a")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        t = 0.0
        for _ in range(50):
            slave.doStep(t, 0.01)
            t += 0.01
        saved = slave.getFMUstate()
        slave.doStep(t, 0.3)
        first = slave.getReal([vr["theta1"], vr["omega2"], vr["energy"]]) + slave.getInteger([vr["impacts"]])
        slave.setFMUstate(saved)
        slave.doStep(t, 0.3)
        again = slave.getReal([vr["theta1"], vr["omega2"], vr["energy"]]) + slave.getInteger([vr["impacts"]])
        slave.freeFMUstate(ctypes.c_void_p(saved.value) if not isinstance(saved, ctypes.c_void_p) else saved)
        assert again == first
        slave.terminate()
    finally:
        slave.freeInstance()


def test_deterministic(paper_fmu, tmp_path):
    again = _members(fmu.build(scene.load("paper"), tmp_path / "again.fmu"))
    first = _members(paper_fmu)
    assert sorted(again) == sorted(first)
    for name in first:
        if not name.startswith("binaries/"):
            assert again[name] == first[name], name
    md = first["modelDescription.xml"].decode()
    assert fmu.guid(fmu.step_api(scene.load("paper"))) in md
    # one compiler, built twice (in two temporary folders, no debug paths): the binary and the zip too
    assert again["binaries/linux64/paper.so"] == first["binaries/linux64/paper.so"]
    assert (tmp_path / "again.fmu").read_bytes() == paper_fmu.read_bytes()


def test_cli_writes_the_fmu_and_refuses_by_name(tmp_path, capsys):
    out = tmp_path / "p.fmu"
    mine = tmp_path / "mine.toml"     # a scene file of the user's: the paper's scene under another name
    mine.write_text((Path(scene.__file__).resolve().parent.parent / "scenes" / "paper.toml").read_text()
                    .replace('name = "paper"', 'name = "mine"', 1))
    assert cli.main(["generate", str(mine), "--fmu", str(out)]) == 0
    assert "mine: wrote" in capsys.readouterr().out
    assert validate_fmu(str(out)) == []
    assert read_model_description(str(out)).coSimulation.modelIdentifier == "mine"
    assert cli.main(["generate", "paper", "--fmu", str(tmp_path / "p.zip")]) == 2
    assert "allowed a file name ending in .fmu" in capsys.readouterr().err
    assert cli.main(["generate", "paper", "swing", "--fmu", str(out)]) == 2
    assert "takes exactly one scene (2 given)" in capsys.readouterr().err
    assert cli.main(["generate", "free", "--fmu", str(out)]) == 2
    assert "has no generated C step" in capsys.readouterr().err


def test_fmi3_validates_and_runs_as_fmi2(paper_fmu, paper_fmu3):
    assert validate_fmu(str(paper_fmu3)) == []
    md = read_model_description(str(paper_fmu3))
    api = fmu.step_api(scene.load("paper"))
    assert md.fmiVersion == "3.0" and md.guid == fmu.guid(api, "3") != fmu.guid(api, "2")
    members = _members(paper_fmu3)
    assert {"binaries/x86_64-linux/paper.so", "sources/paper_fmi3.c", "sources/buildDescription.xml",
            "sources/fmi3Functions.h"} <= set(members)
    time = [v for v in md.modelVariables if v.causality == "independent"]
    assert [(v.name, v.type) for v in time] == [("time", "Float64")]
    assert {v.name: v.type for v in md.modelVariables}["impacts"] == "Int32"
    two, three = _run(paper_fmu, T_SHORT, chi=0.9), _run(paper_fmu3, T_SHORT, chi=0.9)
    # the same model part and the same calls of the step: the same numbers (to rounding, 1e-12)
    assert three["impacts"][-1] == two["impacts"][-1] == 14
    for name in ("theta1", "theta2", "omega1", "omega2", "energy"):
        assert three[name][-1] == pytest.approx(two[name][-1], abs=1e-12)


def test_fmi3_invalid_chi_is_an_error(paper_fmu3):
    messages = []
    with pytest.raises(Exception, match="fmi3ExitInitializationMode failed"):
        simulate_fmu(str(paper_fmu3), stop_time=0.1, start_values={"chi": 2.0},
                     logger=lambda env, status, category, message: messages.append((status, message)))
    errors = [m.decode() for s, m in messages if s == 3]
    assert errors == ["chi = 2: outside its range 0.0 <= chi <= 1.0"] or (
        len(errors) == 1 and "refused by the step (code -5" in errors[0]), errors


def test_cli_fmi_version(tmp_path, capsys):
    out = tmp_path / "p3.fmu"
    assert cli.main(["generate", "paper", "--fmu", str(out), "--fmi-version", "3"]) == 0
    assert "FMI 3.0 Co-Simulation" in capsys.readouterr().out
    assert read_model_description(str(out)).fmiVersion == "3.0"
    assert cli.main(["generate", "paper", "--fmi-version", "3"]) == 2
    assert "allowed only with --fmu OUT.fmu" in capsys.readouterr().err
    # the default version given without --fmu is refused too: it used to fall through to a whole generate
    assert cli.main(["generate", "paper", "--fmi-version", "2", "--out", str(tmp_path / "g")]) == 2
    assert "allowed only with --fmu OUT.fmu" in capsys.readouterr().err and not (tmp_path / "g").exists()


def test_the_destination_is_checked_before_compiling_and_a_users_file_is_never_the_temporary(tmp_path, capsys):
    notes = tmp_path / "n.fmu.part"
    notes.write_text("my notes")
    assert cli.main(["generate", "paper", "--fmu", str(tmp_path / "n.fmu")]) == 0
    assert notes.read_text() == "my notes" and validate_fmu(str(tmp_path / "n.fmu")) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["n.fmu", "n.fmu.part"]    # no temporary left behind
    capsys.readouterr()
    (tmp_path / "afile").write_text("x")
    for target, words in ((tmp_path / "afile" / "x.fmu", "'afile' is a file, not a folder"),
                          (Path("/proc/x.fmu"), "its folder '/proc' cannot be written")):
        assert cli.main(["generate", "paper", "--fmu", str(target)]) == 2
        err = capsys.readouterr().err
        assert words.replace("'afile'", repr(str(tmp_path / "afile"))) in err and err.count("\n") == 1, err


@pytest.mark.slow
@pytest.mark.parametrize("name", scene.shipped())
def test_every_shipped_scene_with_a_step_exports(tmp_path, name):
    """~3 s a scene: valid for FMPy in both versions, and half a second runs (impacts at every scene's start)."""
    for version in fmu.VERSIONS:
        try:
            path = fmu.build(scene.load(name), tmp_path / f"{name}{version}.fmu", version=version)
        except fmu.FmuError as exc:
            assert "has no generated C step" in str(exc)
            assert "step" not in json.loads(fmu_manifest(name))
            return
        assert validate_fmu(str(path)) == []
        r = simulate_fmu(str(path), stop_time=0.5, output_interval=1e-3, logger=lambda *a: None)
        assert r["impacts"][-1] >= 2 and np.isfinite(r["energy"]).all()


def fmu_manifest(name: str) -> str:
    from selfimpact.derive import emit

    return emit.render(scene.load(name))["manifest.json"]


@pytest.mark.slow
def test_long_horizon_matches_the_rigid_cli(paper_fmu, tmp_path):
    """20 s of the paper's scene: 133 impacts; the energy's measured difference 6e-10 J."""
    ref = _reference(tmp_path, "paper", 20.0)
    r = _run(paper_fmu, 20.0, 1e-2)
    assert r["impacts"][-1] == ref["impacts"] == 133
    assert abs(r["energy"][-1] - ref["energy"]) < ENERGY_TOL
