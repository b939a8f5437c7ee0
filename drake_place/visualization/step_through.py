"""Pausing a run between stages until the user clicks "Next stage" in Meshcat (`--step`)."""

from __future__ import annotations

import time
from collections.abc import Callable

from pydrake.geometry import Meshcat

NEXT_STAGE = "Next stage"
NEXT_STAGE_KEY = "KeyN"  # Pressing N in the Meshcat page also clicks the button.


class StepThrough:
    """`Wait(stage)` blocks until "Next stage" is clicked when enabled, and returns at once when
    not (or when there is no Meshcat).

    While it waits it calls every function given to `Watch` (e.g. a CandidateView's `Update`),
    so views stay live during a pause. Only clicks made during a Wait release it: clicking while
    a stage computes does not skip the next pause. Like every Meshcat call, Wait must run on the
    thread that made the Meshcat (the browser's clicks arrive on Meshcat's own server thread)."""

    def __init__(
        self,
        meshcat: Meshcat | None,
        enabled: bool,
        poll_s: float = 0.05,
        out: Callable[[str], None] = print,
    ) -> None:
        self._meshcat = meshcat
        self.enabled = bool(enabled and meshcat is not None)
        self._poll_s = poll_s
        self._out = out
        self._watched: list[Callable[[], object]] = []
        self.stages: list[str] = []  # Every stage waited at, in order.
        if self.enabled:
            meshcat.AddButton(NEXT_STAGE, NEXT_STAGE_KEY)

    def Watch(self, update: Callable[[], object]) -> None:
        """Calls `update()` on every poll while waiting."""
        self._watched.append(update)

    def Wait(self, stage: str) -> None:
        """Says which stage the run is at and blocks until "Next stage" is clicked."""
        self.stages.append(stage)
        if not self.enabled:
            return
        clicks = self._meshcat.GetButtonClicks(NEXT_STAGE)
        self._out(
            f"[step] {stage} done: click '{NEXT_STAGE}' (or press N) in Meshcat at "
            f"{self._meshcat.web_url()} to go on"
        )
        while self._meshcat.GetButtonClicks(NEXT_STAGE) <= clicks:
            for update in self._watched:
                update()
            time.sleep(self._poll_s)

    def Close(self) -> None:
        """Removes the button."""
        if self.enabled:
            self._meshcat.DeleteButton(NEXT_STAGE, strict=False)
            self.enabled = False


def _PackStrMap(fields: dict[str, str]) -> bytes:
    """msgpack encoding of a small map of strings (what the Meshcat page sends on a click)."""

    def pack(text: str) -> bytes:
        b = text.encode()
        if len(b) < 32:
            return bytes([0xA0 | len(b)]) + b
        if len(b) < 256:
            return bytes([0xD9, len(b)]) + b
        raise ValueError("string too long for this encoder")

    if len(fields) > 15:
        raise ValueError("map too long for this encoder")
    return bytes([0x80 | len(fields)]) + b"".join(pack(k) + pack(v) for k, v in fields.items())


def ClickButton(meshcat: Meshcat, name: str = NEXT_STAGE) -> None:
    """Clicks Meshcat button `name` as a browser would (for tests and scripted runs): injects the
    page's websocket message through Drake's test hook `Meshcat._InjectWebsocketMessage`."""
    meshcat._InjectWebsocketMessage(message=_PackStrMap({"type": "button", "name": name}))
