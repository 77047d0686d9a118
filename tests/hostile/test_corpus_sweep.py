"""A hostile-input corpus over ``selfimpact sweep``, each case with its expected outcome class.

Classes (as in ``test_corpus.py``):
- ``refused``: exit 2 with one line naming the key (or the file), the value and what is allowed, before a cluster
  starts or a run is computed; never a traceback; nothing written, nothing deleted, nothing changed anywhere
  under the test's folder (a dataset it refused to resume is byte for byte what it was);
- ``unwritten``: runs were computed but a part could not be written (a full disk): exit 4 naming the file, no
  temporary left, every part on disk whole and the dataset resumable;
- ``flagged``: the sweep completes (exit 0) and a row's named check reports the run;
- ``correct``: the sweep completes and its rows pass.
No case may end in a traceback, leave a partial or mixed file, or write outside the requested folder.
The scheduler cases talk to fake servers on 127.0.0.1 in threads: each must be refused within ``--timeout``.
"""

from __future__ import annotations

import contextlib
import http.server
import json
import math
import os
import socket
import struct
import subprocess
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="the sweep corpus needs the sweep extra: pip install -e '.[test,sweep]'")
pytest.importorskip("pyarrow", reason="the sweep corpus needs the sweep extra: pip install -e '.[test,sweep]'")

import pyarrow as pa  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

from selfimpact.cli import main  # noqa: E402
from selfimpact.runtime import Model  # noqa: E402
from selfimpact.sweep import cluster, dataset, runner  # noqa: E402
from selfimpact.sweep import spec as sp  # noqa: E402

BASE = "scene = 'paper'\nt_end = 0.3\n[grid]\nchi = [0.8, 0.9]\n"
NAMED = "name = 'hostile'\n" + BASE
TIMEOUT = 2.0       # s, --timeout of the scheduler cases
SLACK = 4.0         # s beyond it: start-up (the scene's model, the plan's checks) on a loaded machine


