"""``dde view results/<name>``: open a run's recording in the bundled rerun viewer, or with
``--web`` serve it in rerun's own web viewer (the pinned rerun-sdk ships it) for a
browser on this machine or, through an SSH tunnel, on another one (registered in
:mod:`dde.cli.main`)."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import sys
from pathlib import Path
from typing import Annotated
from urllib.parse import quote

import typer

WEB_PORT = 9090  # rerun's defaults: the web viewer over HTTP, and its gRPC proxy
GRPC_PORT = 9876
READY_S = 60.0  # s: rerun prints its web viewer's address within this (a hang guard)


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


def rerun_executable() -> list[str]:
    """The ``rerun`` of this environment (it matches the SDK that wrote the file): the
    viewer binary that rerun-sdk ships (``rerun_cli/rerun``) itself, not the Python script
    in front of it, which starts the binary as a child of its own (ending that script left
    the server running), else the script, else ``rerun`` on the PATH."""
    import importlib.util

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        binary = Path(spec.origin).with_name("rerun")
        if binary.is_file() and os.access(binary, os.X_OK):
            return [str(binary)]
    exe = Path(sys.executable).with_name("rerun")
    return [str(exe)] if exe.is_file() else [shutil.which("rerun") or "rerun"]


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
                or sys.platform == "darwin")


def free_port(preferred: int, bind: str) -> int:
    """``preferred`` if nothing listens there on ``bind``, else a free port."""
    for port in (preferred, 0):
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind((bind if bind not in ("0.0.0.0", "") else "", port))
            except OSError:
                continue
            return s.getsockname()[1]
    raise OSError(f"no free port on {bind}")


def web_url(host: str, web_port: int, grpc_port: int) -> str:
    """The address that opens the recording in rerun's web viewer: the viewer's page,
    told where its gRPC proxy (serving the recording) is."""
    proxy = f"rerun+http://{host}:{grpc_port}/proxy"
    return f"http://{host}:{web_port}/?url={quote(proxy, safe='')}"


def serve_command(rrd: Path, bind: str, web_port: int, grpc_port: int) -> list[str]:
    return [*rerun_executable(), "--serve-web", "--bind", bind, "--web-viewer-port",
            str(web_port), "--port", str(grpc_port), str(rrd)]


def view(
    result: Annotated[Path, typer.Argument(help="results/<name> (or its recording.rrd)")],
    print_only: Annotated[bool, typer.Option(
        "--print", help="print the viewer command instead of starting it")] = False,
    web: Annotated[bool, typer.Option(
        "--web", help="serve the recording in rerun's web viewer and print the URL to open "
                      "(headless machines, clusters: no display needed)")] = False,
    bind: Annotated[str, typer.Option(
        help="--web: the address to listen on (0.0.0.0: every interface)")] = "127.0.0.1",
    web_port: Annotated[int, typer.Option(
        "--web-port", help="--web: the web viewer's HTTP port (a free one if taken)")]
    = WEB_PORT,
    port: Annotated[int, typer.Option(
        "--port", help="--web: the port of the gRPC proxy that serves the recording "
                       "(a free one if taken)")] = GRPC_PORT,
) -> None:
    """Open the recording of a result in the rerun viewer matching the pinned rerun-sdk
    (the same as ``rerun results/<name>/recording.rrd``); with --web, serve it in rerun's
    web viewer (``rerun --serve-web``) until Ctrl-C and print the URL to open."""
    rrd = result / "recording.rrd" if result.is_dir() else result
    if not rrd.is_file() or rrd.suffix != ".rrd":
        _err(f"error: result: no recording at {rrd} (run it with the recording on: "
             "outputs.rerun: true, without --no-recording)")
        raise typer.Exit(2)
    if web:
        _serve_web(rrd, bind, web_port, port, print_only)
        return
    cmd = [*rerun_executable(), str(rrd)]
    if print_only:
        typer.echo(" ".join(cmd))
        return
    if not has_display():
        _err("error: no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY unset). "
             f"Serve it to a browser instead: dde view --web {result} (prints the URL; from "
             "another machine through ssh -L 9090:localhost:9090 -L 9876:localhost:9876), "
             f"or copy the file to a machine with a display and run: rerun {rrd.name}")
        raise typer.Exit(2)
    os.execv(cmd[0], cmd)  # the viewer replaces this process


def _serve_web(rrd: Path, bind: str, web_port: int, grpc_port: int, print_only: bool) -> None:
    import subprocess
    import threading

    for value, option in ((web_port, "--web-port"), (grpc_port, "--port")):
        if not 0 < value < 65536:
            _err(f"error: {option}: a port is 1..65535 (got {value})")
            raise typer.Exit(2)
    try:
        web_port = free_port(web_port, bind)
        grpc_port = free_port(grpc_port, bind)
    except OSError as exc:
        _err(f"error: --bind: cannot listen on {bind} ({exc})")
        raise typer.Exit(2) from None
    cmd = serve_command(rrd, bind, web_port, grpc_port)
    host = "localhost" if bind in ("0.0.0.0", "::", "") else bind
    url = web_url(host, web_port, grpc_port)
    if print_only:
        typer.echo(" ".join(cmd))
        typer.echo(url)
        return
    env = {**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "info")}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=env, preexec_fn=_end_with_parent())
    ready = threading.Event()
    log: list[str] = []

    def read() -> None:  # rerun's log: its readiness line, and any failure
        assert proc.stderr is not None
        for line in proc.stderr:
            log.append(line)
            if "Hosting a web-viewer" in line:
                ready.set()
        ready.set()  # it ended

    threading.Thread(target=read, daemon=True).start()
    try:  # SIGTERM is an interrupt in the dde command (cli.main): the server goes too
        ready.wait(READY_S)
        if proc.poll() is not None or not any("Hosting a web-viewer" in ln for ln in log):
            tail = "".join(log[-5:]).strip()
            _err(f"error: rerun --serve-web did not start ({tail or 'no output'})")
            raise typer.Exit(3)
        typer.echo(f"serving {rrd} in rerun's web viewer; open:\n  {url}")
        typer.echo(f"(from another machine: ssh -L {web_port}:localhost:{web_port} -L "
                   f"{grpc_port}:localhost:{grpc_port} <this host>, then the same URL; "
                   "Ctrl-C stops)")
        sys.stdout.flush()
        proc.wait()
        raise typer.Exit(0 if proc.returncode in (0, -signal.SIGTERM) else 3)
    except KeyboardInterrupt:
        raise typer.Exit(0) from None
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _end_with_parent():
    """On Linux, a ``preexec_fn`` that has the kernel send SIGTERM to the server when dde
    ends, however it ends (SIGKILL included: no orphaned ``rerun --serve-web`` holding a
    core and the ports); None elsewhere."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None
    pr_set_pdeathsig = 1

    def preexec() -> None:
        libc.prctl(pr_set_pdeathsig, signal.SIGTERM, 0, 0, 0)

    return preexec
