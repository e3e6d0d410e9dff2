"""A Dask scheduler that cannot hang the run: dead, silent and garbage peers, and a
cluster that takes too long. Every fake peer listens on 127.0.0.1 only."""

import asyncio
import pickle
import socket
import struct
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest

from fwmr_drake.app.execution import Execution, check_scheduler

ROOT = Path(__file__).parent.parent
LOOPBACK = "127.0.0.1"


@contextmanager
def _fake_peer(behaviour: str):
    """A TCP server on 127.0.0.1 and a free port: ``dead`` (nothing listens),
    ``silent`` (accepts and never sends), ``garbage`` (answers with HTTP), ``closing``
    (accepts and hangs up), ``junk`` (sends a real Dask handshake, then junk). Yields
    its ``tcp://`` address."""
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind((LOOPBACK, 0))
    port = server.getsockname()[1]
    if behaviour == "dead":
        server.close()              # the port is free again: connections are refused
        yield f"tcp://{LOOPBACK}:{port}"
        return
    server.listen(8)
    server.settimeout(0.2)
    stop, accepted = threading.Event(), []

    def serve():
        while not stop.is_set():
            try:
                peer, _ = server.accept()
            except OSError:
                continue
            accepted.append(peer)
            if behaviour == "garbage":
                peer.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 4)
            elif behaviour == "closing":
                peer.close()
            elif behaviour == "junk":
                peer.sendall(_dask_handshake())
                peer.settimeout(1.0)
                try:
                    peer.recv(1 << 16)          # the client's handshake
                except OSError:
                    pass
                peer.sendall(struct.pack("<Q", 24) + b"\xff" * 24)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://{LOOPBACK}:{port}"
    finally:
        stop.set()
        thread.join()
        for peer in accepted:
            peer.close()
        server.close()


def _dask_handshake() -> bytes:
    """The first message a Dask scheduler sends, framed as Dask's TCP comm frames it."""
    from distributed.comm.tcp import _add_frames_header
    from distributed.comm.utils import to_frames
    info = {"compression": None, "python": tuple(sys.version_info)[:3],
            "pickle-protocol": pickle.HIGHEST_PROTOCOL}
    frames, _, _ = _add_frames_header(asyncio.run(to_frames(info)))
    return b"".join(bytes(frame) for frame in frames)


@pytest.mark.slow
@pytest.mark.parametrize("behaviour, message", [
    ("dead", "cannot connect"), ("silent", "no Dask handshake within 0.5 s"),
    ("garbage", "not a Dask scheduler"), ("closing", "closed the connection"),
])
def test_a_bad_peer_is_one_value_error_within_the_timeout(behaviour, message):
    with _fake_peer(behaviour) as address:
        with pytest.raises(ValueError, match=message) as error:
            check_scheduler(address, timeout=0.5)
    assert address in str(error.value) and "--scheduler" in str(error.value)


@pytest.mark.slow
@pytest.mark.parametrize("behaviour", ["dead", "silent", "garbage",
                                       pytest.param("junk", marks=pytest.mark.slow)])
def test_the_cli_exits_2_with_one_line(behaviour, tmp_path):
    """The commands that once hung, allocated 3 EiB or printed a ``__del__`` traceback
    (the last, a peer that shakes hands and then sends junk, through the half-made
    client; the subprocess's timeout only guards against a hang)."""
    if behaviour == "junk":
        pytest.importorskip("distributed")
    with _fake_peer(behaviour) as address:
        completed = subprocess.run(
            [sys.executable, "run.py", "study", "alpha", "--alphas", "0.75", "--no-cache",
             "--scheduler", address, "--out", str(tmp_path)],
            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert completed.returncode == 2, completed.stderr
    error = completed.stderr.strip().splitlines()
    assert len(error) == 1 and "--scheduler" in error[0], completed.stderr


@pytest.mark.parametrize("address", ["http://127.0.0.1:8786", "tcp://127.0.0.1",
                                     "tcp://127.0.0.1:99999", "tls://127.0.0.1:8786"])
def test_a_malformed_address_is_refused_before_any_work(address):
    with pytest.raises(ValueError, match="--scheduler must be tcp://HOST:PORT"):
        Execution(scheduler=address, cache_dir=None)


def test_a_bad_peer_fails_the_execution_on_construction():
    with _fake_peer("garbage") as address:
        with pytest.raises(ValueError, match="not a Dask scheduler"):
            Execution(scheduler=address, cache_dir=None)


@dataclass(frozen=True)
class _Slow:
    seconds: float

    def run(self):
        time.sleep(self.seconds)
        return self.seconds


@pytest.mark.slow
def test_every_gather_has_a_timeout():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", host=LOOPBACK,
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith(f"tcp://{LOOPBACK}:")
        check_scheduler(cluster.scheduler_address)     # a real scheduler passes
        execution = Execution(scheduler=cluster.scheduler_address, cache_dir=None,
                              progress=False, task_timeout=0.5)
        assert execution.map([_Slow(0.0)]) == [0.0]
        with pytest.raises(ValueError, match=r"no result within 0.5 s"):
            execution.map([_Slow(3.0)])   # without the timeout it would return 3.0
