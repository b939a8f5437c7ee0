"""Meshcat's scene (and recording) as one HTML file that works with no network.

What Drake 1.51's `Meshcat.StaticHtml()` needs from the internet: nothing to show a scene or
replay a recording. It inlines `pydrake/share/drake/geometry/meshcat.js` (2.2 MB: three.js,
msgpack, dat.gui) into its `meshcat.html`, and the scene is `fetch`ed from `data:` URLs. The one
remote address left is in three.js's XRControllerModelFactory, which would load controller models
from `https://cdn.jsdelivr.net/npm/@webxr-input-profiles/assets@1.0/dist/profiles` on the
`visualize_vr_controller` command; only the page's connection block (the `?controller=on` switch)
sends it, and StaticHtml strips that block, so it never runs. The other `http(s)` strings are
links in comments and messages.

`OfflineHtml` makes that a guarantee rather than an observation:
- the CDN path is replaced by a relative one (`webxr-input-profiles`), so even an XR session
  would look next to the file, never on the network;
- a Content-Security-Policy `<meta>` forbids the page every network fetch (only inline scripts
  and styles, and `data:`/`blob:` resources are allowed), so a future Drake that adds a remote
  asset fails visibly in the browser console instead of silently needing the internet;
- an empty `data:` favicon stops the browser asking for /favicon.ico;
- `RemoteReferences` lists any `src=`/`href=` pointing off the page; `OfflineHtml` raises if one
  is left, so nothing needs vendoring today.
"""

from __future__ import annotations

import re
from pathlib import Path

from pydrake.geometry import Meshcat

WEBXR_PROFILES_CDN = "https://cdn.jsdelivr.net/npm/@webxr-input-profiles/assets@1.0/dist/profiles"
WEBXR_PROFILES_LOCAL = "webxr-input-profiles"

# Inline code and data/blob resources only: no request leaves the file.
CONTENT_SECURITY_POLICY = (
    "default-src 'none'; "
    "script-src 'unsafe-inline' 'unsafe-eval'; "
    "style-src 'unsafe-inline'; "
    "img-src data: blob:; "
    "media-src data: blob:; "
    "font-src data:; "
    "connect-src data: blob:; "
    "worker-src blob: data:"
)

_HEAD_ADDITIONS = (
    f'\n  <meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'
    '\n  <link rel="icon" href="data:,">'
)

_REMOTE_ATTRIBUTE = re.compile(
    r"""<(?:script|link|img|iframe|source|video|audio|embed|object)\b[^>]*?"""
    r"""\b(?:src|href|data)\s*=\s*["']?((?:https?:)?//[^"'\s>]+)""",
    re.IGNORECASE,
)
_CSS_IMPORT = re.compile(r"""@import\s+(?:url\()?["']?((?:https?:)?//[^"')\s]+)""", re.IGNORECASE)


class OfflineHtmlError(RuntimeError):
    """The page would load something from the network."""


def RemoteReferences(html: str) -> list[str]:
    """URLs the page's tags (`<script src>`, `<link href>`, `<img src>`, ...) or CSS `@import`s
    would fetch from the network."""
    return [m.group(1) for m in _REMOTE_ATTRIBUTE.finditer(html)] + [
        m.group(1) for m in _CSS_IMPORT.finditer(html)
    ]


def MakeOffline(html: str) -> str:
    """Returns Meshcat's static page `html` made network-free (see the module docstring)."""
    html = html.replace(WEBXR_PROFILES_CDN, WEBXR_PROFILES_LOCAL)
    head = re.search(r"<head[^>]*>", html, re.IGNORECASE)
    if head is None:
        raise OfflineHtmlError("the Meshcat page has no <head>; cannot add its offline policy")
    html = html[: head.end()] + _HEAD_ADDITIONS + html[head.end() :]
    remote = RemoteReferences(html)
    if remote:
        raise OfflineHtmlError(f"the Meshcat page still loads {', '.join(sorted(set(remote)))}")
    return html


def OfflineHtml(meshcat: Meshcat) -> str:
    """Meshcat's current scene, and its published recording if any, as one network-free page."""
    return MakeOffline(meshcat.StaticHtml())


def WriteOfflineHtml(meshcat: Meshcat, path: Path | str) -> Path:
    """Writes `OfflineHtml(meshcat)` to `path` (creating its folder); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(OfflineHtml(meshcat), encoding="utf-8")
    return path
