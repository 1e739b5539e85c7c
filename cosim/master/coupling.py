"""The coupled system: subsystems, connections and the coupling buffers moved with numpy.

Buffers, per type (Real float64, Integer and Boolean int32):

- ``outputs[t]``: every output of every subsystem, subsystem by subsystem (these are also the
  recorded variables, named ``instance.variable`` in :attr:`CoupledSystem.output_names`);
- ``inputs[t]``: every connected input, subsystem by subsystem.

Each subsystem is bound to contiguous views of both, so FMUs read and write the buffers in
place. A connection is one entry of index arrays: ``inputs[t] = scale · outputs[t][source]
+ offset`` is one vectorised operation for all connections of a type.

The buffers are allocated once, at construction, and never replaced: views of them (the
subsystems' bindings, :class:`SweepInputs`) stay valid for the life of the system.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from cosim.master.subsystem import IOBinding, Subsystem
from cosim.master.system import ConnectionSpec
from cosim.master.validation import validate_system
from cosim.master.variables import TYPES, VariableType


@dataclass(frozen=True)
class Block:
    """Slices of one subsystem in the output and input buffers, per type."""

    outputs: dict[VariableType, slice]
    inputs: dict[VariableType, slice]


def gauss_seidel_order(names: Sequence[str], connections: Sequence[ConnectionSpec]) -> list[str]:
    """Order subsystems so that as many connections as possible go forward.

    Topological order of the connection graph (Kahn); a cycle is broken at the remaining
    subsystem with the fewest inputs from the remaining ones (declaration order on ties).
    """
    remaining = list(names)
    edges = {(c.source_component, c.target_component) for c in connections
             if c.source_component != c.target_component}
    order = []
    while remaining:
        indegree = {n: sum(1 for s, t in edges if t == n and s in remaining) for n in remaining}
        best = min(remaining, key=lambda n: (indegree[n], remaining.index(n)))
        order.append(best)
        remaining.remove(best)
    return order


class CoupledSystem:
    """Subsystems wired by connections, validated, with bound coupling buffers.

    Parameters
    ----------
    subsystems
        The subsystems, in declaration order.
    connections
        Output → input connections.
    start_values
        Per instance name, parameter and start values applied in ``setup``.
    record
        Glob patterns on ``instance.variable`` of the outputs to keep in the buffers (and so
        to record) besides the connected ones; ``None`` keeps every output.
    context
        Name used in error messages (the system file).
    """

    def __init__(self, subsystems: Sequence[Subsystem], connections: Sequence[ConnectionSpec],
                 start_values: Mapping[str, Mapping[str, float | int | bool]] | None = None,
                 record: Sequence[str] | None = None, context: str = "system") -> None:
        start_values = {k: dict(v) for k, v in (start_values or {}).items()}
        validate_system(subsystems, connections, start_values, context)
        self.subsystems = list(subsystems)
        self.connections = list(connections)
        self.start_values = start_values
        self.index = {s.name: i for i, s in enumerate(self.subsystems)}
        self.record = None if record is None else list(record)
        self._allocate()

    def _kept(self, ref: str, sources: set[str]) -> bool:
        if self.record is None or ref in sources:
            return True
        return any(fnmatch.fnmatchcase(ref, pattern) for pattern in self.record)

    def _allocate(self) -> None:
        feeding = {c.target: c for c in self.connections}
        sources = {c.source for c in self.connections}
        out_names = {t: [] for t in TYPES}
        in_names = {t: [] for t in TYPES}
        in_conns: dict[VariableType, list[ConnectionSpec]] = {t: [] for t in TYPES}
        blocks = []
        for sub in self.subsystems:
            o0 = {t: len(out_names[t]) for t in TYPES}
            i0 = {t: len(in_names[t]) for t in TYPES}
            for var in sub.variables.values():
                ref = f"{sub.name}.{var.name}"
                if var.causality == "output" and self._kept(ref, sources):
                    out_names[var.type].append(ref)
                elif var.causality == "input" and ref in feeding:
                    in_names[var.type].append(ref)
                    in_conns[var.type].append(feeding[ref])
            blocks.append(Block({t: slice(o0[t], len(out_names[t])) for t in TYPES},
                                {t: slice(i0[t], len(in_names[t])) for t in TYPES}))
        self.blocks = blocks
        self.output_names = out_names
        self.input_names = in_names
        self.outputs = {t: np.zeros(len(out_names[t]), dtype=t.dtype) for t in TYPES}
        self.inputs = {t: np.zeros(len(in_names[t]), dtype=t.dtype) for t in TYPES}
        position = {t: {n: k for k, n in enumerate(out_names[t])} for t in TYPES}
        self.source = {t: np.array([position[t][c.source] for c in in_conns[t]], dtype=np.intp)
                       for t in TYPES}
        self.source_subsystem = {t: np.array([self.index[c.source_component]
                                              for c in in_conns[t]], dtype=np.intp)
                                 for t in TYPES}
        self.target_subsystem = {t: np.array([self.index[c.target_component]
                                              for c in in_conns[t]], dtype=np.intp)
                                 for t in TYPES}
        self._discrete_types = [t for t in (VariableType.INTEGER, VariableType.BOOLEAN)
                                if len(in_names[t])]
        self.scale = np.array([c.scale for c in in_conns[VariableType.REAL]])
        self.offset = np.array([c.offset for c in in_conns[VariableType.REAL]])
        from cosim.master.vector_kernel import connected_values  # numba: with a system

        self._connected_values = connected_values
        for sub, block in zip(self.subsystems, blocks, strict=True):
            local = lambda full, sl: [n.split(".", 1)[1] for n in full[sl]]  # noqa: E731
            sub.bind(
                IOBinding({t: local(in_names[t], block.inputs[t]) for t in TYPES},
                          {t: self.inputs[t][block.inputs[t]] for t in TYPES}),
                IOBinding({t: local(out_names[t], block.outputs[t]) for t in TYPES},
                          {t: self.outputs[t][block.outputs[t]] for t in TYPES}),
            )

    @property
    def n_coupled(self) -> int:
        """Number of connected Real inputs (the size of the coupling vector)."""
        return len(self.inputs[VariableType.REAL])

    def coupled_inputs(self, outputs: np.ndarray | None = None) -> np.ndarray:
        """Real input values the connections give for ``outputs`` (the current ones by default).

        Returns a new array of shape (n_coupled,): ``scale · outputs[source] + offset``, the
        product and the sum rounded separately (one array, no other temporaries).
        """
        y = self.outputs[VariableType.REAL] if outputs is None else outputs
        if type(y) is np.ndarray and y.dtype == np.float64 and y.ndim == 1:
            # one compiled call, the same operations (cosim.master.vector_kernel)
            return self._connected_values(y, self.source[VariableType.REAL], self.scale,
                                          self.offset)
        values = y.take(self.source[VariableType.REAL]).astype(np.float64, copy=False)
        np.multiply(values, self.scale, out=values)
        np.add(values, self.offset, out=values)
        return values

    def transfer_discrete(self) -> None:
        """Copy Integer and Boolean outputs to the connected inputs (a block's alone:
        :meth:`SweepInputs.apply`)."""
        for t in self._discrete_types:
            self.inputs[t][:] = self.outputs[t][self.source[t]]

    def forward_mask(self, order: Sequence[int]) -> np.ndarray:
        """Per Real input: True where its source subsystem comes earlier in ``order``."""
        rank = np.empty(len(self.subsystems), dtype=np.intp)
        rank[list(order)] = np.arange(len(order))
        t = VariableType.REAL
        return rank[self.source_subsystem[t]] < rank[self.target_subsystem[t]]


_NO_ITERATE = np.zeros(0)
"""The iterate of a sweep without one (every Real input fresh: an explicit sweep)."""


class SweepInputs:
    """The inputs of one block in a Gauss–Seidel sweep, with every index prepared once.

    A Real input whose source comes earlier in the sweep (``forward``) takes the fresh output,
    ``scale · outputs[source] + offset`` (product and sum rounded separately, as in
    :meth:`CoupledSystem.coupled_inputs`); the others take the iterate ``x``. Integer and
    Boolean inputs take the current outputs. :meth:`apply` writes exactly the values of
    ``where(forward, scale · outputs[source] + offset, x)`` and, for the discrete inputs,
    ``inputs = outputs[source]`` of the block.

    Parameters
    ----------
    system
        The coupled system; its buffers are used in place (they are never reallocated).
    block
        The block (one subsystem's slices).
    forward
        Per connected Real input of the system, shape (n_coupled,): True where it takes the
        fresh output in the sweep.
    """

    __slots__ = ("_discrete", "_fresh", "_fresh_offset", "_fresh_scale", "_fresh_source",
                 "_held", "_key_views", "_outputs", "_sweep_reals", "_u")

    def __init__(self, system: CoupledSystem, block: Block, forward: np.ndarray) -> None:
        real = VariableType.REAL
        sl = block.inputs[real]
        positions = np.arange(sl.start, sl.stop, dtype=np.intp)
        fresh = positions[np.asarray(forward, dtype=bool)[sl]]
        held = positions[~np.asarray(forward, dtype=bool)[sl]]
        self._u = system.inputs[real]
        self._outputs = system.outputs[real]
        self._fresh_source = system.source[real][fresh]
        self._fresh_scale = system.scale[fresh]
        self._fresh_offset = system.offset[fresh]
        self._fresh = fresh  # the positions in the input buffer of each kind
        self._held = held
        from cosim.master.vector_kernel import sweep_reals  # numba: with the first sweep

        self._sweep_reals = sweep_reals
        self._discrete = [(system.outputs[t], system.source[t][block.inputs[t]],
                           system.inputs[t][block.inputs[t]])
                          for t in (VariableType.INTEGER, VariableType.BOOLEAN)
                          if block.inputs[t].stop > block.inputs[t].start]
        self._key_views = [system.inputs[t][block.inputs[t]] for t in TYPES
                           if block.inputs[t].stop > block.inputs[t].start]

    def apply(self, x: np.ndarray | None = None) -> None:
        """Write the block's inputs: fresh outputs, the iterate ``x`` (n_coupled,), discrete.
        ``x`` is read only for the inputs that are not forward (none when every input is:
        an explicit sweep)."""
        # one compiled call (cosim.master.vector_kernel): scale · output + offset at the
        # fresh positions, the iterate at the held ones
        self._sweep_reals(self._u, self._outputs, self._fresh, self._fresh_source,
                          self._fresh_scale, self._fresh_offset, self._held,
                          _NO_ITERATE if x is None else x)
        for outputs, source, inputs in self._discrete:
            outputs.take(source, out=inputs, mode="clip")

    def key(self) -> bytes:
        """The bytes of the block's inputs, Real then Integer then Boolean.

        Equal keys mean bitwise equal inputs of every type (NaN equals the same NaN, -0.0
        differs from 0.0).
        """
        views = self._key_views
        if len(views) == 1:
            return views[0].tobytes()
        return b"".join([v.tobytes() for v in views])
