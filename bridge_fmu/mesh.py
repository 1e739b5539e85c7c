"""Finite-element mesh of the bridge: nodes, frame elements, supports and rigid offsets.

Deck nodes lie on the reference alignment (the deck axis) at the height of the deck centroid,
z = −rail_height, so that the rail-head plane of the track lines (z = 0 in
:mod:`vehicle_fmu.track`) lies ``rail_height`` above the centroid. Each span is divided into
equal straight elements (chords of the curve) no longer than ``max_element_length``. Piers are
vertical elements below the deck nodes at the span boundaries; each pier top is tied to its
deck node by a rigid offset of ``pier_top_offset`` and each pier base is fixed.

Nodal dofs are global: (u_E, u_N, u_U, θ_E, θ_N, θ_U). Supports, fixed bases and rigid offsets
are expressed by one sparse transformation ``q_full = T · q`` from the independent dofs q.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from bridge_fmu.parameters import RESTRAINTS, BridgeParameters, Pier
from vehicle_fmu.track import Alignment, TrackLine

__all__ = ["BridgeMesh", "build_mesh"]

_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class BridgeMesh:
    """Nodes, elements and constraints of a bridge model (read-only arrays).

    Attributes
    ----------
    alignment
        Deck axis alignment (σ from 0 at the start of the deck).
    tracks
        Track centre lines, index j − 1 for track j.
    nodes
        Node positions in G [m], shape (n_nodes, 3); deck nodes first.
    deck_sigma
        Arc length σ of each deck node [m], shape (n_deck_nodes,).
    deck_frames
        Deck frame at each deck node, columns (tangent, left, up) in G, (n_deck_nodes, 3, 3).
    node_frames
        Deck frame of each node (a pier node takes that of the deck node it carries),
        shape (n_nodes, 3, 3).
    connectivity
        Node indices of each element, shape (n_elements, 2); deck elements first, in order of σ.
    n_deck_elements
        Number of deck elements.
    element_frames
        Element frames, columns (x, y, z) in G, shape (n_elements, 3, 3).
    element_length
        [m], shape (n_elements,).
    properties
        Per-element arrays: ``E``, ``G`` [Pa], ``A`` [m²], ``Iy``, ``Iz``, ``J`` [m⁴] (cracked
        where applicable), ``mu`` [kg/m], ``jp`` [kg·m²/m].
    transformation
        T, sparse (6·n_nodes, n_dofs): full nodal dofs from independent dofs.
    node_kind
        Per node: ``deck``, ``pier``, ``pier_top`` (rigid offset) or ``pier_base`` (fixed).
    rigid_offsets
        (slave node, master node, vector from master to slave in G [m]) per rigid offset.
    restraints
        (node, names of restrained deck-frame directions) for each deck support.
    """

    alignment: Alignment
    tracks: tuple[TrackLine, ...]
    nodes: NDArray
    deck_sigma: NDArray
    deck_frames: NDArray
    node_frames: NDArray
    connectivity: NDArray
    n_deck_elements: int
    element_frames: NDArray
    element_length: NDArray
    properties: dict[str, NDArray]
    transformation: sp.csr_matrix
    node_kind: tuple[str, ...]
    rigid_offsets: tuple[tuple[int, int, NDArray], ...]
    restraints: tuple[tuple[int, tuple[str, ...]], ...]

    @property
    def n_dofs(self) -> int:
        """Number of independent dofs."""
        return self.transformation.shape[1]

    @property
    def n_deck_nodes(self) -> int:
        """Number of deck nodes (the first nodes)."""
        return len(self.deck_sigma)

    def element_dofs(self) -> NDArray:
        """Full dof indices of each element, shape (n_elements, 12)."""
        c = self.connectivity
        return np.concatenate([6 * c[:, [0]] + np.arange(6), 6 * c[:, [1]] + np.arange(6)],
                              axis=1)


def _deck_frame(azimuth: NDArray) -> NDArray:
    """Columns (tangent, left, up) in G for headings ψ [rad], shape (n, 3, 3)."""
    n = len(azimuth)
    f = np.zeros((n, 3, 3))
    f[:, 0, 0], f[:, 1, 0] = np.sin(azimuth), np.cos(azimuth)
    f[:, 0, 1], f[:, 1, 1] = -np.cos(azimuth), np.sin(azimuth)
    f[:, 2, 2] = 1.0
    return f


def _skew(r: NDArray) -> NDArray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _deck_stations(params: BridgeParameters) -> tuple[NDArray, list[int]]:
    """Deck node arc lengths and the node index of each span boundary."""
    sig = [0.0]
    boundary_nodes = [0]
    for start, span in zip(params.boundaries[:-1], params.spans, strict=True):
        n_el = max(1, math.ceil(span / params.max_element_length - 1e-9))
        sig.extend(start + span * np.arange(1, n_el + 1) / n_el)
        boundary_nodes.append(len(sig) - 1)
    return np.array(sig), boundary_nodes


def _deck_elements(params: BridgeParameters, deck_nodes: NDArray) -> tuple[NDArray, dict]:
    """Frames (chord, left, up) and effective properties of the deck elements."""
    chord = deck_nodes[1:] - deck_nodes[:-1]
    ex = chord / np.linalg.norm(chord, axis=1)[:, None]
    frames = np.stack([ex, np.cross(_UP, ex), np.broadcast_to(_UP, ex.shape)], axis=2)
    dm, ds = params.deck_material, params.deck_section
    props = dict(
        E=dm.youngs_modulus, G=dm.shear_modulus, A=ds.area, Iy=ds.i_y, Iz=ds.i_z,
        J=ds.torsion_constant * params.deck_torsion_factor,
        mu=dm.density * ds.area + params.superimposed_mass,
        jp=(dm.density * ds.polar_moment
            + params.superimposed_mass * params.superimposed_gyration_radius**2),
        n=len(ex),
    )
    return frames, props


def _pier_elements(
    params: BridgeParameters, pier: Pier, deck_node: NDArray, deck_frame: NDArray
) -> tuple[NDArray, NDArray, dict]:
    """Node positions (base to top), element frame (x up, y along the deck tangent) and
    effective properties of one pier."""
    n_el = max(1, math.ceil(pier.height / params.pier_element_length - 1e-9))
    top = deck_node - np.array([0.0, 0.0, params.pier_top_offset])
    z = top[2] - pier.height * (1.0 - np.arange(n_el + 1) / n_el)
    positions = np.column_stack([np.full(n_el + 1, top[0]), np.full(n_el + 1, top[1]), z])
    tangent = deck_frame[:, 0]
    frame = np.column_stack([_UP, tangent, np.cross(_UP, tangent)])
    pm, ps, k = params.pier_material, pier.section, params.pier_flexure_factor
    props = dict(
        E=pm.youngs_modulus, G=pm.shear_modulus, A=ps.area, Iy=ps.i_y * k, Iz=ps.i_z * k,
        J=ps.torsion_constant, mu=pm.density * ps.area, jp=pm.density * ps.polar_moment,
        n=n_el,
    )
    return positions, frame, props


def build_mesh(params: BridgeParameters) -> BridgeMesh:
    """Mesh the deck and piers of ``params`` and build the constraint transformation."""
    alignment = Alignment.circular(params.radius, params.length, params.cant, params.azimuth0)
    sigma, boundary_nodes = _deck_stations(params)
    n_deck = len(sigma)
    deck = np.column_stack([alignment.position(sigma), np.full(n_deck, -params.rail_height)])
    deck_frames = _deck_frame(np.atleast_1d(alignment.azimuth(sigma)))
    deck_el_frames, deck_props = _deck_elements(params, deck)
    nodes, node_frames, kinds = [deck], [deck_frames], ["deck"] * n_deck
    conn = [np.column_stack([np.arange(n_deck - 1), np.arange(1, n_deck)])]
    frames, props, rigid = [deck_el_frames], [deck_props], []
    for pier in params.piers:
        master = boundary_nodes[pier.boundary]
        positions, frame, pier_props = _pier_elements(params, pier, deck[master],
                                                      deck_frames[master])
        n_el = pier_props["n"]
        ids = sum(len(x) for x in nodes) + np.arange(n_el + 1)
        nodes.append(positions)
        node_frames.append(np.broadcast_to(deck_frames[master], (n_el + 1, 3, 3)))
        kinds += ["pier_base"] + ["pier"] * (n_el - 1) + ["pier_top"]
        conn.append(np.column_stack([ids[:-1], ids[1:]]))
        frames.append(np.broadcast_to(frame, (n_el, 3, 3)))
        props.append(pier_props)
        rigid.append((int(ids[-1]), int(master), positions[-1] - deck[master]))

    nodes_arr = np.concatenate(nodes)
    conn_arr = np.concatenate(conn).astype(np.int64)
    properties = {key: np.concatenate([np.full(p["n"], float(p[key])) for p in props])
                  for key in ("E", "G", "A", "Iy", "Iz", "J", "mu", "jp")}
    restraints: dict[int, tuple[str, ...]] = {}
    for sup in params.supports:
        node = boundary_nodes[sup.boundary]
        restraints[node] = tuple(sorted(set(restraints.get(node, ())) | set(sup.restraints),
                                        key=RESTRAINTS.index))
    return BridgeMesh(
        alignment=alignment,
        tracks=tuple(alignment.track(e) for e in params.track_offsets),
        nodes=nodes_arr,
        deck_sigma=sigma,
        deck_frames=deck_frames,
        node_frames=np.concatenate(node_frames),
        connectivity=conn_arr,
        n_deck_elements=n_deck - 1,
        element_frames=np.ascontiguousarray(np.concatenate(frames)),
        element_length=np.linalg.norm(nodes_arr[conn_arr[:, 1]] - nodes_arr[conn_arr[:, 0]],
                                      axis=1),
        properties=properties,
        transformation=_constraint_transformation(len(nodes_arr), kinds, deck_frames,
                                                  restraints, rigid),
        node_kind=tuple(kinds),
        rigid_offsets=tuple(rigid),
        restraints=tuple(sorted(restraints.items())),
    )


def _constraint_transformation(
    n_nodes: int,
    kinds: list[str],
    deck_frames: NDArray,
    restraints: dict[int, tuple[str, ...]],
    rigid: list[tuple[int, int, NDArray]],
) -> sp.csr_matrix:
    """T with q_full = T·q: identity blocks for free nodes, deck-frame directions left free
    at supports, none at fixed bases, and u_s = u_m + θ_m × r, θ_s = θ_m at rigid offsets."""
    blocks: dict[int, NDArray] = {}  # node -> (6, n_cols_of_node) dense block, its columns
    columns: dict[int, NDArray] = {}
    n_cols = 0
    for node in range(n_nodes):
        if kinds[node] in ("pier_base", "pier_top"):
            continue
        if node in restraints:
            f = deck_frames[node]
            dirs = []
            for k, name in enumerate(RESTRAINTS):
                if name in restraints[node]:
                    continue
                vec = np.zeros(6)
                axis = f[:, k % 3]
                vec[(k // 3) * 3:(k // 3) * 3 + 3] = axis
                dirs.append(vec)
            block = np.array(dirs).T if dirs else np.zeros((6, 0))
        else:
            block = np.eye(6)
        blocks[node] = block
        columns[node] = n_cols + np.arange(block.shape[1])
        n_cols += block.shape[1]
    for slave, master, r in rigid:
        link = np.eye(6)
        link[:3, 3:] = -_skew(r)
        blocks[slave] = link @ blocks[master]
        columns[slave] = columns[master]
    rows, cols, vals = [], [], []
    for node, block in blocks.items():
        rr, cc = np.nonzero(np.abs(block) > 0.0)
        rows.append(6 * node + rr)
        cols.append(columns[node][cc])
        vals.append(block[rr, cc])
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(6 * n_nodes, n_cols),
    )