def _cli(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:      # argparse's own refusals (exit 2)
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def _snapshot(root: Path) -> dict[str, bytes | None]:
    """Every path under root (hidden ones included) with a file's bytes (None for a folder, a link's target)."""
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            snap[rel] = (b"->" + os.readlink(p).encode()) if p.is_symlink() else \
                None if p.is_dir() else p.read_bytes()
    return snap


@pytest.fixture
def box(tmp_path, monkeypatch):
    """(root, cwd): the test's folder and the current folder inside it, where every relative path lands."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    return tmp_path, cwd


def _no_cluster(*args, **kwargs):
    raise AssertionError("a cluster was started for a sweep that should have been refused before")


def _refused(argv, words, root: Path, capsys, *, line: bool = True, connects: bool = False) -> str:
    """Run ``sweep argv``; assert exit 2, the words in one line on stderr, no traceback, nothing changed, and
    (unless ``connects``: the scheduler cases) no cluster started."""
    before = _snapshot(root)
    with pytest.MonkeyPatch.context() as mp:
        if not connects:
            mp.setattr(runner, "connect", _no_cluster)
        code, out, err = _cli(["sweep", *argv], capsys)
    assert code == 2, (out, err)
    assert "Traceback" not in out + err
    for w in words:
        assert w in err, (w, err)
    if line:
        assert err.startswith("selfimpact sweep: error: ") and err.count("\n") == 1, err
    assert _snapshot(root) == before     # nothing written, nothing deleted
    return err


# -- refused: the spec ---------------------------------------------------------------------------------------

# (spec text, extra arguments, words the message must contain)
REFUSED_SPECS = [
    ("name = 'x/../../escaped'\n" + BASE, [], ["name = 'x/../../escaped'", "path separator", "sweep-<name>"]),
    ("name = '..'\n" + BASE, [], ["name = '..'", "holds '..'"]),
    ("name = 'a..b'\n" + BASE, [], ["name = 'a..b'", "holds '..'"]),
    ("name = '/etc'\n" + BASE, [], ["name = '/etc'", "path separator"]),
    ("name = 'a\\\\..\\\\b'\n" + BASE, [], ["path separator"]),
    ('name = "a\\u0000b"\n' + BASE, [], ["name = 'a\\x00b'", "NUL"]),
    ('name = "a\\nb"\n' + BASE, [], ["name = 'a\\nb'", "control character"]),
    ('name = "a\\u001b[31mred"\n' + BASE, [], ["control character"]),
    ("name = '" + "a" * 300 + "'\n" + BASE, [], ["has 300 characters", "1 to 100 printable characters"]),
    ("name = '" + "\U0001F600" * 60 + "'\n" + BASE, [], ["has 240 bytes in UTF-8"]),
    ("name = ''\n" + BASE, [], ["name = ''", "non-empty string"]),
    ("name = 5\n" + BASE, [], ["name = 5", "non-empty string"]),
    # t_end shorter than one output interval: every row would be an error
    ("scene = 'paper'\nt_end = 0.001\n[solver]\ndt_out = 0.01\n[grid]\nchi = [0.8]\n", [],
     ["t_end = 0.001 s", "dt_out = 0.01 s", "allowed t_end >= dt_out"]),
    ("scene = 'paper'\nt_end = 0.3\n[grid]\nchi = [0.8]\ndt_out = [0.01, 0.5]\n", [],
     ["point 1", "t_end = 0.3 s", "dt_out = 0.5 s"]),
    ("scene = 'paper'\nt_end = 1.0\n[quick]\nt_end = 0.0005\n[grid]\nchi = [0.8]\n", ["--quick"],
     ["t_end = 0.0005 s", "dt_out = 0.001 s"]),
    ("scene = 'paper'\nt_end = 1e4\n[solver]\ndt_out = 1e-5\n[grid]\nchi = [0.8]\n", [], ["samples", "dt_out"]),
    # numbers beyond a float (TOML integers are unbounded)
    ("scene = 'paper'\nt_end = 1" + "0" * 400 + "\n[grid]\nchi = [0.8]\n", [], ["t_end = 1000", "0 < t_end"]),
    ("scene = 'paper'\nt_end = 1.0\n[settings]\nk = 1" + "0" * 400 + "\n[grid]\nchi = [0.8]\n", [],
     ["settings.k = 1000", "characters)", "a finite number"]),
    ("scene = 'paper'\nt_end = 1.0\n[grid]\nchi = [1" + "0" * 400 + "]\n", [], ["grid.chi[0]"]),
    ("scene = 'paper'\nt_end = 1.0\nx0 = [1" + "0" * 400 + ", 0, 0, 0]\n[grid]\nchi = [0.8]\n", [],
     ["x0[0] (theta1)", "2 pi rad"]),
    ("scene = 'paper'\nt_end = 1.0\n[grid]\nk = { start = 1, stop = 1" + "0" * 400 + ", num = 3 }\n", [],
     ["grid.k.stop"]),
    # degenerate geometry: a singular mass matrix, a link of no length or no mass
    ("scene = 'stress'\nt_end = 0.3\n[settings]\nJ2 = 0\nd2 = 0\n[grid]\nk = [1e12]\n", [],
     ["point 0", "J2 = 0", "d2 = 0", "mass matrix is singular"]),
    ("scene = 'stress'\nt_end = 0.3\n[settings]\nl1 = 0\n[grid]\nk = [1e12]\n", [], ["'l1' = 0", "l1 > 0 m"]),
    ("scene = 'stress'\nt_end = 0.3\n[settings]\nm2 = 0\n[grid]\nk = [1e12]\n", [], ["'m2' = 0", "m2 > 0 kg"]),
    ("scene = 'stress'\nt_end = 0.3\n[settings]\nJ1 = 0\nd1 = 0\nJ2 = 0\nd2 = 0\n[grid]\nk = [1e12]\n", [],
     ["mass matrix is singular"]),
    ("scene = 'stress'\nt_end = 0.3\n[settings]\nl1 = 1e-300\n[grid]\nk = [1e12]\n", [], ["d1", "off the link"]),
]


@pytest.mark.parametrize("body, extra, words", REFUSED_SPECS, ids=[f"spec{i}" for i in range(len(REFUSED_SPECS))])
def test_refused_specs(body, extra, words, box, capsys):
    root, cwd = box
    (root / "s.toml").write_text(body, encoding="utf-8")
    _refused([str(root / "s.toml"), *extra], words, root, capsys)   # no --out: the default folder is not made


def test_an_escaping_name_writes_nothing_anywhere_from_a_deep_folder(box, capsys, monkeypatch):
    root, _ = box
    deep = root / "a" / "b" / "c"
    deep.mkdir(parents=True)
    (deep / "esc.toml").write_text("name = 'x/../../escaped'\n" + BASE)
    monkeypatch.chdir(deep)
    _refused(["esc.toml", "--force"], ["path separator"], root, capsys)
    assert not list(root.rglob("*escaped*"))


# -- refused: options --------------------------------------------------------------------------------------

REFUSED_OPTIONS = [
    (["--timeout", "inf"], ["--timeout inf", "seconds > 0"]),
    (["--timeout", "nan"], ["--timeout nan"]),
    (["--timeout", "0"], ["--timeout 0.0"]),
    (["--timeout", "-3"], ["--timeout -3.0"]),
    (["--timeout", "1e400"], ["--timeout inf"]),
    (["--timeout", "1e6"], ["--timeout 1000000.0", "86400"]),
    (["--timeout", "inf", "--scheduler", "tcp://127.0.0.1:1"], ["--timeout inf"]),
    (["--scheduler", "tcp://127.0.0.1:0"], ["PORT 1..65535"]),
    (["--scheduler", "http://127.0.0.1:8786"], ["[tcp://|tls://]HOST:PORT"]),
    (["--scheduler", "tcp://127.0.0.1:8786/../x"], ["HOST:PORT"]),
    (["--scheduler", "tls://127.0.0.1:1", "--timeout", "1"], ["tls:// needs dask's TLS configuration"]),
    (["--scheduler", "tcp://no-such-host.invalid:8786", "--timeout", "2"], ["the host is not known"]),
    (["--workers", "100000"], ["--workers 100000", "allowed 1.."]),
    (["--resume", "--force"], ["allowed one of them"]),
    # refinement and the scene override
    (["--refine", "-1"], ["--refine -1", "allowed a number of rounds 0..60"]),
    (["--refine", "1000"], ["--refine 1000", "0..60"]),
    (["--refine", "2", "--refine-resolution", "0"], ["--refine-resolution 0.0", "0 < R < 1"]),
    (["--refine", "2", "--refine-resolution", "nan"], ["--refine-resolution nan"]),
    (["--refine", "2", "--refine-resolution", "1e400"], ["--refine-resolution inf"]),
    (["--refine", "2", "--refine-jump", "-1"], ["--refine-jump -1.0", "> 0"]),
    (["--refine", "2", "--refine-axis", "k"], ["--refine-axis 'k'", "not an axis of the spec; allowed chi"]),
    (["--refine", "2", "--refine-axis", "../chi"], ["--refine-axis '../chi'"]),
    (["--refine", "2", "--quick", "--stride", "2"], ["--refine 2: the axis chi has 1 value"]),
    (["--scene", "nosuch.toml"], ["--scene 'nosuch.toml': no scene file at", "read from the current folder"]),
    (["--scene", "./nosuch"], ["--scene './nosuch': no generated folder"]),
    (["--scene", "/etc"], ["scene = '/etc'", "no generated CasADi module"]),
    (["--scene", ""], ["--scene = ''", "non-empty string"]),
    (["--scene", "a;rm -rf"], ["--scene 'a;rm -rf'", "allowed the name of a generated scene"]),
    (["--scene", "d" * 5000 + ".toml"], ["not a usable path"]),
]


@pytest.mark.parametrize("args, words", REFUSED_OPTIONS, ids=[" ".join(a) for a, _ in REFUSED_OPTIONS])
def test_refused_options(args, words, box, capsys):
    root, cwd = box
    (root / "s.toml").write_text(NAMED)
    _refused([str(root / "s.toml"), "--out", str(cwd / "o"), *args], words, root, capsys,
             connects="--scheduler" in args)


def _dataset_of_two(root: Path) -> Path:
    """A dataset of two rows written by hand (no runs): what `sweep show` reads."""
    meta = {"format": dataset.FORMAT, "name": "h", "scene": "paper", "mode": "compliant", "record": {}}
    w = dataset.Writer(root / "ds", meta, dataset.run_schema(["chi"]))
    w.append([{"index": i, "key": f"{i:016x}", "scene": "paper", "mode": "compliant", "t_end": 0.3, "verdict": "pass"}
              for i in range(2)])
    w.release()
    return root / "ds"


REFUSED_SHOW = [
    (lambda root: ["show", str(root / "nothing"), "0"], ["sweep show:", "nothing/sweep.json: missing"]),
    (lambda root: ["show", str(root / "afile"), "0"], ["afile/sweep.json"]),
    (lambda root: ["show", str(root / "mine"), "0"], ["mine/sweep.json: missing"]),
    (lambda root: ["show", str(_dataset_of_two(root)), "2"], ["row '2': not in", "(2 rows, indices 0..1)"]),
    (lambda root: ["show", str(_dataset_of_two(root)), "-1"], ["row '-1': not in"]),
    (lambda root: ["show", str(_dataset_of_two(root)), "x" * 500], ["row 'xxxxxxxx", "a row's index or its key"]),
    (lambda root: ["show", str(_dataset_of_two(root))], ["sweep show: 1 arguments", "show DIR ROW"]),
    (lambda root: ["show", str(_dataset_of_two(root)), "0", "1"], ["sweep show: 3 arguments"]),
    (lambda root: ["show"], ["sweep show: 0 arguments"]),
]


@pytest.mark.parametrize("argv, words", REFUSED_SHOW, ids=[f"show{i}" for i in range(len(REFUSED_SHOW))])
def test_refused_show(argv, words, box, capsys):
    root, cwd = box
    (root / "afile").write_text("a user's file\n")
    (root / "mine").mkdir()
    (root / "mine" / "thesis.tex").write_text("mine\n")
    _refused(argv(root), words, root, capsys)


def test_show_of_a_corrupt_part_names_it(box, capsys):
    root, cwd = box
    folder = _dataset_of_two(root)
    part = next((folder / "runs").iterdir())
    part.write_bytes(part.read_bytes()[:100])
    _refused(["show", str(folder), "0"], [f"{part}: cannot be read", "corrupt or truncated"], root, capsys)


def _long_name(root: Path) -> str:
    return str(root / ("d" * 300))


REFUSED_OUTS = [
    (lambda root: str(root / "afile" / "ds"), ["afile is a file, not a folder"]),
    (lambda root: str(root / "afile" / "a" / "b"), ["afile is a file, not a folder"]),
    (lambda root: str(root / "afile"), ["exists and is not a folder"]),
    (lambda root: str(root / "alink"), ["exists and is not a folder"]),      # a link to a file
    (lambda root: str(root / "mine"), ["a non-empty folder that is not a sweep dataset"]),
    (_long_name, ["a name of 300 bytes in the path"]),
]


@pytest.mark.parametrize("where, words", REFUSED_OUTS, ids=[w[0] for _, w in REFUSED_OUTS])
def test_refused_outputs(where, words, box, capsys):
    root, cwd = box
    (root / "s.toml").write_text(NAMED)
    (root / "afile").write_text("a user's file\n")
    (root / "alink").symlink_to(root / "afile")
    (root / "mine").mkdir()
    (root / "mine" / "thesis.tex").write_text("mine\n")
    _refused([str(root / "s.toml"), "--out", where(root)], words, root, capsys)


def test_the_python_api_refuses_a_bad_timeout_and_folder_by_name(tmp_path):
    with pytest.raises(cluster.ClusterError, match="--timeout inf"):
        with cluster.connect("tcp://127.0.0.1:1", None, timeout=math.inf):
            pass
    for bad in (True, "3", math.nan, -1.0):
        with pytest.raises(cluster.ClusterError, match="--timeout"):
            cluster.check_timeout(bad)
    with pytest.raises(dataset.DatasetError, match="NUL"):
        dataset.check(tmp_path / "a\x00b", {})
    with pytest.raises(dataset.DatasetError, match="no sweep rows"):
        dataset.read_runs(tmp_path)
    assert list(tmp_path.iterdir()) == []


# -- refused: a scheduler address where no dask scheduler speaks ----------------------------------------------


@contextlib.contextmanager
def _server(behave):
    """tcp://127.0.0.1:PORT of a listener that runs ``behave(connection)`` on each connection it accepts."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)
    conns = []

    def serve():
        while True:
            try:
                c, _ = sock.accept()
            except OSError:
                return
            conns.append(c)
            with contextlib.suppress(OSError):
                behave(c)

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        with contextlib.suppress(OSError):
            sock.shutdown(socket.SHUT_RDWR)
        sock.close()
        for c in conns:
            c.close()


@contextlib.contextmanager
def _http():
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{srv.server_address[1]}"
    finally:
        srv.shutdown()
        srv.server_close()


@contextlib.contextmanager
def _closed_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    yield f"tcp://127.0.0.1:{port}"


def _dask_handshake() -> bytes:
    from distributed.protocol import dumps
    from distributed.protocol.utils import pack_frames

    body = pack_frames(dumps({"compression": None, "python": (3, 11, 0), "pickle-protocol": 5}))
    return struct.pack("Q", len(body)) + body


def _send(data: bytes):
    return lambda c: c.sendall(data)


def _listen(behave):
    return lambda: _server(behave)


SCHEDULERS = [
    ("silent", _listen(lambda c: None), ["a connection was accepted but no dask handshake came within 2 s"]),
    ("http", _http, ["no dask handshake came within 2 s"]),
    ("ssh", _listen(_send(b"SSH-2.0-OpenSSH_9.6\r\n")), ["does not speak dask's protocol", "SSH-2.0-"]),
    ("huge-length", _listen(_send(b"\xff" * 8)), ["does not speak dask's protocol"]),
    ("zero-length", _listen(_send(b"\x00" * 8)), ["does not speak dask's protocol"]),
    ("garbage-frame", _listen(_send(struct.pack("Q", 16) + b"x" * 16)), ["are no dask handshake"]),
    ("half-a-frame", _listen(_send(b"\x3a\x00\x00")), ["no dask handshake came within 2 s"]),
    ("closes", _listen(lambda c: c.close()), ["failed during dask's handshake"]),
    ("handshake-then-silent", _listen(_send(_dask_handshake())), ["no dask scheduler answered within 2 s"]),
    ("nothing-listens", _closed_port, ["no dask scheduler answered within 2 s"]),
]


@pytest.mark.parametrize("kind, server, words", SCHEDULERS, ids=[k for k, _, _ in SCHEDULERS])
def test_refused_schedulers_within_the_timeout(kind, server, words, box, capsys):
    root, cwd = box
    (root / "s.toml").write_text(NAMED)
    with server() as address:
        t0 = time.monotonic()
        _refused([str(root / "s.toml"), "--out", str(cwd / "o"), "--scheduler", address, "--timeout", str(TIMEOUT)],
                 [f"--scheduler '{address}'", "allowed", *words], root, capsys, connects=True)
        assert time.monotonic() - t0 < TIMEOUT + SLACK


def test_refused_a_dask_worker_at_the_scheduler_address(box, capsys):
    from distributed import LocalCluster

    root, cwd = box
    (root / "s.toml").write_text(NAMED)
    with LocalCluster(n_workers=1, processes=False, protocol="tcp://", host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as lc:
        worker = next(iter(lc.scheduler_info["workers"]))
        t0 = time.monotonic()
        _refused([str(root / "s.toml"), "--out", str(cwd / "o"), "--scheduler", worker, "--timeout", str(TIMEOUT)],
                 [f"--scheduler '{worker}'", "did not take a client", "rather than a scheduler"], root, capsys,
                 connects=True)
        assert time.monotonic() - t0 < TIMEOUT + SLACK


# -- refused: a dataset it cannot read is never half resumed, nothing of it is deleted --------------------------


def _dataset(folder: Path, spec_path: Path, n: int | None = None, **meta) -> list[dict]:
    """A dataset of ``spec_path``'s first ``n`` points, written by the sweep's own Writer (no cluster: the rows
    are the points' identities with verdict pass). Returns the rows."""
    s = sp.load(spec_path)
    points = s.plan(Model.load(s.scene).initial_state)
    names, identities = runner.prepare(s, points)
    rows = [{**r, "verdict": "pass", "t_reached": r["t_end"]} for r in identities[:n]]
    w = dataset.Writer(folder, {**runner.meta(s, len(points)), **meta}, runner.schema(names, points))
    w.append(rows)
    w.release()
    return rows


def _flip(path: Path) -> None:
    """One bit-flipped byte in the page data of the part's largest column chunk (its end: past the page header,
    which no checksum covers), as a failing disk would flip it."""
    meta = pq.ParquetFile(path).metadata.row_group(0)
    chunk = max((meta.column(i) for i in range(meta.num_columns)), key=lambda c: c.total_compressed_size)
    b = bytearray(path.read_bytes())
    start = chunk.dictionary_page_offset if chunk.has_dictionary_page else chunk.data_page_offset
    b[start + chunk.total_compressed_size - 2] ^= 0xFF
    path.write_bytes(bytes(b))


def _other_schema_part(ds: Path) -> None:
    t = pa.Table.from_pylist([{"index": 9, "key": "k" * 16}], schema=dataset.run_schema(["zeta"]))
    pq.write_table(t, ds / "runs" / "part-000001.parquet")


# (how the dataset is spoiled, arguments, words)
BROKEN = [
    (lambda ds: (ds / "runs" / "part-abc.parquet").write_bytes((ds / "runs" / "part-000000.parquet").read_bytes()),
     ["--resume"], ["part-abc.parquet", "not a part a sweep wrote"]),
    (lambda ds: (ds / "runs" / "part-abc.parquet").write_bytes(b"x"), ["--force"], ["part-abc.parquet"]),
    (lambda ds: (ds / "runs" / "notes.txt").write_text("mine"), ["--force"], ["notes.txt", "not a part"]),
    (lambda ds: (ds / "runs" / "part-000001.parquet").mkdir(), ["--resume"], ["part-000001.parquet", "not a part"]),
    (lambda ds: (ds / "runs" / "part-000000.parquet").write_bytes(
        (ds / "runs" / "part-000000.parquet").read_bytes()[:3000]), ["--resume"],
     ["part-000000.parquet", "corrupt or truncated"]),
    (lambda ds: (ds / "runs" / "part-000000.parquet").write_bytes(b""), ["--resume"], ["part-000000.parquet"]),
    (lambda ds: _flip(ds / "runs" / "part-000000.parquet"), ["--resume"], ["part-000000.parquet", "cannot be read"]),
    (_other_schema_part, ["--resume"], ["part-000001.parquet", "columns differ"]),
    (lambda ds: (ds / "sweep.json").write_text("{not json"), ["--resume"], ["sweep.json", "JSONDecodeError"]),
    (lambda ds: (ds / "sweep.json").write_text("[1, 2]"), ["--resume"], ["sweep.json", "holds a JSON list"]),
    (lambda ds: (ds / "sweep.json").write_text("[1, 2]"), ["--force"], ["sweep.json", "holds a JSON list"]),
    (lambda ds: (ds / "sweep.json").write_text("null"), ["--resume"], ["holds a JSON NoneType"]),
    (lambda ds: (ds / "sweep.json").write_bytes(b"\xff\xfe{}"), ["--resume"], ["sweep.json", "cannot be read"]),
    (lambda ds: ((ds / "sweep.json").unlink(), (ds / "sweep.json").mkdir()), ["--resume"],
     ["sweep.json", "not a file"]),
    (lambda ds: ((ds / "runs" / "part-000000.parquet").unlink(), (ds / "runs").rmdir(),
                 (ds / "runs").write_text("x")), ["--resume"], ["runs: not a folder"]),
    (lambda ds: ((ds / "runs" / "part-000000.parquet").unlink(), (ds / "runs").rmdir(),
                 (ds / "runs").write_text("x")), ["--force"], ["runs: not a folder"]),
    (lambda ds: ((ds / "arrays").rmdir(), (ds / "arrays").symlink_to(ds.parent)), ["--resume"],
     ["arrays: not a folder"]),
    (lambda ds: (ds / "figures").write_text("x"), ["--resume"], ["figures: not a folder"]),
    (lambda ds: (ds / "spec.toml").mkdir(), ["--resume"], ["spec.toml: not a file"]),
    (lambda ds: (ds / "figures" / "bifurcation.png").mkdir(parents=True), ["--force"],
     ["bifurcation.png: not a file"]),
    (lambda ds: (ds / ".lock").write_text("1"), ["--resume"], ["in use by process 1"]),
    (lambda ds: None, [], ["already holds a sweep dataset", "--resume", "--force"]),
    (lambda ds: (ds / "sweep.json").write_text(json.dumps({**json.loads((ds / "sweep.json").read_text()),
                                                          "format": 1})), ["--resume"], ["format is 1"]),
    (lambda ds: (ds / "sweep.json").write_text(json.dumps({**json.loads((ds / "sweep.json").read_text()),
                                                          "mode": "rigid"})), ["--resume"], ["mode is 'rigid'"]),
    (lambda ds: None, ["--resume", "--quick"], ["runs that this plan does not name"]),
    (lambda ds: None, ["--resume", "--stride", "2"], ["runs that this plan does not name"]),
]


@pytest.mark.parametrize("spoil, args, words", BROKEN, ids=[f"{w[0]} {' '.join(a)}" for _, a, w in BROKEN])
def test_a_dataset_it_cannot_use_is_refused_by_name_and_left_as_it_was(spoil, args, words, box, capsys):
    root, cwd = box
    spec = root / "s.toml"
    spec.write_text(NAMED + "[quick]\npoints = 1\n")
    ds = cwd / "ds"
    _dataset(ds, spec)
    spoil(ds)
    _refused([str(spec), "--out", str(ds), *args], words, root, capsys)


FIGURES_ONLY = [
    (lambda ds: (ds / "runs" / "part-000000.parquet").write_bytes(b"PAR1"), ["part-000000.parquet", "cannot be read"]),
    (lambda ds: (ds / "sweep.json").unlink(), ["sweep.json: missing"]),
    (lambda ds: (ds / "sweep.json").write_text('{"axes": 5}'), ["axes = '5'"]),
    (lambda ds: (ds / "sweep.json").write_text('{"axes": ["zeta"]}'), ["axis 'zeta'", "no column"]),
    (lambda ds: (ds / "runs" / "part-x.parquet").write_text("x"), ["part-x.parquet"]),
]


@pytest.mark.parametrize("spoil, words", FIGURES_ONLY, ids=[w[0] for _, w in FIGURES_ONLY])
def test_figures_only_refuses_a_dataset_it_cannot_read(spoil, words, box, capsys):
    root, cwd = box
    spec = root / "s.toml"
    spec.write_text(NAMED)
    _dataset(cwd / "ds", spec)
    spoil(cwd / "ds")
    _refused([str(spec), "--out", str(cwd / "ds"), "--figures-only"], ["--figures-only", *words], root, capsys)


# -- correct: what is allowed ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["chi $x^{2$ scan $_", "$\\chi$", "k = 1e12 (paper)", "\u00e9t\u00e9-scan",
                                  "a" * 100, ".hidden-ish", "-dash"])
