"""What ``results.save`` refuses and leaves behind, and what ``interrupt`` resets: the survivors of a mutation pass
(a sidecar left out of the overwrite check was overwritten silently; a stop flag not reset stopped the next run).

Every assertion is exact (bytes on disk, file names, the flag's value), so there is no tolerance to tune."""

import json
import os
import signal

import numpy as np
import pytest

from selfimpact.runtime import interrupt, results
from selfimpact.runtime.simulate import SimulationError, simulate


@pytest.fixture(scope="module")
def run(paper):
    """0.3 s of the paper's scene at chi = 0.8 (one impact)."""
    return simulate(paper, {"chi": 0.8}, t_end=0.3)


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


# -- results.save --------------------------------------------------------------------------------------

@pytest.mark.parametrize("existing", ["r.json", "r.npz"])
def test_either_file_of_a_result_is_kept_unless_forced(run, tmp_path, existing):
    # a user's r.json (or r.npz) alone beside the requested r.npz: refused, byte for byte untouched, nothing added
    (tmp_path / existing).write_text('{"mine": true}\n')
    with pytest.raises(results.OutputError) as info:
        results.save(run, tmp_path / "r.npz")
    message = str(info.value)
    assert repr(str(tmp_path / existing)) in message and "exists" in message and "force" in message
    assert (tmp_path / existing).read_text() == '{"mine": true}\n'
    assert _names(tmp_path) == [existing]
    npz, side = results.save(run, tmp_path / "r.npz", force=True)
    _, meta = results.load(npz)
    assert json.loads(side.read_text())["run_id"] == meta["run_id"] and _names(tmp_path) == ["r.json", "r.npz"]


def test_a_second_save_is_refused_and_force_replaces_both_files(run, tmp_path):
    npz, side = results.save(run, tmp_path / "r.npz", extra={"summary": {"n": 1}})
    before = (npz.read_bytes(), side.read_bytes())
    with pytest.raises(results.OutputError, match="exists"):
        results.save(run, npz, extra={"summary": {"n": 2}})
    assert (npz.read_bytes(), side.read_bytes()) == before
    results.save(run, npz, extra={"summary": {"n": 2}}, force=True)
    arrays, meta = results.load(npz)
    assert meta["summary"] == {"n": 2} == json.loads(side.read_text())["summary"]
    assert json.loads(side.read_text())["run_id"] == meta["run_id"] != json.loads(before[1])["run_id"]
    assert np.array_equal(arrays["t"], run.trajectory.t) and _names(tmp_path) == ["r.json", "r.npz"]


def test_the_files_are_created_as_open_would_create_them(run, tmp_path):
    old = os.umask(0o027)
    try:
        npz, side = results.save(run, tmp_path / "r.npz")
    finally:
        os.umask(old)
    assert npz.stat().st_mode & 0o777 == 0o640 and side.stat().st_mode & 0o777 == 0o640


