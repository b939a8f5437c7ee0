"""Starting Drake's Meshcat with a clear message when its port is taken."""

from __future__ import annotations

import errno
import socket

from pydrake.geometry import Meshcat, MeshcatParams

from drake_place.errors import UserError

DEFAULT_PORTS = range(7000, 7100)  # What Drake tries when no port is given.


def _WhyNotBindable(port: int) -> str | None:
    """Why a TCP server cannot listen on `port` on all interfaces ("in use", "needs root"), or
    None when it can (Drake's failure then had another cause)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("", port))
        except OSError as e:
            if e.errno == errno.EADDRINUSE:
                return "is in use"
            if e.errno == errno.EACCES:
                return "needs root (ports below 1024 are privileged)"
            return f"cannot be opened ({e.strerror})"
    return None


def StartMeshcat(port: int | None = None) -> Meshcat:
    """Starts a Meshcat server on `port` (0 picks any free port; None tries 7000-7099, Drake's
    default) and returns it. A port that cannot be opened raises UserError with one line."""
    params = MeshcatParams()
    if port is not None:
        if not 0 <= port <= 65535:
            raise UserError(f"--port {port}: expected a port number from 0 to 65535")
        params.port = port
    try:
        return Meshcat(params)
    except RuntimeError as e:
        # Drake says only "Meshcat failed to open a websocket port."; find out why.
        if port:
            why = _WhyNotBindable(port) or f"could not be opened ({' '.join(str(e).split())})"
            raise UserError(f"port {port} {why}; pass --port 0 for a free one") from e
        if port is None:
            raise UserError(
                f"ports {DEFAULT_PORTS.start}-{DEFAULT_PORTS.stop - 1} are all in use; "
                "pass --port 0 for a free one"
            ) from e
        raise UserError(f"Meshcat could not open any port ({' '.join(str(e).split())})") from e