def test_names_that_are_one_path_component_are_allowed_and_stay_in_the_current_folder(name):
    if "\\" in name:     # mathtext with a backslash: a Windows separator, refused
        with pytest.raises(sp.SpecError, match="path separator"):
            sp.parse({"name": name, "scene": "paper", "t_end": 1.0, "grid": {"chi": [0.8]}})
        return
    s = sp.parse({"name": name, "scene": "paper", "t_end": 1.0, "grid": {"chi": [0.8]}})
    folder = Path(f"sweep-{s.name}")
    assert s.name == name and folder.parent == Path(".") and len(folder.parts) == 1


def test_figures_only_draws_a_mathtext_name_as_written(box, capsys):
    root, cwd = box
    spec = root / "s.toml"
    spec.write_text("name = 'chi $x^{2$ scan $_'\n" + BASE)
    _dataset(cwd / "ds", spec)
    code, out, err = _cli(["sweep", str(spec), "--out", str(cwd / "ds"), "--figures-only"], capsys)
    assert code == 0 and "Traceback" not in out + err, err
    assert (cwd / "ds" / "figures" / "bifurcation.png").stat().st_size > 10_000
    assert not [p for p in (cwd / "ds").rglob(".*") if p.name != ".lock"]    # no temporaries


def test_a_local_sweep_with_a_mathtext_name_records_a_flagged_run(box, capsys):
    """flagged: r = 10 makes the switch far too soft for the run (switch_too_soft), r = 1e10 passes."""
    root, cwd = box
    spec = root / "s.toml"
    spec.write_text("name = 'r soft $x^{2$'\nscene = 'paper'\nt_end = 0.3\n[settings]\nchi = 0.8\n"
                    "[grid]\nr = [10, 1e10]\n")
    before = set(_snapshot(root))
    code, out, err = _cli(["sweep", str(spec), "--workers", "1", "--out", "ds"], capsys)
    assert code == 0 and "Traceback" not in out + err, err
    assert "verdicts: fail 1, pass 1" in out
    rows = {r["p_r"]: r for r in dataset.read_runs(cwd / "ds").to_pylist()}
    assert rows[10.0]["verdict"] == "fail" and "switch_too_soft" in rows[10.0]["diagnostics"]
    assert rows[1e10]["verdict"] == "pass"
    assert (cwd / "ds" / "figures" / "bifurcation.png").stat().st_size > 10_000
    made = set(_snapshot(root)) - before
    assert all(p.startswith("cwd/ds") for p in made), made          # nothing outside the requested folder
    assert not [p for p in made if Path(p).name.startswith(".")]   # no temporaries, the lock released


