"""The Parquet dataset: atomic parts, no silent overwrite, one row per key, resume bookkeeping."""

import errno
import os

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from selfimpact.sweep import dataset

META = {"format": 3, "scene_sha256": "a" * 64, "name": "t", "scene": "paper", "mode": "compliant",
        "record": {"trajectory": True}}
SCHEMA = dataset.run_schema(["chi", "k"])


def _row(i, verdict="pass"):
    return {"index": i, "key": f"k{i:015d}", "scene": "paper", "mode": "compliant", "t_end": 1.0, "p_chi": 0.1 * i,
            "impacts_per_cycle": [5, 4], "energy_final": -0.1 - i, "verdict": verdict}


def _arrays(i):
    return {"index": i, "key": f"k{i:015d}", "t": [0.0, 0.5], "energy": [-0.1, -0.2]}


def test_rows_land_in_parts_with_the_schema_and_a_key_is_written_once(tmp_path):
    w = dataset.Writer(tmp_path / "d", META, SCHEMA)
    assert w.append([_row(0), _row(1)], [_arrays(0)]) == 2
    assert w.append([_row(1), _row(2), _row(2)]) == 1 and w.duplicates == 2
    w.release()
    t = dataset.read_runs(tmp_path / "d")
    assert t.schema == SCHEMA and sorted(t.column("index").to_pylist()) == [0, 1, 2]
    assert t.column("impacts_per_cycle").to_pylist()[0] == [5, 4]
    assert sorted(p.name for p in (tmp_path / "d" / "runs").iterdir()) == ["part-000000.parquet",
                                                                           "part-000001.parquet"]
    a = dataset.read_arrays(tmp_path / "d")
    assert a.column("key").to_pylist() == ["k000000000000000"] and a.column("energy").to_pylist() == [[-0.1, -0.2]]


def test_an_existing_dataset_is_never_overwritten_without_resume_or_force(tmp_path):
    w = dataset.Writer(tmp_path / "d", META, SCHEMA)
    w.append([_row(0)])
    w.release()
    with pytest.raises(dataset.DatasetError, match="already holds a sweep dataset; allowed --resume"):
        dataset.Writer(tmp_path / "d", META, SCHEMA)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(dataset.DatasetError, match="not a sweep dataset"):
        dataset.Writer(tmp_path / "other", META, SCHEMA, force=True)
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"
    r = dataset.Writer(tmp_path / "d", META, SCHEMA, resume=True)
    assert r.keys == {"k000000000000000"}
    r.release()
    with pytest.raises(dataset.DatasetError, match="the dataset's scene is 'paper', this spec's 'free'"):
        dataset.Writer(tmp_path / "d", {**META, "scene": "free"}, SCHEMA, resume=True)
    f = dataset.Writer(tmp_path / "d", META, SCHEMA, force=True)
    assert f.keys == set()
    f.release()
    assert not list((tmp_path / "d" / "runs").glob("*.parquet"))


def test_a_dataset_in_use_is_locked_and_a_dead_sweeps_lock_is_taken_over(tmp_path):
    w = dataset.Writer(tmp_path / "d", META, SCHEMA)
    with pytest.raises(dataset.DatasetError, match=f"in use by process {os.getpid()}"):
        dataset.Writer(tmp_path / "d", META, SCHEMA, resume=True)
    w.release()
    (tmp_path / "d" / ".lock").write_text("999999999")   # no such process
    dataset.Writer(tmp_path / "d", META, SCHEMA, resume=True).release()


def test_leftovers_of_a_crash_are_invisible_and_cleaned_on_resume(tmp_path):
    w = dataset.Writer(tmp_path / "d", META, SCHEMA)
    w.append([_row(0)], [_arrays(0)])
    w.release()
    runs, arrays = tmp_path / "d" / "runs", tmp_path / "d" / "arrays"
    half = runs / ".part-000001.parquet.tmp-1"
    half.write_bytes(b"PAR1 half a file")                 # a crash during a write
    pq.write_table(pa.Table.from_pylist([_arrays(1)], schema=dataset.ARRAY_SCHEMA), arrays / "part-000001.parquet")
    assert dataset.read_runs(tmp_path / "d").num_rows == 1   # the temporary is not read
    r = dataset.Writer(tmp_path / "d", META, SCHEMA, resume=True)
    assert not half.exists() and not (arrays / "part-000001.parquet").exists()   # arrays without their rows
    r.append([_row(1)], [_arrays(1)])
    r.release()
    assert dataset.read_arrays(tmp_path / "d").num_rows == 2


