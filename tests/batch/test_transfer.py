"""Run outputs returned by a worker: packing, verified atomic publishing, and the checks
of a Dask scheduler address and of the workers' code (dde.batch.transfer/executors)."""

from __future__ import annotations

import json
import socket
import struct
import threading
from pathlib import Path

import pytest

from dde.batch.executors import check_workers, code_identity, probe_scheduler
from dde.batch.transfer import RunBundle, TransferError, missing_outputs, pack, publish
from dde.errors import SpecError
from dde.io.store import file_checksums, is_up_to_date

H = "0123456789abcdef"
# a scheduler's HTTP server (health, metrics) listens on 8787 unless told otherwise, and
# falls back with a warning when another scheduler has it (two pytest-xdist workers):
# any free port on the loopback, and no dashboard
NO_FIXED_PORT = {"dashboard": False, "dashboard_address": "127.0.0.1:0"}


def _result(folder: Path, h: str = H, complete: bool = True) -> Path:
    folder.mkdir(parents=True)
    (folder / "trajectory.h5").write_bytes(b"\x89HDF\r\n" + bytes(range(256)) * 40)
    (folder / "summary.csv").write_text("name,x\nr,1.5\n")
    (folder / "run.json").write_text(json.dumps(
        {"spec_hash": h, "complete": complete, "files": file_checksums(folder)}))
    return folder


def test_a_packed_result_publishes_byte_identical_and_up_to_date(tmp_path):
    src = _result(tmp_path / "worker" / H)
    bundle = pack(src, H)
    assert set(bundle.files) == {"trajectory.h5", "summary.csv", "run.json"}
    assert bundle.nbytes == sum(p.stat().st_size for p in src.iterdir())
    dest = publish(bundle, tmp_path / "client" / "runs")
    assert dest == tmp_path / "client" / "runs" / H
    for p in src.iterdir():
        assert (dest / p.name).read_bytes() == p.read_bytes()
    assert is_up_to_date(dest, H) and missing_outputs(dest, H) == []
    # publishing again replaces the result atomically and leaves no temporary folder
    publish(bundle, tmp_path / "client" / "runs")
    assert [p.name for p in (tmp_path / "client" / "runs").iterdir()] == [H]


@pytest.mark.parametrize("change, words", [
    (lambda f: f.pop("trajectory.h5"), "listed in run.json but was not sent"),
    (lambda f: f.__setitem__("trajectory.h5", f["trajectory.h5"][:-1]), "another checksum"),
    (lambda f: f.__setitem__("../escape", b"x"), "refused file names"),
    (lambda f: f.__setitem__(".lock", b"x"), "refused file names"),
    (lambda f: f.pop("run.json"), "run.json is missing"),
    (lambda f: f.__setitem__("run.json", b"{not json"), "unreadable"),
])
def test_a_damaged_or_hostile_bundle_publishes_nothing(tmp_path, change, words):
    bundle = pack(_result(tmp_path / "worker" / H), H)
    files = dict(bundle.files)
    change(files)
    runs = tmp_path / "client" / "runs"
    with pytest.raises(TransferError, match=words):
        publish(RunBundle(H, files), runs)
    assert not runs.exists() or list(runs.iterdir()) == []
    assert not (tmp_path / "escape").exists()


def test_only_a_spec_hash_folder_name_is_accepted(tmp_path):
    bundle = pack(_result(tmp_path / "worker" / H), H)
    for name in ("../x", "results", H + "/x", ""):
        with pytest.raises(TransferError, match="folder name"):
            publish(RunBundle(name, bundle.files), tmp_path / "runs")
    assert publish(RunBundle(H + "-failed", bundle.files), tmp_path / "runs").name == \
        H + "-failed"


def test_missing_outputs_names_what_keeps_a_folder_from_being_the_result(tmp_path):
    folder = _result(tmp_path / H)
    assert missing_outputs(folder, H) == []
    assert missing_outputs(tmp_path / "nowhere", H) == ["the run folder itself"]
    assert "spec_hash" in missing_outputs(folder, "f" * 16)[0]
    (folder / "summary.csv").write_text("edited")
    assert missing_outputs(folder, H) == ["summary.csv (checksum differs)"]
    (folder / "trajectory.h5").unlink()
    assert missing_outputs(folder, H) == ["summary.csv (checksum differs)", "trajectory.h5"]
    (folder / "run.json").unlink()
    assert missing_outputs(folder, H) == ["run.json"]
    incomplete = _result(tmp_path / "partial", complete=False)
    assert missing_outputs(incomplete, H) == ["run.json (complete is not true)"]


