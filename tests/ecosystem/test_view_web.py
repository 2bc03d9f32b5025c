"""Issue 33: ``dde view --web RESULT`` serves the recording in rerun's own web viewer and
prints the URL; a real headless Chromium (Debian's ``chromium``, driven over the DevTools
protocol on a pipe: tests/helpers_browser.py) opens it, and the recording is loaded in the
viewer: the viewer hands back the recording it holds (``WebHandle.save_recording``), whose
entities are the file's, and it has not panicked. The screenshot is kept in
``.test-output/view-web/`` of the checkout (and the test's tmp_path). Skipped, saying why,
where no browser is installed (``.ci/run`` installs one with apt-get)."""

from __future__ import annotations

import base64
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from tests.helpers_browser import Browser, find_chromium

REPO = Path(__file__).resolve().parents[2]
OUTPUT = REPO / ".test-output" / "view-web"
GUARD = 120  # s: hang guards, not timing assertions

# run before the page's own scripts: keep the viewer's handle (WebHandle.start) and the
# page's errors where the test can read them
HOOK = """
(() => {
  window.__dde_errors = [];
  const error = console.error;
  console.error = function (...a) { window.__dde_errors.push(a.map(String).join(' '));
                                    return error.apply(this, a); };
  window.addEventListener('error', (e) => window.__dde_errors.push(String(e.message)));
  function hook() {
    if (window.__dde_hooked || typeof wasm_bindgen === 'undefined') return;
    const P = wasm_bindgen.WebHandle.prototype, start = P.start;
    P.start = function (c) { window.__dde_handle = this; return start.call(this, c); };
    window.__dde_hooked = true;
  }
  for (const name of ['instantiateStreaming', 'instantiate', 'compileStreaming', 'compile']) {
    const orig = WebAssembly[name];
    WebAssembly[name] = function (...a) {
      try { hook(); } catch (e) {}
      return orig.apply(this, a);
    };
  }
})();
"""
SAVED = """(() => { let u;
  try { u = window.__dde_handle.save_recording(); } catch (e) { return ''; }
  let s = ''; for (let i = 0; i < u.length; i += 0x8000)
    s += String.fromCharCode.apply(null, u.subarray(i, i + 0x8000));
  return btoa(s); })()"""


def _dde() -> list[str]:
    exe = Path(sys.executable).with_name("dde")
    return [str(exe)] if exe.exists() else [sys.executable, "-c",
                                            "from dde.cli import main; main()"]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_view_without_a_display_says_how_to_serve_it_to_a_browser(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from dde.cli.main import app

    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "recording.rrd").write_bytes(b"")
    for var in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    res = CliRunner().invoke(app, ["view", str(tmp_path / "r")])
    assert res.exit_code == 2
    assert "no display" in res.output and f"dde view --web {tmp_path / 'r'}" in res.output
    printed = CliRunner().invoke(app, ["view", "--web", "--print", str(tmp_path / "r"),
                                       "--web-port", "1", "--port", "2"])
    assert printed.exit_code == 0, printed.output
    assert "--serve-web" in printed.output and "?url=rerun%2Bhttp" in printed.output


@pytest.fixture(scope="module")
def browser_exe() -> str:
    exe = find_chromium()
    if exe is None:
        pytest.skip("no Chromium installed (apt-get install -y chromium: .ci/run does it "
                    "where it can; this machine has none)")
    return exe


def test_view_web_serves_the_recording_to_a_headless_browser(browser_exe, tmp_path):
    from dde.io.recording import read_recording_entities

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DDE_DEBUG")}
    env.update(OPENBLAS_NUM_THREADS="1", RERUN="on")
    run = subprocess.run([*_dde(), "run", "thesis:fig-4.4-wheel2d-bump", "-q"], cwd=tmp_path,
                         env=env, capture_output=True, text=True, timeout=GUARD)
    assert run.returncode == 0, run.stderr
    result = tmp_path / "results" / "fig-4.4-wheel2d-bump"
    expected = read_recording_entities(result / "recording.rrd")
    web, grpc = _free_port(), _free_port()
    server = subprocess.Popen([*_dde(), "view", "--web", "results/fig-4.4-wheel2d-bump",
                               "--web-port", str(web), "--port", str(grpc)], cwd=tmp_path,
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    shot = tmp_path / "view-web.png"
    try:
        url = None
        deadline = time.monotonic() + GUARD
        while url is None and time.monotonic() < deadline:
            line = server.stdout.readline()
            if not line:
                break
            if line.strip().startswith("http://"):
                url = line.strip()
        assert url, f"no URL printed: {server.stderr.read() if server.poll() else ''}"
        assert url == (f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"
                       f"{grpc}%2Fproxy")
        with urllib.request.urlopen(url, timeout=30) as page:  # the viewer is served
            assert page.status == 200 and b"re_viewer" in page.read()
        with Browser(browser_exe, timeout=GUARD) as browser:
            browser.open(url, before_load=HOOK)
            assert browser.wait_for("!!window.__dde_handle", GUARD), "the viewer never started"
            loaded: set[str] = set()
            deadline = time.monotonic() + GUARD
            while not expected <= loaded and time.monotonic() < deadline:
                data = browser.evaluate(SAVED)
                if data:
                    back = tmp_path / "in-the-viewer.rrd"
                    back.write_bytes(base64.b64decode(data))
                    try:
                        loaded = read_recording_entities(back)
                    except Exception:  # noqa: BLE001 - a recording still arriving
                        loaded = set()
                if not expected <= loaded:
                    browser.pump(1.0)
            # the recording is loaded in the viewer: every entity of the file, listed
            assert expected <= loaded, sorted(expected - loaded)
            assert {"world/ground", "world/robot/wheel", "plots/positions"} <= loaded
            assert browser.evaluate("window.__dde_handle.has_panicked()") is False
            browser.pump(1.0)  # a few frames drawn
            browser.screenshot(shot)
            errors = browser.evaluate("window.__dde_errors")
        # the page's own errors, if any: fetches of rerun.io's resources without a network
        assert all("panicked" not in e and "crashed" not in e for e in errors), errors
        assert shot.stat().st_size > 20_000  # a rendered page, not a blank one
        OUTPUT.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, OUTPUT / shot.name)
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
    assert server.returncode == 0, server.stderr.read()
