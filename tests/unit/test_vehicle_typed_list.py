"""The typed Lists of the batch kernel's per-vehicle arguments
(:func:`vehicle_fmu.newton_kernel.typed_list`)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from vehicle_fmu.newton_kernel import _appended, _list_of, typed_list


def _items(n: int) -> tuple:
    return tuple((np.full(3, float(k)), np.arange(k, k + 2, dtype=np.int64), float(k))
                 for k in range(n))


def test_the_list_holds_the_items_in_order_the_arrays_themselves():
    """Ten tuples of two arrays and a float: the List's items are the tuples in order, its
    arrays the very arrays given (the batch kernel writes through some of them)."""
    items = _items(10)
    out = typed_list(items)
    assert len(out) == 10
    for k, (a, b, c) in enumerate(out):
        assert c == float(k)
        np.testing.assert_array_equal(a, items[k][0])
        np.testing.assert_array_equal(b, items[k][1])
    out[3][0][1] = -1.0
    assert items[3][0][1] == -1.0


def test_one_compiled_function_serves_every_length():
    """Lists of one and of ten items are of one type, built by the same two compiled
    functions of one item each: a batch of one vehicle loads nothing more than one of ten
    (the function of the whole tuple was compiled once per length)."""
    one = typed_list(_items(2))
    compiled = len(_list_of.signatures), len(_appended.signatures)
    ten = typed_list(_items(10))
    assert numba.typeof(one) == numba.typeof(ten) == numba.typeof(typed_list(_items(1)))
    assert (len(_list_of.signatures), len(_appended.signatures)) == compiled


def test_an_empty_list_is_refused():
    with pytest.raises(ValueError, match="at least one item"):
        typed_list(())
