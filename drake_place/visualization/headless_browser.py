"""A headless Chromium driven by Playwright, to screenshot and probe Meshcat pages.

Playwright (`playwright.sync_api`) launches the system's Chromium (`FindChromium`: Debian's
`chromium`, which `make browser-deps` installs), never a browser of its own, so
`playwright install` is not needed. Used by the browser test, and by anyone who wants a
screenshot of a written page (e.g. for the README):

    with HeadlessChromium() as browser:
        browser.Open(Path("out/demo.html").resolve().as_uri())
        Path("out/demo.png").write_bytes(browser.Screenshot())
"""

from __future__ import annotations

import os
import shutil
from typing import Any

from playwright.sync_api import Error as PlaywrightError
from playwright.sync_api import sync_playwright

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

# Beside Playwright's own (headless, no sandbox, a temporary profile, the DevTools pipe): what
# keeps a test run quiet and private.
BASE_FLAGS = (
    "--disable-gpu",
    "--disable-background-networking",
    # WebGL on the CPU (SwiftShader), which Chromium no longer falls back to silently; our pages
    # are trusted content.
    "--enable-unsafe-swiftshader",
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


def _Message(error: Exception) -> str:
    """The first line of a Playwright error (the rest is its call log)."""
    return (str(error).strip().splitlines() or [type(error).__name__])[0]


class HeadlessChromium:
    """One headless Chromium with one page. Records what the page asked the network for
    (`requests`, every URL it requested) and what it logged (`console`: its console messages,
    which include Chromium's own, e.g. Content Security Policy refusals, and its uncaught
    exceptions)."""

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
        self._playwright = sync_playwright().start()
        self._browser = None
        try:
            self._browser = self._playwright.chromium.launch(
                executable_path=executable,
                headless=True,
                args=[*BASE_FLAGS, *((NO_NETWORK_FLAG,) if offline else ()), *extra_flags],
                timeout=timeout_s * 1000,
            )
            context = self._browser.new_context(
                viewport={"width": window_size[0], "height": window_size[1]},
                device_scale_factor=1,
            )
            context.set_default_timeout(timeout_s * 1000)
            self._page = context.new_page()
        except PlaywrightError as e:
            self.Close()
            raise BrowserError(f"{executable}: cannot start it ({_Message(e)})") from e
        except BaseException:
            self.Close()
            raise
        self._page.on("request", self._OnRequest)
        self._page.on("console", self._OnConsole)
        self._page.on("pageerror", self._OnPageError)

    # What the page does, recorded.
    def _OnRequest(self, request) -> None:
        self.requests.append(request.url[:200])

    def _OnConsole(self, message) -> None:
        self.console.append(f"console.{message.type}: {message.text}")

    def _OnPageError(self, error) -> None:
        self.console.append(f"exception: {error}")

    # What a test or a script does with the page.
    def Open(self, url: str) -> None:
        """Loads `url` and waits for its load event."""
        try:
            self._page.goto(url, wait_until="load", timeout=self.timeout_s * 1000)
        except PlaywrightError as e:
            raise BrowserError(f"{url}: {_Message(e)}") from e

    def Evaluate(self, expression: str) -> Any:
        """The JSON value of a JavaScript expression in the page (promises are awaited)."""
        try:
            return self._page.evaluate(expression)
        except PlaywrightError as e:
            raise BrowserError(f"{expression!r} threw {_Message(e)}") from e

    def WaitFor(self, expression: str, timeout_s: float | None = None, poll_s: float = 0.05):
        """Polls `expression` until it is truthy; returns its value."""
        timeout_s = timeout_s if timeout_s is not None else self.timeout_s
        try:
            handle = self._page.wait_for_function(
                expression, polling=poll_s * 1000, timeout=timeout_s * 1000
            )
            return handle.json_value()
        except PlaywrightError as e:
            raise BrowserError(
                f"{expression!r} still falsy after {timeout_s:.0f} s ({_Message(e)})"
            ) from e

    def Screenshot(self) -> bytes:
        """The page (its viewport) as PNG bytes."""
        try:
            return self._page.screenshot(type="png")
        except PlaywrightError as e:
            raise BrowserError(f"screenshot: {_Message(e)}") from e

    def Close(self) -> None:
        """Closes the browser (Playwright removes its temporary profile) and Playwright."""
        if self._playwright is None:
            return
        try:
            if self._browser is not None:
                self._browser.close()
        except PlaywrightError:
            pass  # Already gone.
        finally:
            self._browser = None
            self._playwright.stop()
            self._playwright = None

    def __enter__(self) -> HeadlessChromium:
        return self

    def __exit__(self, *exc) -> None:
        self.Close()
