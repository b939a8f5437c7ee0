"""Freeing a Diagram that holds Python LeafSystems once it is no longer needed.

In pydrake 1.51.1 a Diagram that contains a LeafSystem written in Python is never freed: the
Python system is kept alive by its C++ part, which the Diagram owns, and the Python system
refers back to the Diagram through pydrake's reference-cycle bookkeeping (the
`_pydrake_internal_ref_cycle_peers` set in its `__dict__`). The garbage collector cannot see
the C++ half of that cycle, so the whole Diagram (its plant, its scene graph, its cameras'
render engine and images) stays in memory. A run that builds a station per batch of scanned
objects kept every batch's station.

`ReleaseDiagram` breaks the cycle by dropping that bookkeeping from every Python wrapper of the
diagram's systems, so the Diagram is freed when the last ordinary reference to it goes. Call it
only on a diagram that nothing will use again.
"""

from __future__ import annotations

from pydrake.systems.framework import Diagram

_PEERS = "_pydrake_internal_ref_cycle_peers"


def ReleaseDiagram(diagram: Diagram) -> int:
    """Lets `diagram` (and every diagram inside it) be freed once unreferenced; returns how
    many systems' reference-cycle bookkeeping was dropped. The diagram must not be used
    after this."""
    released = 0
    pending = [diagram]
    while pending:
        system = pending.pop()
        if isinstance(system, Diagram):
            pending.extend(system.GetSystems())
        attributes = getattr(system, "__dict__", None)
        if attributes is not None and attributes.pop(_PEERS, None) is not None:
            released += 1
    return released
