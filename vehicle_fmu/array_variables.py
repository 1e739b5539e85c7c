"""Bulk access to FMI Real variables that are elements of numpy arrays.

pythonfmu's ``get_real``/``set_real`` call one getter or setter per value reference; a bridge
slave with 80 contact slots exchanges about a thousand Reals per coupling iteration that way.
:class:`ArrayVariables` is a mixin for a ``pythonfmu.Fmi2Slave`` whose coupling variables
are elements of C-contiguous numpy arrays (the slave's buffers, updated in place): it
serves a request for such variables with one gather or scatter per array, planned once per
list of value references (a master asks for the same list every step). Requests naming any
other variable, or writing a read-only one, take pythonfmu's own path (and its errors).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["ArrayVariables"]

_PLANS_KEPT = 64

#: per array: (the array, positions in the request, flat indices into the array)
_Plan = tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]


class ArrayVariables:
    """Mixin (before ``Fmi2Slave`` in the bases) with bulk ``get_real``/``set_real``."""

    def _bind_real(self, value_reference: int, array: np.ndarray, index: tuple,
                   writable: bool) -> None:
        """Declare the Real variable ``value_reference`` to be ``array[index]``.

        Raises
        ------
        ValueError
            If ``array`` is not a C-contiguous float array (its flat view would be a copy).
        """
        if array.dtype != np.float64 or not array.flags.c_contiguous:
            raise ValueError("bulk Real variables need a C-contiguous float64 array")
        elements = self.__dict__.setdefault("_real_elements", {})
        elements[int(value_reference)] = (array, int(np.ravel_multi_index(index, array.shape)),
                                          bool(writable))
        self.__dict__["_real_plans"] = {}

    def _real_plan(self, vrs: Sequence[int], writing: bool) -> _Plan | None:
        plans = self.__dict__.setdefault("_real_plans", {})
        key = (tuple(vrs), writing)
        if key in plans:
            return plans[key]
        elements = self.__dict__.get("_real_elements", {})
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

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        """Values of the Real variables ``vrs`` (one gather per array when all are bound)."""
        plan = self._real_plan(vrs, writing=False)
        if plan is None:
            return super().get_real(vrs)
        out = np.empty(len(vrs))
        for array, positions, flat in plan:
            out[positions] = array.reshape(-1)[flat]
        return out.tolist()

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set the Real variables ``vrs`` (one scatter per array when all are bound inputs or
        parameters)."""
        plan = self._real_plan(vrs, writing=True)
        if plan is None:
            super().set_real(vrs, values)
            return
        values = np.asarray(values, dtype=float)
        for array, positions, flat in plan:
            array.reshape(-1)[flat] = values[positions]