# --------------------------------------------------------------------------- the scheduler


class Peer:
    """A TCP server on loopback that answers each connection with ``answer`` (None:
    stays silent until the client hangs up; b"": closes at once)."""

    def __init__(self, answer: bytes | None):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen()
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.answer = answer
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            if self.answer == b"":
                conn.close()
                continue
            if self.answer is not None:
                conn.sendall(self.answer)
            try:
                conn.recv(1)  # hold the connection open until the client leaves
            except OSError:
                pass
            conn.close()

    def close(self):
        self.sock.close()


@pytest.mark.parametrize("answer, words", [
    (None, "sent no Dask handshake"),  # a silent peer, or an HTTP server awaiting a request
    (b"HTTP/1.1 400 Bad Request\r\n\r\n", "not a Dask handshake"),
    (struct.pack("<QQ", 3 << 60, 1), "not a Dask handshake"),  # the 3 EiB allocation
    (b"", "closed the connection"),
])
def test_an_address_without_a_dask_scheduler_is_refused_promptly(answer, words):
    peer = Peer(answer)
    # a silent peer is refused after the timeout; a peer that answers, at its answer (the
    # timeout is then a guard: on a loaded machine the peer's thread may start late)
    timeout = 0.5 if answer is None else 60.0
    try:
        with pytest.raises(SpecError, match=words) as info:
            probe_scheduler(peer.address, timeout=timeout)
        assert info.value.path == "--scheduler"
    finally:
        peer.close()


def test_a_closed_port_and_a_malformed_address_are_input_errors():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(SpecError, match="cannot connect"):
        probe_scheduler(f"tcp://127.0.0.1:{port}", timeout=0.5)
    for bad in ("tcp://host", "tcp://:8786", "tcp://host:99999", "host:port"):
        with pytest.raises(SpecError, match="tcp://host:port"):
            probe_scheduler(bad, timeout=0.5)
    probe_scheduler("tls://10.0.0.1:8786")  # not probed: distributed's own TLS handshake


def test_a_real_scheduler_passes_the_probe():
    distributed = pytest.importorskip("distributed")
    import asyncio

    async def main():
        async with distributed.Scheduler(host="127.0.0.1", port=0, **NO_FIXED_PORT) as s:
            await asyncio.get_running_loop().run_in_executor(None, probe_scheduler, s.address,
                                                             60.0)  # a guard: it answers at once

    asyncio.run(main())


def test_workers_with_other_code_are_refused_naming_the_worker():
    mine = code_identity()
    same = {"identity": mine, "hashes": ["a" * 16], "host": "h1"}
    check_workers({"tcp://1:1": same}, ["a" * 16])
    other = {**same, "identity": {**mine, "code": "0" * 16}, "host": "h2"}
    with pytest.raises(SpecError, match=r"worker tcp://2:2 \(h2\).*code '0{16}'"):
        check_workers({"tcp://1:1": same, "tcp://2:2": other}, ["a" * 16])
    with pytest.raises(SpecError, match="model or controller code differs"):
        check_workers({"tcp://1:1": {**same, "hashes": ["b" * 16]}}, ["a" * 16])


def test_the_python_api_sweeps_on_a_notebook_local_cluster(tmp_path):
    """README "Sweeps on a cluster": dde.sweep(..., scheduler=cluster.scheduler_address)."""
    distributed = pytest.importorskip("distributed")
    import dde
    from tests.batch.test_sweep import BASE

    raw = {**BASE, "horizon": {"t_end": 0.2, "dt": 0.01},
           "sweep": {"name": "notebook", "parameters": {"model.params.k": [100.0, 400.0]}}}
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  scheduler_kwargs=NO_FIXED_PORT) as cluster:
        res = dde.sweep(raw, results=tmp_path, scheduler=cluster.scheduler_address)
    assert res.ok and res.ran == 2 and res.returned_bytes > 0
    assert "returned to the client" in res.backend
    for h in res.table["spec_hash"]:
        assert missing_outputs(tmp_path / "notebook" / "runs" / h, h) == []