def _full(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    from selfimpact.sweep import atomic

    target = tmp_path / "f.json"
    target.write_text("old")

    def half(fh):
        fh.write(b"half a file")
        _full()

    with pytest.raises(OSError, match="No space left"):
        atomic.atomic_write(target, half)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["f.json"]
    atomic.write_json(target, {"a": 1})
    assert target.read_text() == '{\n  "a": 1\n}\n' and oct(target.stat().st_mode & 0o777) != "0o600"


def test_a_part_that_cannot_be_written_is_a_write_error_and_leaves_no_arrays_without_rows(tmp_path, monkeypatch):
    w = dataset.Writer(tmp_path / "d", META, SCHEMA)
    w.append([_row(0)], [_arrays(0)])
    real = pq.write_table
    calls = []

    def runs_part_fails(table, where, **kw):
        calls.append(table.schema.names[:3])
        if "p_chi" in table.schema.names:      # the runs part, after its arrays part landed
            _full()
        return real(table, where, **kw)

    monkeypatch.setattr(pq, "write_table", runs_part_fails)
    with pytest.raises(dataset.WriteError, match=r"runs/part-000001.parquet: could not be written \(No space left"):
        w.append([_row(1)], [_arrays(1)])
    monkeypatch.setattr(pq, "write_table", real)
    assert len(calls) == 2
    d = tmp_path / "d"
    assert sorted(p.name for p in (d / "arrays").iterdir()) == ["part-000000.parquet"]   # the new one removed
    assert sorted(p.name for p in (d / "runs").iterdir()) == ["part-000000.parquet"]
    assert w.append([_row(1)], [_arrays(1)]) == 1 and w.keys == {_row(0)["key"], _row(1)["key"]}   # room again
    w.release()
    assert sorted(dataset.read_runs(d).column("index").to_pylist()) == [0, 1]


def test_opening_fails_without_leaving_what_it_made(tmp_path, monkeypatch):
    from selfimpact.sweep import atomic

    monkeypatch.setattr(atomic.tempfile, "mkstemp", _full)
    with pytest.raises(dataset.DatasetError, match="cannot be written .No space left on device"):
        dataset.Writer(tmp_path / "new" / "d", META, SCHEMA)
    assert list(tmp_path.iterdir()) == []


def test_check_reads_only_and_names_what_it_cannot_use(tmp_path):
    w = dataset.Writer(tmp_path / "d", META, SCHEMA)
    w.append([_row(0), _row(1)])
    w.release()
    found = dataset.check(tmp_path / "d", META, SCHEMA, resume=True)
    assert found.exists and found.keys == {_row(0)["key"], _row(1)["key"]} and found.next_part == 1
    assert dataset.check(tmp_path / "d", META, SCHEMA, force=True).keys == set()   # replaced: not read
    with pytest.raises(dataset.DatasetError, match="columns differ"):
        dataset.check(tmp_path / "d", META, dataset.run_schema(["chi"]), resume=True)
    assert dataset.check(tmp_path / "new", META).exists is False and not (tmp_path / "new").exists()


def test_a_resume_is_refused_when_the_scene_s_content_or_the_analysis_changed(tmp_path):
    w = dataset.Writer(tmp_path / "d", META, SCHEMA)
    w.append([_row(0), {**_row(1), "refine_round": 2}])
    w.release()
    found = dataset.check(tmp_path / "d", META, SCHEMA, resume=True)
    assert found.keys == {"k000000000000000", "k000000000000001"} and found.refined == {"k000000000000001"}
    with pytest.raises(dataset.DatasetError, match=r"the dataset's scene's content \(sha256\) is 'aaaa"):
        dataset.check(tmp_path / "d", {**META, "scene_sha256": "b" * 64}, SCHEMA, resume=True)
    with pytest.raises(dataset.DatasetError, match="the dataset's analysis is None, this spec's"):
        dataset.check(tmp_path / "d", {**META, "analysis": {"transient": 0.25}}, SCHEMA, resume=True)
    dataset.check(tmp_path / "d", {**META, "scene_sha256": "b" * 64}, SCHEMA, force=True)   # replacing is fine
