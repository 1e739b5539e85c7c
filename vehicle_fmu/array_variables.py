"""Bulk access to FMI Real, Integer and Boolean variables that are elements of numpy arrays.

pythonfmu's ``get_real``/``set_real`` (and the Integer and Boolean ones) call one getter or
setter per value reference; a bridge slave with 80 contact slots exchanges about a thousand
Reals and 160 Integers and Booleans per coupling iteration that way. :class:`ArrayVariables`
is a mixin for a ``pythonfmu.Fmi2Slave`` whose coupling variables are elements of
C-contiguous numpy arrays (the slave's buffers, updated in place): it serves a request for
such variables with one gather or scatter per array, planned once per list of value
references (a master asks for the same list every step, so the last request of each kind
and direction is recognised by one list comparison). Requests naming any other variable, or
writing a read-only one, take pythonfmu's own path (and its errors).

:class:`BufferBlock` lays a slave's buffers out in one contiguous byte array, those of one
FMI type next to each other: every request for variables of one type is then a single
fancy index (or a slice) of one array, and a copy of the block is the whole buffer part of
an FMU state.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["ArrayVariables", "BufferBlock"]

_PLANS_KEPT = 64
_ALIGN = 8  # bytes: every buffer starts on an 8-byte boundary of the block

#: FMI type → (numpy dtype kind accepted, dtype of a request's values)
_KINDS = {"real": ("f", np.float64), "integer": ("iu", np.int64), "boolean": ("b", np.bool_)}


class BufferBlock:
    """Named C-contiguous arrays that are views of one contiguous byte array.

    Parameters
    ----------
    layout
        FMI type (``"real"``, ``"integer"``, ``"boolean"``) → sequence of (name, shape) of
        the buffers of that type, float64, int64 and bool respectively. The buffers of one
        type follow each other without gaps, in the order given, so that
        :attr:`storage` ``[kind]`` is a flat view of all of them.

    Attributes
    ----------
    memory : ndarray of uint8
        The block, every buffer's bytes; ``memory.copy()`` saves all of them at once.
    storage : dict
        FMI type → one-dimensional view (of that type's dtype) over its buffers.
    """

    def __init__(self, layout: Mapping[str, Sequence[tuple[str, tuple[int, ...]]]]) -> None:
        sizes = {kind: sum(int(np.prod(shape, dtype=np.int64)) for _, shape in buffers)
                 for kind, buffers in layout.items()}
        starts, total = {}, 0
        for kind in layout:
            starts[kind] = total
            nbytes = sizes[kind] * np.dtype(_KINDS[kind][1]).itemsize
            total += -(-nbytes // _ALIGN) * _ALIGN
        self.memory = np.zeros(total, dtype=np.uint8)
        self.storage: dict[str, np.ndarray] = {}
        self._arrays: dict[str, np.ndarray] = {}
        for kind, buffers in layout.items():
            dtype = np.dtype(_KINDS[kind][1])
            flat = self.memory[starts[kind]:starts[kind] + sizes[kind] * dtype.itemsize]
            self.storage[kind] = flat.view(dtype)
            offset = 0
            for name, shape in buffers:
                count = int(np.prod(shape, dtype=np.int64))
                self._arrays[name] = self.storage[kind][offset:offset + count].reshape(shape)
                offset += count

    def __getitem__(self, name: str) -> np.ndarray:
        """The buffer ``name`` (a view of the block: writes go to the block)."""
        return self._arrays[name]


class _Plan:
    """How one request maps onto the bound arrays.

    ``index`` (a slice or an intp array into ``storage``) when the whole request is one
    gather/scatter of one flat array; otherwise ``groups`` of (flat array, positions in the
    request, indices into the array), one per array.
    """

    __slots__ = ("dtype", "groups", "index", "storage")

    def __init__(self, dtype: type, groups: list[tuple[np.ndarray, list[int], list[int]]],
                 length: int) -> None:
        self.dtype = dtype
        self.storage = self.index = None
        self.groups = ()
        if len(groups) == 1 and groups[0][1] == list(range(length)):
            self.storage = groups[0][0]
            self.index = _as_index(groups[0][2])
        else:
            self.groups = tuple((array, np.array(pos, dtype=np.intp), np.array(ix, np.intp))
                                for array, pos, ix in groups)

    def gather(self, length: int) -> list:
        if self.storage is not None:
            return self.storage[self.index].tolist()
        out = np.empty(length, dtype=self.dtype)
        for array, positions, index in self.groups:
            out[positions] = array[index]
        return out.tolist()

    def scatter(self, values: Sequence) -> None:
        if self.storage is not None:
            self.storage[self.index] = values
            return
        values = np.asarray(values, dtype=self.dtype)
        for array, positions, index in self.groups:
            array[index] = values[positions]


def _as_index(indices: list[int]) -> slice | np.ndarray:
    """A slice for consecutive increasing indices (a cheaper gather), else an intp array."""
    if indices and indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.array(indices, dtype=np.intp)


class _Channel:
    """The bound variables of one FMI type and the plans of requests for them."""

    __slots__ = ("dtype", "elements", "last_read", "last_write", "plans", "storages")

    def __init__(self, kind: str) -> None:
        self.dtype = _KINDS[kind][1]
        #: value reference → (flat array, index into it, writable)
        self.elements: dict[int, tuple[np.ndarray, int, bool]] = {}
        self.storages: list[np.ndarray] = []
        self.forget()

    def forget(self) -> None:
        self.plans: dict[tuple[tuple[int, ...], bool], _Plan | None] = {}
        self.last_read: tuple[list, _Plan | None] = ([None], None)
        self.last_write: tuple[list, _Plan | None] = ([None], None)

    def read(self, vrs: Sequence[int]) -> list | None:
        last, plan = self.last_read
        if not (type(vrs) is list and vrs == last):
            plan = self._remember(vrs, writing=False)
        return None if plan is None else plan.gather(len(vrs))

    def write(self, vrs: Sequence[int], values: Sequence) -> bool:
        last, plan = self.last_write
        if not (type(vrs) is list and vrs == last):
            plan = self._remember(vrs, writing=True)
        if plan is None:
            return False
        plan.scatter(values)
        return True

    def _remember(self, vrs: Sequence[int], writing: bool) -> _Plan | None:
        """The plan of a request, kept as the last one of its direction."""
        plan = self._plan(vrs, writing)
        if writing:
            self.last_write = (list(vrs), plan)
        else:
            self.last_read = (list(vrs), plan)
        return plan

    def _plan(self, vrs: Sequence[int], writing: bool) -> _Plan | None:
        key = (tuple(vrs), writing)
        if key in self.plans:
            return self.plans[key]
        elements = self.elements
        plan = None
        if all(vr in elements and (elements[vr][2] or not writing) for vr in key[0]):
            # a value written twice: its last occurrence is the one kept, as in a loop of
            # per-variable sets
            last = {vr: position for position, vr in enumerate(key[0])} if writing else None
            groups: dict[int, tuple[np.ndarray, list[int], list[int]]] = {}
            for position, vr in enumerate(key[0]):
                if last is not None and last[vr] != position:
                    continue
                array, index, _ = elements[vr]
                entry = groups.setdefault(id(array), (array, [], []))
                entry[1].append(position)
                entry[2].append(index)
            plan = _Plan(self.dtype, list(groups.values()), len(key[0]))
        if len(self.plans) >= _PLANS_KEPT:
            self.plans.clear()
        self.plans[key] = plan
        return plan

    def flat_of(self, array: np.ndarray, index: tuple) -> tuple[np.ndarray, int]:
        """(flat array, index into it) of ``array[index]``: a declared storage when
        ``array`` lies inside one, else ``array``'s own flat view."""
        flat = int(np.ravel_multi_index(index, array.shape))
        start = array.__array_interface__["data"][0]
        for storage in self.storages:
            base = storage.__array_interface__["data"][0]
            if storage.dtype == array.dtype and base <= start < base + storage.nbytes:
                return storage, (start - base) // storage.itemsize + flat
        return array.reshape(-1), flat


class ArrayVariables:
    """Mixin (before ``Fmi2Slave`` in the bases) with bulk ``get_*``/``set_*`` of Real,
    Integer and Boolean variables."""

    def _channel(self, kind: str) -> _Channel:
        channels = self.__dict__.setdefault("_array_channels", {})
        if kind not in channels:
            channels[kind] = _Channel(kind)
        return channels[kind]

    def _use_block(self, layout: Mapping[str, Sequence[tuple[str, tuple[int, ...]]]]
                   ) -> BufferBlock:
        """A :class:`BufferBlock` of ``layout``, each buffer set as the attribute
        ``_<name>`` and the block declared (:meth:`_bind_block`)."""
        block = BufferBlock(layout)
        for buffers in layout.values():
            for name, _ in buffers:
                setattr(self, f"_{name}", block[name])
        self._bind_block(block)
        return block

    def _bind_block(self, block: BufferBlock) -> None:
        """Declare the buffers of ``block``: variables bound to elements of its arrays are
        then served by one index of the block's flat storage of their type."""
        for kind, storage in block.storage.items():
            channel = self._channel(kind)
            channel.storages.append(storage)
            channel.forget()

    def _bind_real(self, value_reference: int, array: np.ndarray, index: tuple,
                   writable: bool) -> None:
        """Declare the Real variable ``value_reference`` to be ``array[index]`` (see
        :meth:`_bind_array`)."""
        self._bind_array("real", value_reference, array, index, writable)

    def _bind_array(self, kind: str, value_reference: int, array: np.ndarray, index: tuple,
                    writable: bool) -> None:
        """Declare the variable ``value_reference`` of FMI type ``kind`` (``"real"``,
        ``"integer"`` or ``"boolean"``) to be ``array[index]``.

        Raises
        ------
        ValueError
            If ``array`` is not C-contiguous (its flat view would be a copy) or its dtype does
            not hold the type (float64 for Real, an integer dtype for Integer, bool for
            Boolean).
        """
        accepted, _ = _KINDS[kind]
        if (array.dtype.kind not in accepted or (kind == "real" and array.dtype != np.float64)
                or not array.flags.c_contiguous):
            raise ValueError(f"bulk {kind} variables need a C-contiguous array of that type, "
                             f"got {array.dtype} (contiguous: {array.flags.c_contiguous})")
        channel = self._channel(kind)
        flat, position = channel.flat_of(array, index)
        channel.elements[int(value_reference)] = (flat, position, bool(writable))
        channel.forget()

    def _gather(self, kind: str, vrs: Sequence[int]) -> list | None:
        channel = self.__dict__.get("_array_channels", {}).get(kind)
        return None if channel is None else channel.read(vrs)

    def _scatter(self, kind: str, vrs: Sequence[int], values: Sequence) -> bool:
        channel = self.__dict__.get("_array_channels", {}).get(kind)
        return channel is not None and channel.write(vrs, values)

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        """Values of the Real variables ``vrs`` (one gather when all are bound)."""
        out = self._gather("real", vrs)
        return super().get_real(vrs) if out is None else out

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set the Real variables ``vrs`` (one scatter when all are bound inputs or
        parameters; nothing, with a logged error, when one cannot be set:
        :meth:`_refused`)."""
        if not self._scatter("real", vrs, values) and not self._refused("Real", vrs):
            super().set_real(vrs, values)

    def get_integer(self, vrs: Sequence[int]) -> list[int]:
        """Values of the Integer variables ``vrs``."""
        out = self._gather("integer", vrs)
        return super().get_integer(vrs) if out is None else out

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Set the Integer variables ``vrs``."""
        if not self._scatter("integer", vrs, values) and not self._refused("Integer", vrs):
            super().set_integer(vrs, values)

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        """Values of the Boolean variables ``vrs``."""
        out = self._gather("boolean", vrs)
        return super().get_boolean(vrs) if out is None else out

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """Set the Boolean variables ``vrs``."""
        if not self._scatter("boolean", vrs, values) and not self._refused("Boolean", vrs):
            super().set_boolean(vrs, values)

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> None:
        """Set the String variables ``vrs`` (nothing, with a logged error, when one cannot
        be set: :meth:`_refused`)."""
        if not self._refused("String", vrs):
            super().set_string(vrs, values)

    def _initialised(self) -> bool:
        """Whether initialisation has ended (a slave with a built ``_model``)."""
        return getattr(self, "_model", None) is not None

    def _refused(self, kind: str, vrs: Sequence[int]) -> bool:
        """Whether ``fmi2Set<kind>`` of ``vrs`` is refused, the reason logged at error level:
        an unknown value reference, a variable of another type, an output (or a variable
        without a setter), or a fixed parameter once initialisation has ended. pythonfmu
        turns an exception raised here into fmi2Fatal, after which an instance may not even
        be freed; a refusal therefore sets nothing of the request, logs, and returns fmi2OK
        (docs/interface.md §5)."""
        from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

        initialised = self._initialised()
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                reason = f"no variable has value reference {vr}"
            elif type(var).__name__ != kind:
                reason = f"{var.name} is of type {type(var).__name__}, not {kind}"
            elif var.causality is Fmi2Causality.output or var.setter is None:
                reason = f"{var.name} is an output and cannot be set"
            elif initialised and var.variability is Fmi2Variability.fixed:
                reason = (f"{var.name} is a fixed parameter: it is set before "
                          "fmi2ExitInitializationMode")
            else:
                continue
            self.log(f"fmi2Set{kind}: {reason}; nothing of this call was set",
                     Fmi2Status.error)
            return True
        return False