def test_a_failed_write_leaves_the_folder_as_it_was(run, tmp_path, monkeypatch):
    npz, side = results.save(run, tmp_path / "r.npz")
    before = (npz.read_bytes(), side.read_bytes())

    def full(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", full)
    with pytest.raises(results.OutputError, match="saving failed: .*No space left"):
        results.save(run, npz, force=True)
    assert (npz.read_bytes(), side.read_bytes()) == before and _names(tmp_path) == ["r.json", "r.npz"]


@pytest.mark.parametrize("path, extra, words", [
    ("r.txt", None, "ending in .npz"), ("missing/r.npz", None, "does not exist"),
    (42, None, "allowed a file name"), ("r.npz", [1, 2], r"extra = \[1, 2\]: allowed a dict"),
    ("r.npz", {"obj": object()}, "the metadata is not JSON"),
])
def test_bad_outputs_are_refused_before_anything_is_written(run, tmp_path, path, extra, words):
    target = tmp_path / path if isinstance(path, str) else path
    with pytest.raises(results.OutputError, match=words):
        results.save(run, target, extra=extra)
    assert _names(tmp_path) == []


def test_metadata_is_plain_json(run, tmp_path):
    extra = {"a": np.float64(1.5), "b": np.int64(3), "c": [np.nan, np.inf, 2.0], "d": np.arange(3), "e": {1: (1, 2)}}
    _, meta = results.load(results.save(run, tmp_path / "r.npz", extra=extra)[0])
    assert (meta["a"], meta["b"], meta["c"], meta["d"], meta["e"]) == (1.5, 3, [None, None, 2.0], [0, 1, 2],
                                                                      {"1": [1, 2]})
    assert type(meta["b"]) is int and meta["state"] == ["theta1 [rad]", "theta2 [rad]", "omega1 [rad/s]",
                                                         "omega2 [rad/s]"]


def test_load_reads_the_sidecar_of_an_npz_without_metadata(tmp_path):
    np.savez(tmp_path / "old.npz", t=np.arange(3.0))
    (tmp_path / "old.json").write_text('{"run_id": "x"}')
    arrays, meta = results.load(tmp_path / "old.npz")
    assert meta == {"run_id": "x"} and list(arrays) == ["t"]


def test_the_npz_carries_its_own_description(run, tmp_path):
    npz, side = results.save(run, tmp_path / "r.npz")
    text = side.read_text()
    side.unlink()
    with np.load(npz) as data:
        assert bytes(data["metadata.json"]).decode() == text
    _, meta = results.load(str(npz))               # a str path, and no sidecar: the npz's own copy
    assert meta == json.loads(text)


def test_load_falls_back_to_the_sidecar_for_a_str_path(tmp_path):
    np.savez(tmp_path / "old.npz", t=np.arange(3.0))
    (tmp_path / "old.json").write_text('{"run_id": "y"}')
    assert results.load(str(tmp_path / "old.npz"))[1] == {"run_id": "y"}


def test_check_output_takes_str_paths(tmp_path):
    assert results.check_output(str(tmp_path / "r.npz")) == tmp_path
    with pytest.raises(results.OutputError, match="ending in .npz"):
        results.check_output(str(tmp_path / "r.txt"))


def test_a_run_with_one_impact_saves_its_impact(run, tmp_path):
    from dataclasses import replace

    one = replace(run, impacts=run.impacts[:1])
    arrays, meta = results.load(results.save(one, tmp_path / "one.npz")[0])
    assert arrays["impact_t"].tolist() == [run.impacts[0].t] and len(meta["impacts"]) == 1


def test_files_take_the_umask_and_nothing_more(run, tmp_path):
    old = os.umask(0)
    try:
        npz, side = results.save(run, tmp_path / "r.npz")
    finally:
        os.umask(old)
    assert npz.stat().st_mode & 0o777 == 0o666 and side.stat().st_mode & 0o777 == 0o666


def test_a_second_writer_waits_for_the_folders_lock(run, tmp_path):
    import fcntl
    import threading

    lock = os.open(tmp_path, os.O_RDONLY)
    fcntl.flock(lock, fcntl.LOCK_EX)
    done = threading.Event()
    worker = threading.Thread(target=lambda: (results.save(run, tmp_path / "r.npz"), done.set()))
    try:
        worker.start()
        assert not done.wait(0.5) and not (tmp_path / "r.npz").exists()   # blocked while another holds the lock
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        os.close(lock)
    worker.join(30)
    assert done.is_set() and _names(tmp_path) == ["r.json", "r.npz"]


def test_a_failure_between_the_two_renames_leaves_no_stale_sidecar(run, tmp_path, monkeypatch):
    npz, side = results.save(run, tmp_path / "r.npz")
    real = os.replace

    def replace_then_fail(src, dst):
        if str(dst).endswith(".json"):
            raise OSError(5, "Input/output error")
        real(src, dst)

    monkeypatch.setattr(os, "replace", replace_then_fail)
    with pytest.raises(results.OutputError, match="saving failed"):
        results.save(run, npz, force=True)
    # the new npz is in place; the old sidecar (another run_id) is gone rather than left beside it
    _, meta = results.load(npz)
    assert not side.exists() or json.loads(side.read_text())["run_id"] == meta["run_id"]
    assert _names(tmp_path) in (["r.npz"], ["r.json", "r.npz"])


# -- interrupt -----------------------------------------------------------------------------------------

@pytest.fixture
def clean_flag(monkeypatch):
    monkeypatch.setattr(interrupt, "_requested", None)
    yield
    interrupt._requested = None


def test_a_stale_request_is_cleared_when_the_next_run_starts(clean_flag):
    interrupt.request("SIGTERM")
    assert interrupt.requested() == "SIGTERM"
    with pytest.raises(interrupt.Interrupted, match="SIGTERM"):
        interrupt.check()
    with interrupt.handle_signals():
        assert interrupt.requested() is None
        interrupt.check()                       # no stop asked in this run


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_the_block_only_sets_the_flag_and_the_handlers_come_back(clean_flag, sig):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with interrupt.handle_signals():
        os.kill(os.getpid(), sig)               # delivered to the main thread before kill returns to Python code
        assert interrupt.requested() == sig.name
        with pytest.raises(interrupt.Interrupted) as info:
            interrupt.check()
        assert info.value.args == (sig.name,)
    assert {s: signal.getsignal(s) for s in before} == before
    assert interrupt.requested() == sig.name    # the caller reads it after the block (the CLI's exit code)
    assert interrupt.EXIT_CODES[sig.name] == 128 + sig


def test_the_run_after_an_interrupted_one_runs_to_its_end(clean_flag, paper):
    with interrupt.handle_signals():
        interrupt.request("SIGINT")
        with pytest.raises(SimulationError) as info:
            simulate(paper, {"chi": 0.8}, t_end=0.05)
    assert info.value.run.status == "interrupted"
    with interrupt.handle_signals():
        again = simulate(paper, {"chi": 0.8}, t_end=0.05)
    assert again.status == "ok" and again.trajectory.t[-1] == pytest.approx(0.05, abs=1e-12)
