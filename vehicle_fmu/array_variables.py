"""Bulk access to FMI Real, Integer and Boolean variables that are elements of numpy arrays.

pythonfmu's ``get_real``/``set_real`` (and the Integer and Boolean ones) call one getter or
setter per value reference; a bridge slave with 80 contact slots exchanges about a thousand
Reals and 160 Integers and Booleans per coupling iteration that way. :class:`ArrayVariables`
is a mixin for a ``pythonfmu.Fmi2Slave`` whose coupling variables are elements of
C-contiguous numpy arrays (the slave's buffers, updated in place): it serves a request for
such variables with one gather or scatter per array, planned once per list of value
references (a master asks for the same list every step). Requests naming any other
variable, or writing a read-only one, take pythonfmu's own path (and its errors).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["ArrayVariables"]

_PLANS_KEPT = 64

#: per array: (the array, positions in the request, flat indices into the array)
_Plan = tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]

#: FMI type → (numpy dtype kind accepted, dtype of a request's values)
_KINDS = {"real": ("f", np.float64), "integer": ("iu", np.int64), "boolean": ("b", np.bool_)}


class ArrayVariables:
    """Mixin (before ``Fmi2Slave`` in the bases) with bulk ``get_*``/``set_*`` of Real,
    Integer and Boolean variables."""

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
        elements = self.__dict__.setdefault("_array_elements", {}).setdefault(kind, {})
        elements[int(value_reference)] = (array, int(np.ravel_multi_index(index, array.shape)),
                                          bool(writable))
        self.__dict__.setdefault("_array_plans", {})[kind] = {}

    def _plan(self, kind: str, vrs: Sequence[int], writing: bool) -> _Plan | None:
        plans = self.__dict__.setdefault("_array_plans", {}).setdefault(kind, {})
        key = (tuple(vrs), writing)
        if key in plans:
            return plans[key]
        elements = self.__dict__.get("_array_elements", {}).get(kind, {})
        groups: dict[int, tuple[np.ndarray, list[int], list[int]]] = {}
        plan = None
        if all(vr in elements and (elements[vr][2] or not writing) for vr in key[0]):
            for position, vr in enumerate(key[0]):
                array, flat, _ = elements[vr]
                entry = groups.setdefault(id(array), (array, [], []))
                entry[1].append(position)
                entry[2].append(flat)
            plan = tuple((array, np.array(pos, dtype=np.intp), np.array(flat, dtype=np.intp))
                         for array, pos, flat in groups.values())
        if len(plans) >= _PLANS_KEPT:
            plans.clear()
        plans[key] = plan
        return plan

    def _gather(self, kind: str, vrs: Sequence[int]) -> list | None:
        plan = self._plan(kind, vrs, writing=False)
        if plan is None:
            return None
        out = np.empty(len(vrs), dtype=_KINDS[kind][1])
        for array, positions, flat in plan:
            out[positions] = array.reshape(-1)[flat]
        return out.tolist()

    def _scatter(self, kind: str, vrs: Sequence[int], values: Sequence) -> bool:
        plan = self._plan(kind, vrs, writing=True)
        if plan is None:
            return False
        values = np.asarray(values, dtype=_KINDS[kind][1])
        for array, positions, flat in plan:
            array.reshape(-1)[flat] = values[positions]
        return True

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        """Values of the Real variables ``vrs`` (one gather per array when all are bound)."""
        out = self._gather("real", vrs)
        return super().get_real(vrs) if out is None else out

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set the Real variables ``vrs`` (one scatter per array when all are bound inputs or
        parameters)."""
        if not self._scatter("real", vrs, values):
            super().set_real(vrs, values)

    def get_integer(self, vrs: Sequence[int]) -> list[int]:
        """Values of the Integer variables ``vrs``."""
        out = self._gather("integer", vrs)
        return super().get_integer(vrs) if out is None else out

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Set the Integer variables ``vrs``."""
        if not self._scatter("integer", vrs, values):
            super().set_integer(vrs, values)

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        """Values of the Boolean variables ``vrs``."""
        out = self._gather("boolean", vrs)
        return super().get_boolean(vrs) if out is None else out

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """Set the Boolean variables ``vrs``."""
        if not self._scatter("boolean", vrs, values):
            super().set_boolean(vrs, values)
