"""Apply an interface mapping to the master's connections.

Connections are written with interface names (``docs/interface.md`` §4); for an instance
whose FMU is named or scaled differently, :func:`map_connections` rewrites the variable
names of its end of each connection and folds the unit conversion into the connection's
``scale`` and ``offset`` (``target = scale · source + offset``), so the master moves the
values in the FMU's own units without knowing about the mapping.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace

from cosim.interface.mapping import InterfaceMapping
from cosim.master.system import ConnectionSpec

__all__ = ["map_connections"]


def map_connections(
    connections: Iterable[ConnectionSpec], mappings: Mapping[str, InterfaceMapping]
) -> list[ConnectionSpec]:
    """Rewrite connections for instances with a mapping.

    Parameters
    ----------
    connections
        Connections between interface names.
    mappings
        Instance name -> its mapping (instances not listed use the interface names).

    Returns
    -------
    list of ConnectionSpec
        Connections with FMU names; for a mapped source, interface = s·fmu + o gives
        scale s and offset o; for a mapped target, fmu = (interface − o)/s. Both ends mapped
        compose the two. Non-Real variables must keep scale 1 and offset 0 in the mapping.
    """
    out = []
    for c in connections:
        scale, offset = c.scale, c.offset
        source, target = c.source_variable, c.target_variable
        if c.source_component in mappings:
            entry = mappings[c.source_component][source]
            source = entry.fmu_name
            scale, offset = scale * entry.scale, scale * entry.offset + offset
        if c.target_component in mappings:
            entry = mappings[c.target_component][target]
            target = entry.fmu_name
            scale, offset = scale / entry.scale, (offset - entry.offset) / entry.scale
        out.append(replace(c, source_variable=source, target_variable=target, scale=scale,
                           offset=offset))
    return out