def test_resume_cleans_a_crash_s_leftovers_keeps_a_user_s_hidden_file_and_runs_what_is_missing(box, capsys):
    root, cwd = box
    spec = root / "s.toml"
    spec.write_text(NAMED)
    ds = cwd / "ds"
    rows = _dataset(ds, spec, n=1)
    (ds / "runs" / ".part-000001.parquet.abcd.tmp").write_bytes(b"PAR1 half")    # a crash while writing
    pq.write_table(pa.Table.from_pylist([{"index": 1, "key": "x" * 16}], schema=dataset.ARRAY_SCHEMA),
                   ds / "arrays" / "part-000001.parquet")                         # arrays whose rows never landed
    (ds / "runs" / ".DS_Store").write_bytes(b"a desktop's own")
    code, out, err = _cli(["sweep", str(spec), "--workers", "1", "--out", str(ds), "--resume", "--no-figures"],
                          capsys)
    assert code == 0 and "Traceback" not in out + err, err
    assert "1 runs in" in out and "(1 were already there)" in out
    t = dataset.read_runs(ds).to_pylist()
    assert sorted(r["index"] for r in t) == [0, 1] and rows[0]["key"] in {r["key"] for r in t}
    assert sorted(p.name for p in (ds / "runs").iterdir()) == [".DS_Store", "part-000000.parquet",
                                                               "part-000001.parquet"]
    assert list((ds / "arrays").iterdir()) == []


