"""A headless Chromium driven over the DevTools protocol, to screenshot and probe Meshcat pages.

Standard library only: Chromium's `--remote-debugging-pipe` reads protocol messages (JSON, each
ended by a NUL byte) on its file descriptor 3 and answers on 4. Used by the browser test, and by
anyone who wants a screenshot of a written page (e.g. for the README):

    with HeadlessChromium() as browser:
        browser.Open(Path("out/demo.html").resolve().as_uri())
        Path("out/demo.png").write_bytes(browser.Screenshot())
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

# The flags the issue asks for, plus what keeps a test run quiet and private.
BASE_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    # WebGL on the CPU (SwiftShader), which Chromium no longer falls back to silently; our pages
    # are trusted content.
    "--enable-unsafe-swiftshader",
    "--remote-debugging-pipe",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-extensions",
    "--disable-sync",
    "--disable-component-update",
    "--mute-audio",
    "--hide-scrollbars",
)
# Every host name resolves to nothing: the page cannot reach the network even if it tried.
NO_NETWORK_FLAG = "--host-resolver-rules=MAP * ~NOTFOUND"


def FindChromium() -> str | None:
    """The Chromium (or Chrome) executable: $DRAKE_PLACE_CHROMIUM, else the first on PATH."""
    override = os.environ.get("DRAKE_PLACE_CHROMIUM")
    if override:
        return shutil.which(override)
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


class BrowserError(RuntimeError):
    """Chromium could not be started, died, or reported an error."""


# Puts the pipe ends given as argv[1:3] on descriptors 3 and 4, then becomes Chromium. (A POSIX
# shell cannot do it: dash redirects descriptors 0-9 only.)
_ONTO_FDS_3_AND_4 = (
    "import os, sys; r, w = int(sys.argv[1]), int(sys.argv[2]); os.dup2(r, 3); os.dup2(w, 4); "
    "os.close(r); os.close(w); os.execv(sys.argv[3], sys.argv[3:])"
)


def _HighFd(fd: int) -> int:
    """`fd` moved to a number >= 10, clear of 3 and 4."""
    high = fcntl.fcntl(fd, fcntl.F_DUPFD, 10)
    os.close(fd)
    return high


class HeadlessChromium:
    """One headless Chromium with one page. Records what the page asked the network for
    (`requests`, every URL of Network.requestWillBeSent) and what it logged (`console`)."""

    def __init__(
        self,
        executable: str | None = None,
        window_size: tuple[int, int] = (800, 600),
        offline: bool = True,
        timeout_s: float = 60.0,
        extra_flags: tuple[str, ...] = (),
    ) -> None:
        executable = executable or FindChromium()
        if executable is None:
            raise BrowserError(f"no Chromium found (looked for {', '.join(CHROMIUM_NAMES)})")
        self.timeout_s = timeout_s
        self.requests: list[str] = []
        self.console: list[str] = []
        self._loaded = threading.Event()
        self._lock = threading.Condition()
        self._responses: dict[int, dict] = {}
        self._next_id = 0
        self._dead = False
        self._profile = tempfile.mkdtemp(prefix="drake_place_chromium_")
        self._log = open(Path(self._profile) / "chromium.log", "wb")  # noqa: SIM115
        to_chrome_r, to_chrome_w = os.pipe()
        from_chrome_r, from_chrome_w = os.pipe()
        r, w = _HighFd(to_chrome_r), _HighFd(from_chrome_w)
        flags = [
            *BASE_FLAGS,
            f"--user-data-dir={self._profile}",
            f"--window-size={window_size[0]},{window_size[1]}",
            *((NO_NETWORK_FLAG,) if offline else ()),
            *extra_flags,
            "about:blank",
        ]
        self._process = subprocess.Popen(
            [sys.executable, "-c", _ONTO_FDS_3_AND_4, str(r), str(w), executable, *flags],
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=self._log,
            pass_fds=(r, w),
        )
        os.close(r)
        os.close(w)
        self._write_fd = to_chrome_w
        self._read_fd = from_chrome_r
        self._reader = threading.Thread(target=self._Read, daemon=True)
        self._reader.start()
        try:
            target = self.Send("Target.createTarget", {"url": "about:blank"}, session=False)
            attached = self.Send(
                "Target.attachToTarget",
                {"targetId": target["targetId"], "flatten": True},
                session=False,
            )
            self._session = attached["sessionId"]
            for domain in ("Page", "Network", "Runtime", "Log"):
                self.Send(f"{domain}.enable")
            self.Send(
                "Emulation.setDeviceMetricsOverride",
                {
                    "width": window_size[0],
                    "height": window_size[1],
                    "deviceScaleFactor": 1,
                    "mobile": False,
                },
            )
        except BaseException:
            self.Close()
            raise

    # The protocol.
    def _Read(self) -> None:
        buffer = b""
        while True:
            try:
                chunk = os.read(self._read_fd, 1 << 16)
            except OSError:
                chunk = b""
            if not chunk:
                with self._lock:
                    self._dead = True
                    self._lock.notify_all()
                return
            buffer += chunk
            *messages, buffer = buffer.split(b"\0")
            for raw in messages:
                self._Dispatch(json.loads(raw))

    def _Dispatch(self, message: dict) -> None:
        if "id" in message:
            with self._lock:
                self._responses[message["id"]] = message
                self._lock.notify_all()
            return
        method, params = message.get("method"), message.get("params", {})
        if method == "Network.requestWillBeSent":
            self.requests.append(params["request"]["url"][:200])
        elif method == "Page.loadEventFired":
            self._loaded.set()
        elif method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params["args"])
            self.console.append(f"console.{params['type']}: {text}")
        elif method == "Runtime.exceptionThrown":
            details = params["exceptionDetails"]
            text = details.get("exception", {}).get("description", details.get("text", ""))
            self.console.append(f"exception: {text}")
        elif method == "Log.entryAdded":
            entry = params["entry"]
            self.console.append(f"log.{entry['level']} ({entry['source']}): {entry['text']}")

    def Send(self, method: str, params: dict | None = None, session: bool = True) -> dict:
        """Sends one protocol command (to the page's session unless `session` is False) and
        returns its result."""
        with self._lock:
            self._next_id += 1
            message_id = self._next_id
        message = {"id": message_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = self._session
        try:
            os.write(self._write_fd, json.dumps(message).encode() + b"\0")
        except OSError as e:
            raise BrowserError(f"Chromium is gone ({e}): {self._LogTail()}") from e
        deadline = time.monotonic() + self.timeout_s
        with self._lock:
            while message_id not in self._responses:
                if self._dead:
                    raise BrowserError(f"Chromium exited during {method}: {self._LogTail()}")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise BrowserError(f"{method}: no answer in {self.timeout_s:.0f} s")
                self._lock.wait(remaining)
            response = self._responses.pop(message_id)
        if "error" in response:
            raise BrowserError(f"{method}: {response['error'].get('message', response['error'])}")
        return response.get("result", {})

    def _LogTail(self, lines: int = 5) -> str:
        self._log.flush()
        text = Path(self._log.name).read_text(errors="replace").strip().splitlines()
        return " | ".join(text[-lines:]) or "(no output)"

    # What a test or a script does with the page.
    def Open(self, url: str) -> None:
        """Loads `url` and waits for its load event."""
        self._loaded.clear()
        result = self.Send("Page.navigate", {"url": url})
        if result.get("errorText"):
            raise BrowserError(f"{url}: {result['errorText']}")
        if not self._loaded.wait(self.timeout_s):
            raise BrowserError(f"{url}: not loaded in {self.timeout_s:.0f} s")

    def Evaluate(self, expression: str) -> Any:
        """The JSON value of a JavaScript expression in the page (promises are awaited)."""
        result = self.Send(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True, "awaitPromise": True},
        )
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            text = details.get("exception", {}).get("description", details.get("text"))
            raise BrowserError(f"{expression!r} threw {text}")
        return result["result"].get("value")

    def WaitFor(self, expression: str, timeout_s: float | None = None, poll_s: float = 0.05):
        """Polls `expression` until it is truthy; returns its value."""
        deadline = time.monotonic() + (timeout_s if timeout_s is not None else self.timeout_s)
        while True:
            value = self.Evaluate(expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise BrowserError(f"{expression!r} still {value!r} after the timeout")
            time.sleep(poll_s)

    def Screenshot(self) -> bytes:
        """The page as PNG bytes."""
        return base64.b64decode(self.Send("Page.captureScreenshot", {"format": "png"})["data"])

    def Close(self) -> None:
        """Closes the browser and removes its temporary profile."""
        if self._process.poll() is None:
            try:
                if not self._dead:
                    self.timeout_s = min(self.timeout_s, 5.0)
                    self.Send("Browser.close", session=False)
            except BrowserError:
                pass
            try:
                self._process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        self._reader.join(timeout=5)
        for fd in (self._write_fd, self._read_fd):
            try:
                os.close(fd)
            except OSError:
                pass
        self._log.close()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> HeadlessChromium:
        return self

    def __exit__(self, *exc) -> None:
        self.Close()
