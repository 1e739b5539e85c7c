"""Plain-data description of a bridge model, to rebuild it in another FE program."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bridge_fmu.mesh import BridgeMesh
from bridge_fmu.parameters import BridgeParameters

__all__ = ["EXPORT_VERSION", "describe_model"]

EXPORT_VERSION = 1

_UNITS = {
    "length": "m", "force": "N", "mass": "kg", "time": "s", "angle": "rad",
    "youngs_modulus": "Pa", "shear_modulus": "Pa", "density": "kg/m^3", "area": "m^2",
    "second_moment": "m^4", "torsion_constant": "m^4", "mass_per_length": "kg/m",
    "rotary_inertia_per_length": "kg*m^2/m",
}


def describe_model(params: BridgeParameters, mesh: BridgeMesh) -> dict[str, Any]:
    """Nodes, elements (with section, material and mass), restraints and rigid offsets.

    Element stiffness properties are the effective ones used in the analysis (cracking
    factors applied); the uncracked values and the factors are listed as well. Element local
    axes: x from node ``i`` to node ``j``, ``y_axis`` given in G, z = x × y. Nodal dofs are
    global (east, north, up translations and rotations). Deck masses are distributed
    (consistent mass); pier bases are fixed.
    """
    nodes = [
        {"id": i, "x": float(p[0]), "y": float(p[1]), "z": float(p[2]),
         "kind": mesh.node_kind[i]}
        for i, p in enumerate(mesh.nodes)
    ]
    for i, sig in enumerate(mesh.deck_sigma):
        nodes[i]["sigma"] = float(sig)
    prop = mesh.properties
    elements = []
    for e, (a, b) in enumerate(mesh.connectivity):
        kind = "deck" if e < mesh.n_deck_elements else "pier"
        elements.append({
            "id": e, "nodes": [int(a), int(b)], "kind": kind,
            "length": float(mesh.element_length[e]),
            "y_axis": [float(c) for c in mesh.element_frames[e, :, 1]],
            "material": {"youngs_modulus": float(prop["E"][e]),
                         "shear_modulus": float(prop["G"][e])},
            "section": {"area": float(prop["A"][e]), "i_y": float(prop["Iy"][e]),
                        "i_z": float(prop["Iz"][e]), "torsion_constant": float(prop["J"][e])},
            "mass": {"mass_per_length": float(prop["mu"][e]),
                     "rotary_inertia_per_length": float(prop["jp"][e])},
        })
    restraints = []
    for node, names in mesh.restraints:
        frame = mesh.deck_frames[node]
        restraints.append({
            "node": int(node), "restrained": list(names),
            "axes": {"longitudinal": frame[:, 0].tolist(), "lateral": frame[:, 1].tolist(),
                     "vertical": frame[:, 2].tolist()},
        })
    for i, kind in enumerate(mesh.node_kind):
        if kind == "pier_base":
            restraints.append({"node": i, "restrained": ["all"]})
    offsets = [{"slave": int(s), "master": int(m), "offset": [float(c) for c in r]}
               for s, m, r in mesh.rigid_offsets]
    return {
        "format": "cosim-bridge", "version": EXPORT_VERSION, "name": params.name,
        "units": _UNITS,
        "dofs_per_node": ["u_east", "u_north", "u_up", "rot_east", "rot_north", "rot_up"],
        "geometry": {
            "radius": None if math.isinf(params.radius) else params.radius,
            "spans": list(params.spans), "azimuth0": params.azimuth0, "cant": params.cant,
            "track_offsets": list(params.track_offsets), "rail_height": params.rail_height,
        },
        "cracking_factors": {"pier_flexure": params.pier_flexure_factor,
                             "deck_torsion": params.deck_torsion_factor},
        "uncracked": {
            "deck": vars(params.deck_section),
            "piers": [vars(p.section) for p in params.piers],
        },
        "traffic_mass": {
            "mass_per_track": params.traffic_mass_per_track,
            "tracks": list(params.traffic_tracks),
            "location": "line mass on each loaded track's centre line in the rail-head plane",
        },
        "nodes": nodes, "elements": elements, "restraints": restraints,
        "rigid_offsets": offsets,
        "total_structural_mass": float(np.sum(prop["mu"] * mesh.element_length)),
    }