def test_force_replaces_only_what_a_sweep_wrote(box, capsys):
    root, cwd = box
    spec = root / "s.toml"
    spec.write_text(NAMED)
    ds = cwd / "ds"
    _dataset(ds, spec)
    (ds / "notes.txt").write_text("mine")
    (ds / "figures").mkdir()
    (ds / "figures" / "bifurcation.png").write_bytes(b"old")
    (ds / "figures" / "mine.png").write_bytes(b"mine")
    (ds / "runs" / ".mine").write_bytes(b"a desktop's own")
    w = dataset.Writer(ds, json.loads((ds / "sweep.json").read_text()), dataset.run_schema(["c", "chi", "k", "r"]),
                       force=True)
    w.release()
    assert (ds / "notes.txt").read_text() == "mine" and (ds / "figures" / "mine.png").read_bytes() == b"mine"
    assert not (ds / "figures" / "bifurcation.png").exists() and [p.name for p in (ds / "runs").iterdir()] == [".mine"]


# -- the filesystem: read-only, full, a disk that fills up mid-sweep ------------------------------------------------


@pytest.fixture
def mount(tmp_path):
    """mount(size, readonly=False) -> a fresh tmpfs folder (root only; skipped elsewhere). Unmounted at the end."""
    points = []

    def make(size: str, *, readonly: bool = False) -> Path:
        mnt = tmp_path / f"mnt{len(points)}"
        mnt.mkdir()
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)], capture_output=True)
        if r.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {r.stderr.decode().strip()}")
        points.append(mnt)
        return mnt

    yield make
    for mnt in reversed(points):
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _readonly(mnt: Path) -> None:
    subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)


