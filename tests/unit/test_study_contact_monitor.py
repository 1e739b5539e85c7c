"""The contact-loss monitor's warnings are capped per run; every event is still recorded."""

from __future__ import annotations

import logging

import numpy as np

from cosim.study.contact_loss import WARNED_EVENTS, ContactLossMonitor


def test_warnings_stop_after_the_cap_but_every_event_is_recorded(caplog) -> None:
    """Two vehicles whose 16 wheels lose contact one per sample (and regain it the next):
    16 events, all handed to the run file's table, the first WARNED_EVENTS warned one each,
    then one line saying the rest go to the table only."""
    recorded = []
    monitor = ContactLossMonitor("warn", 2, time_offset_s=0.5, record=recorded.append)
    on = [np.ones(8, dtype=bool)] * 2
    with caplog.at_level(logging.WARNING, logger="cosim.study.contact_loss"):
        for sample in range(16):
            loads = np.full(16, 7e4)
            loads[sample] = -1e3
            monitor.check(1.0 + 0.01 * sample, [loads[:8], loads[8:]], on)
    assert len(recorded) == len(monitor.events) == 16
    assert [(e.vehicle, e.wheel) for e in recorded] == [(1 + i // 8, 1 + i % 8)
                                                         for i in range(16)]
    messages = [r.getMessage() for r in caplog.records]
    assert len(messages) == WARNED_EVENTS + 1
    assert all("lost contact" in m for m in messages[:WARNED_EVENTS])
    assert "without a warning each" in messages[-1]
