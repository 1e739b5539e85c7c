"""Which discrete input values an FMU instance certainly holds, so that an unchanged set
call can be left out.

FMI 2.0 lets a master skip setting an input whose value has not changed: the instance keeps
the last value set. A co-simulation with rollback restores the instance's state at every
iteration, though, and an FMU state holds the inputs as well (FMI 2.0.4, section 2.1.8), so
after ``fmi2SetFMUstate`` the instance holds the values it held when that state was saved;
an FMU that leaves its inputs out of its states holds the last values set instead. A value
is taken as held only where both readings agree:

- after a set call that succeeded, the values it passed;
- a saved state keeps what was held when it was saved;
- restoring a state keeps a transfer's held values only if the state's are the same (either
  reading then gives them); otherwise they are unknown until the next set.

Unknown values (before the first set, after a failed or refused call) are always sent.
Values are compared as the bytes of the master's buffer, so the test is exact (NaN too).

The master's discrete (Integer and Boolean) inputs are what this serves: in a train–bridge
run the bridge's contact-slot flags and track numbers change only when a wheel enters or
leaves the deck, and were set at every coupling iteration (two calls of 80 values each, about
15 µs through pythonfmu's wrapper).
"""

from __future__ import annotations

import numpy as np

__all__ = ["HeldInputs"]


class HeldInputs:
    """The values n transfers (one FMI set call each, by position) certainly hold."""

    __slots__ = ("_saved", "held")

    def __init__(self, n: int) -> None:
        #: per transfer, the bytes of the values the instance holds, or None (unknown)
        self.held: list[bytes | None] = [None] * n
        self._saved: dict[int, tuple[bytes | None, ...]] = {}

    def unchanged(self, k: int, values: np.ndarray) -> bool:
        """Whether transfer ``k``'s ``values`` are those the instance holds (the set call
        may be left out)."""
        held = self.held[k]
        return held is not None and held == values.tobytes()

    def sending(self, k: int) -> None:
        """Transfer ``k``'s set call is being made: its values unknown until :meth:`sent`
        (a call that fails leaves them so)."""
        self.held[k] = None

    def sent(self, k: int, values: np.ndarray) -> None:
        """Transfer ``k``'s set call of ``values`` succeeded."""
        self.held[k] = values.tobytes()

    def forget(self) -> None:
        """Every transfer's values unknown (a call failed, or the instance is new)."""
        self.held = [None] * len(self.held)

    def saved(self, index: int) -> None:
        """The instance's state was saved as ``index``."""
        self._saved[index] = tuple(self.held)

    def restored(self, index: int) -> None:
        """The instance's state ``index`` was restored."""
        saved = self._saved.get(index)
        if saved is None:
            self.forget()
            return
        self.held = [h if h == s else None for h, s in zip(self.held, saved, strict=True)]

    def released(self, index: int) -> None:
        """State ``index`` was freed."""
        self._saved.pop(index, None)
