"""The dask cluster a sweep runs on: a scheduler by address, or a LocalCluster: ``connect(address, n, timeout)``.

Before dask is given an address, ``probe`` checks that a dask scheduler speaks there: a dask peer sends its
handshake (one frame: an 8-byte length, then the msgpack of compression, python and pickle-protocol) as soon as
it accepts, so the probe reads that frame, bounded in size and in time, and answers with it. A listener that
accepts and never speaks, an HTTP or SSH server, or a port that closes is refused by name within ``timeout``;
dask itself would wait for the handshake without a deadline, or allocate what a stranger's first 8 bytes ask
for. The whole connection (probe, client, registration) runs under one deadline: ``--timeout`` counts from the
first byte.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import socket
import struct
import threading
import time

ADDRESS = re.compile(r"^(?:(tcp|tls)://)?(\[[0-9A-Fa-f:]+\]|[A-Za-z0-9.-]+):(\d{1,5})$")
MAX_TIMEOUT = 86400.0          # s: --timeout is at most a day
HANDSHAKE_LIMIT = 1 << 16      # bytes: a dask handshake is ~60; a stranger's length word is not believed beyond this
EXAMPLE = "e.g. tcp://127.0.0.1:8786"
GRACE = 0.5                    # s: the whole connection's deadline beyond --timeout, for the probe to say why


class ClusterError(Exception):
    """The scheduler address is malformed, or no dask scheduler answered there in time."""


def check_address(address: str) -> str:
    """``[tcp://|tls://]HOST:PORT`` -> ``scheme://HOST:PORT``; ClusterError naming the address otherwise."""
    m = ADDRESS.match(address.strip()) if isinstance(address, str) else None
    if not m or not 1 <= int(m.group(3)) <= 65535:
        raise ClusterError(f"--scheduler {address!r}: allowed [tcp://|tls://]HOST:PORT with PORT 1..65535, {EXAMPLE}")
    return f"{m.group(1) or 'tcp'}://{m.group(2)}:{m.group(3)}"


def check_timeout(seconds) -> float:
    """``--timeout``: seconds, finite and in (0, MAX_TIMEOUT]; ClusterError naming the value otherwise."""
    ok = isinstance(seconds, (int, float)) and not isinstance(seconds, bool) and math.isfinite(seconds) and \
        0 < seconds <= MAX_TIMEOUT
    if not ok:
        raise ClusterError(f"--timeout {seconds!r}: allowed a number of seconds > 0 and <= {MAX_TIMEOUT:g} (a day)")
    return float(seconds)


def _tls_context():
    """The client's TLS context from dask's configuration (distributed.comm.tls.*), or None if none is set."""
    from distributed.security import Security

    return Security().get_connection_args("client").get("ssl_context")


def _read(sock: socket.socket, n: int, deadline: float) -> bytes:
    buf = b""
    while len(buf) < n:
        sock.settimeout(max(deadline - time.monotonic(), 1e-3))
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionResetError("the peer closed the connection")
        buf += chunk
    return buf


def _handshake(frame: bytes) -> dict | None:
    """The dask handshake a frame holds (its body after the length word), or None."""
    from distributed.protocol import loads
    from distributed.protocol.utils import unpack_frames

    try:
        frames, extra = unpack_frames(frame, partial=True)
        if extra:
            return None
        msg = loads(frames, deserialize=False)
    except Exception:   # anything a stranger sends that is not dask's framing and msgpack
        return None
    return msg if isinstance(msg, dict) and {"compression", "python"} <= set(msg) else None


def _dial(host: str, port: int, deadline: float, where: str, timeout: float) -> socket.socket:
    """A TCP connection to host:port, retried until the deadline while nothing listens (a scheduler starting)."""
    wait = 0.05
    while True:
        left = deadline - time.monotonic()
        try:
            return socket.create_connection((host, port), timeout=max(left, 1e-3))
        except socket.gaierror as exc:
            raise ClusterError(f"{where}: the host is not known ({exc.strerror or exc}); allowed the address of a "
                               f"running dask scheduler, {EXAMPLE}") from None
        except OSError as exc:   # refused, unreachable, timed out: a scheduler may be on its way
            if deadline - time.monotonic() <= wait:
                reason = "nothing accepted a connection" if isinstance(exc, TimeoutError) else \
                    exc.strerror or exc.__class__.__name__
                raise ClusterError(f"{where}: no dask scheduler answered within {timeout:g} s ({reason}); allowed "
                                   f"the address of a running dask scheduler, {EXAMPLE}") from None
            time.sleep(wait)
            wait = min(2 * wait, 1.0)


def probe(address: str, timeout: float, shown: str | None = None) -> None:
    """Check, within ``timeout`` s, that a dask peer speaks at ``address`` (``scheme://HOST:PORT``); ``shown``:
    the address as the user wrote it, for the messages."""
    scheme, _, rest = address.partition("://")
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    deadline = time.monotonic() + timeout
    where = f"--scheduler {shown or address!r}"
    context = None
    if scheme == "tls":
        context = _tls_context()
        if context is None:
            raise ClusterError(f"{where}: tls:// needs dask's TLS configuration (distributed.comm.tls.ca-file, "
                               "distributed.comm.tls.client.cert and .key); allowed tcp://HOST:PORT, or tls:// with "
                               "that configuration")
    sock = _dial(host, int(port), deadline, where, timeout)
    try:
        if context is not None:
            sock.settimeout(max(deadline - time.monotonic(), 1e-3))
            sock = context.wrap_socket(sock, server_hostname=host)
        head = _read(sock, 8, deadline)
        (n,) = struct.unpack("Q", head)   # dask's length word: native order
        if not 0 < n <= HANDSHAKE_LIMIT:
            raise ClusterError(f"{where}: the server there does not speak dask's protocol (it sent {head!r} for a "
                               f"handshake: an HTTP, SSH or other server?); allowed the address of a dask scheduler, "
                               f"{EXAMPLE}")
        body = _read(sock, n, deadline)
        if _handshake(body) is None:
            raise ClusterError(f"{where}: the server there does not speak dask's protocol (its first {8 + n} bytes "
                               f"are no dask handshake); allowed the address of a dask scheduler, {EXAMPLE}")
        with contextlib.suppress(OSError):
            sock.sendall(head + body)   # our half of the handshake: the scheduler sees a client that left
    except TimeoutError:
        raise ClusterError(f"{where}: a connection was accepted but no dask handshake came within {timeout:g} s "
                           f"(not a dask scheduler, or a stalled one); allowed the address of a running dask "
                           f"scheduler, {EXAMPLE}") from None
    except OSError as exc:
        raise ClusterError(f"{where}: the connection failed during dask's handshake ({exc.__class__.__name__}: "
                           f"{exc}); allowed the address of a running dask scheduler, {EXAMPLE}") from None
    finally:
        sock.close()


def _within(seconds: float, what: str, make):
    """``make()`` on a daemon thread, waited for ``seconds`` s: its result, its exception, or ClusterError. A
    result that arrives after the deadline is closed."""
    box: dict = {}
    done = threading.Event()
    lock = threading.Lock()

    def target():
        try:
            value = make()
        except BaseException as exc:   # handed to the caller
            box["error"] = exc
        else:
            with lock:
                if box.get("late"):
                    with contextlib.suppress(Exception):
                        value.close()
                    return
                box["value"] = value
        done.set()

    threading.Thread(target=target, name="selfimpact-sweep-connect", daemon=True).start()
    if not done.wait(seconds):
        with lock:
            if "value" not in box:
                box["late"] = True
                raise ClusterError(what)
    if "error" in box:
        raise box["error"]
    return box["value"]


def _client(address: str, scheduler: str, timeout: float):
    """A Client to the scheduler at ``address``, every wait inside ``timeout`` s."""
    from distributed import Client

    t0 = time.monotonic()
    stalled = (f"--scheduler {scheduler!r}: no dask scheduler answered within {timeout:g} s; allowed the address of "
               f"a running dask scheduler, {EXAMPLE}")

    def make():
        probe(address, timeout, scheduler)
        left = max(timeout - (time.monotonic() - t0), 0.1)
        return Client(address, timeout=f"{left}s")

    try:
        return _within(timeout + GRACE, stalled, make)   # the probe's own, more precise, message comes first
    except ClusterError:
        raise
    except (OSError, TimeoutError) as exc:   # dask's own wait after the handshake (CommClosedError is an OSError)
        raise ClusterError(stalled.replace("; allowed", f" ({exc.__class__.__name__}); allowed")) from None
    except Exception as exc:   # a dask peer that is no scheduler (a worker, a nanny) answers the client's calls wrongly
        first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else ""
        raise ClusterError(f"--scheduler {scheduler!r}: the dask server there did not take a client (a worker or a "
                           f"nanny rather than a scheduler?): {exc.__class__.__name__}: {first}; allowed the address "
                           f"of a dask scheduler, {EXAMPLE}") from None


@contextlib.contextmanager
def connect(scheduler: str | None, workers: int | None, *, timeout: float = 20.0):
    """A dask Client: to the scheduler at ``scheduler`` (waiting for ``workers`` workers when given), or to
    a new LocalCluster of ``workers`` processes (default: one per core), one thread each, on 127.0.0.1.
    ``timeout`` [s] bounds every wait for the scheduler and its workers."""
    from distributed import Client, LocalCluster

    timeout = check_timeout(timeout)
    cluster = None
    if scheduler:
        address = check_address(scheduler)
        client = _client(address, scheduler, timeout)
        if workers:
            try:
                client.wait_for_workers(workers, timeout=timeout)
            except TimeoutError:
                have = len(client.scheduler_info(n_workers=-1)["workers"])
                client.close()
                raise ClusterError(f"--workers {workers}: the scheduler at {address} has {have} workers after "
                                   f"{timeout:g} s; allowed at most the workers it has") from None
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
