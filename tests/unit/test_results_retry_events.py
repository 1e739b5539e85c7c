"""Rows of the run file's ``/events/retries`` table (``cosim.results.events``)."""

from __future__ import annotations

import numpy as np

from cosim.results.events import MESSAGE_BYTES, RETRIES_TABLE, RetryEvent


def _through_table(event: RetryEvent) -> RetryEvent:
    """The event after a trip through one row of the table's structured dtype."""
    return RetryEvent.from_row(np.array([event.row()], dtype=RETRIES_TABLE.dtype)[0])


def test_event_survives_a_row_unchanged():
    """Every field of an event with a short message comes back exactly."""
    event = RetryEvent(31, 0.27, 0.3, 0.01, "vehicle_01",
                       "vehicle_01: fmi2DoStep failed at t = 0.3 s: returned fmi2Discard")
    assert _through_table(event) == event


def test_long_message_is_cut_on_a_character_boundary():
    """A message longer than the field keeps the longest prefix whose UTF-8 form fits
    (written out: 'aτ' is 3 bytes, so 170 pairs and one 'a' fill 511 of the 512 bytes and
    the next 'τ' would need 513)."""
    text = "aτ" * 200
    prefix = max((text[:k] for k in range(len(text) + 1)
                  if len(text[:k].encode("utf-8")) <= MESSAGE_BYTES), key=len)
    assert prefix == "aτ" * 170 + "a"
    back = _through_table(RetryEvent(1, 0.0, 0.03, 0.01, "bridge", text))
    assert back.message == prefix and back.subsystem == "bridge"