def test_refused_on_a_full_filesystem(mount, box, capsys):
    root, _ = box
    mnt = mount("64k")
    (root / "s.toml").write_text(NAMED)
    _refused([str(root / "s.toml"), "--out", str(mnt / "ds")], ["kB free", "allowed a place with at least"],
             root, capsys)


def test_refused_on_a_read_only_filesystem_new_and_resumed(mount, box, capsys):
    root, _ = box
    mnt = mount("4m")
    (root / "s.toml").write_text(NAMED)
    _dataset(mnt / "ds", root / "s.toml", n=1)
    _readonly(mnt)
    for out, args in ((mnt / "new", []), (mnt / "ds", ["--resume"]), (mnt / "ds", ["--force"]),
                      (mnt / "ds", ["--figures-only"])):
        _refused([str(root / "s.toml"), "--out", str(out), *args], ["on a read-only filesystem"], root, capsys)


def test_a_disk_that_fills_up_mid_sweep_keeps_whole_parts_and_says_so(mount, box, capsys):
    """unwritten: the trajectories (1.4 MB a run) do not fit; exit 4 naming the part, no temporary left, the
    dataset resumable."""
    root, _ = box
    mnt = mount("3m")
    (mnt / "filler").write_bytes(b"\0" * 1_800_000)
    spec = root / "s.toml"
    spec.write_text("name = 'full'\nscene = 'paper'\nt_end = 0.3\n[record]\ntrajectory = true\ndt = 1e-5\n"
                    "[grid]\nchi = [0.8, 0.9]\n")
    code, out, err = _cli(["sweep", str(spec), "--workers", "1", "--out", str(mnt / "ds")], capsys)
    assert code == 4 and "Traceback" not in out + err, err
    assert "No space left on device" in err and "part-000000.parquet" in err and "--resume" in err
    assert not [p for p in (mnt / "ds").rglob(".*")]                       # no temporary, no lock
    assert dataset.read_meta(mnt / "ds")["name"] == "full"
    for sub in ("runs", "arrays"):
        for part in dataset.parts(mnt / "ds" / sub):
            dataset.read_part(part)                                        # whatever landed is whole
    (mnt / "filler").unlink()
    code, out, err = _cli(["sweep", str(spec), "--workers", "1", "--out", str(mnt / "ds"), "--resume",
                           "--no-figures"], capsys)
    assert code == 0 and dataset.read_runs(mnt / "ds").num_rows == 2, err


def test_the_corpus_is_large():
    n = (len(REFUSED_SPECS) + 1 + len(REFUSED_OPTIONS) + len(REFUSED_OUTS) + 1 + len(SCHEDULERS) + 1 + len(BROKEN)
         + len(FIGURES_ONLY) + 7 + 1 + 1 + 1 + 1 + 1 + 1 + 1)
    assert n >= 80, n
