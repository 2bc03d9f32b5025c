"""A headless Chromium driven over the DevTools protocol on a pipe (``--remote-debugging-
pipe``: JSON messages, NUL-separated, on file descriptors 3 and 4), with the standard
library only: no Playwright, no WebSocket client, no browser download.

``Browser(exe).open(url)`` loads a page; :meth:`Browser.evaluate` runs JavaScript in it,
:meth:`Browser.screenshot` returns a PNG; console messages and uncaught exceptions are
collected in :attr:`Browser.console` and :attr:`Browser.exceptions`.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--no-first-run", "--enable-unsafe-swiftshader", "--mute-audio",
         "--disable-dev-shm-usage", "--window-size=1000,640"]


def find_chromium() -> str | None:
    """Debian's ``chromium`` (or another Chromium/Chrome on PATH)."""
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


class BrowserError(RuntimeError):
    pass


class Browser:
    def __init__(self, exe: str, timeout: float = 60.0):
        self.profile = tempfile.mkdtemp(prefix="dde-chromium-")  # a new empty profile
        to_child_r, self._w = os.pipe()
        self._r, from_child_w = os.pipe()
        def fds_3_and_4() -> None:  # the child reads the protocol on fd 3, writes on 4
            a, b = os.dup(to_child_r), os.dup(from_child_w)  # above 4: no clobbering
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={self.profile}", "--remote-debugging-pipe",
             "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(3, 4, to_child_r, from_child_w), preexec_fn=fds_3_and_4)
        os.close(to_child_r)
        os.close(from_child_w)
        self.timeout = timeout
        self._id = 0
        self._buf = b""
        self.session: str | None = None
        self.console: list[tuple[str, str]] = []
        self.exceptions: list[str] = []

    # ------------------------------------------------------------------ protocol

    def _send(self, method: str, params: dict | None = None, session: bool = True) -> int:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        return self._id

    def _read(self, deadline: float) -> dict | None:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([self._r], [], [], left)
            if not ready:
                return None
            chunk = os.read(self._r, 1 << 20)
            if not chunk:
                raise BrowserError("the browser closed its pipe (did it start?)")
            self._buf += chunk
        raw, _, self._buf = self._buf.partition(b"\0")
        msg = json.loads(raw)
        self._event(msg)
        return msg

    def _event(self, msg: dict) -> None:
        method = msg.get("method")
        params = msg.get("params", {})
        if method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", "")))
                            for a in params.get("args", []))
            self.console.append((params.get("type", ""), text))
        elif method == "Log.entryAdded":
            entry = params.get("entry", {})
            self.console.append((entry.get("level", ""), entry.get("text", "")))
        elif method == "Runtime.exceptionThrown":
            details = params.get("exceptionDetails", {})
            self.exceptions.append(str(details.get("exception", {}).get(
                "description", details.get("text", ""))))

    def call(self, method: str, params: dict | None = None, session: bool = True,
             timeout: float | None = None) -> dict:
        want = self._send(method, params, session)
        deadline = time.monotonic() + (timeout or self.timeout)
        while True:
            msg = self._read(deadline)
            if msg is None:
                raise BrowserError(f"{method}: no answer in {timeout or self.timeout} s")
            if msg.get("id") == want:
                if "error" in msg:
                    raise BrowserError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def pump(self, seconds: float) -> None:
        """Read events for ``seconds``."""
        deadline = time.monotonic() + seconds
        while self._read(deadline) is not None:
            pass

    # ------------------------------------------------------------------ pages

    def open(self, url: str, before_load: str | None = None, console: bool = False) -> None:
        """Load ``url`` (``before_load``: a script run in every new document before its
        own; ``console``: collect every console message, which a chatty page makes slow)."""
        targets = self.call("Target.getTargets", session=False)["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", {
            "targetId": page["targetId"], "flatten": True}, session=False)["sessionId"]
        for domain in ("Page", *(("Runtime", "Log") if console else ())):
            self.call(f"{domain}.enable")
        if before_load:
            self.call("Page.addScriptToEvaluateOnNewDocument", {"source": before_load})
        self.call("Page.navigate", {"url": url})

    def evaluate(self, expression: str, timeout: float | None = None):
        res = self.call("Runtime.evaluate", {"expression": expression, "awaitPromise": True,
                                             "returnByValue": True}, timeout=timeout)
        if "exceptionDetails" in res:
            raise BrowserError(str(res["exceptionDetails"].get("exception", {}).get(
                "description", res["exceptionDetails"])))
        return res.get("result", {}).get("value")

    def wait_for(self, expression: str, timeout: float, every: float = 0.5):
        """Evaluate ``expression`` until it is truthy; its value (None at the timeout)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = self.evaluate(expression)
            if value:
                return value
            self.pump(every)
        return None

    def screenshot(self, path: str | Path) -> Path:
        data = self.call("Page.captureScreenshot", {"format": "png"})["data"]
        path = Path(path)
        path.write_bytes(base64.b64decode(data))
        return path

    def close(self) -> None:
        try:
            self._send("Browser.close", session=False)
            self.proc.wait(10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        for fd in (self._r, self._w):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
