"""A linear time-invariant mock subsystem, integrated exactly, that logs its calls.

``x' = A x + B u(τ)``, ``y = C x + D u(t + h)``, with ``u`` held over the step at the value set
(an end-of-step value under the input convention) or, after ``set_input_slopes``, linear in
time from the value set at the step start. The step is exact: the matrix exponential of the
augmented system ``[[A, B, 0], [0, 0, I], [0, 0, 0]]·h`` gives the state transition and the
responses to a constant and to a ramp input. Algorithm tests use it where an FMU would hide the
arithmetic; its rollback and directional derivatives are exact.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.linalg import expm

from cosim.master.subsystem import Capabilities, Subsystem
from cosim.master.variables import Variable, VariableType


class LinearMockSubsystem(Subsystem):
    """Exactly integrated LTI subsystem with named Real inputs and outputs.

    Parameters
    ----------
    name
        Instance name.
    A, B, C, D
        System matrices, shapes (n, n), (n, m), (p, n), (p, m).
    x0
        Initial state, shape (n,).
    input_names, output_names
        Names of the m inputs and p outputs.
    can_get_and_set_state, can_interpolate_inputs
        Capability flags (both behaviours are always implemented).
    """

    def __init__(self, name: str, A, B, C, D, x0, input_names: Sequence[str],
                 output_names: Sequence[str], can_get_and_set_state: bool = True,
                 can_interpolate_inputs: bool = True) -> None:
        super().__init__()
        self.name = name
        self.A, self.B = np.atleast_2d(A).astype(float), np.atleast_2d(B).astype(float)
        self.C, self.D = np.atleast_2d(C).astype(float), np.atleast_2d(D).astype(float)
        self.x0 = np.asarray(x0, dtype=float).copy()
        self.input_names, self.output_names = list(input_names), list(output_names)
        variables = [Variable(n, k, VariableType.REAL, "input", start=0.0)
                     for k, n in enumerate(self.input_names)]
        variables += [Variable(n, 1000 + k, VariableType.REAL, "output")
                      for k, n in enumerate(self.output_names)]
        self.variables = {v.name: v for v in variables}
        self.capabilities = Capabilities(can_get_and_set_state, can_interpolate_inputs, True)
        self.calls: list[tuple] = []
        self._cache: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._states: dict[int, tuple] = {}
        self._next = 0

    def _transition(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if h not in self._cache and not self.B.any():  # a static map: no input dynamics
            n, m = self.B.shape
            self._cache[h] = (expm(self.A * h), np.zeros((n, m)), np.zeros((n, m)))
        if h not in self._cache:
            n, m = self.B.shape
            big = np.zeros((n + 2 * m, n + 2 * m))
            big[:n, :n] = self.A
            big[:n, n:n + m] = self.B
            big[n:n + m, n + m:] = np.eye(m)
            e = expm(big * h)
            # e[:n, n:n+m]: response to a constant input; e[:n, n+m:]: to u(τ) = τ·slope
            self._cache[h] = (e[:n, :n], e[:n, n:n + m], e[:n, n + m:])
        return self._cache[h]

    def _input_map(self) -> list[int]:
        names = self.inputs.names[VariableType.REAL]
        return [self.input_names.index(n) for n in names]

    def setup(self, start_time: float, stop_time: float | None,
              start_values: Mapping[str, float | int | bool]) -> None:
        self.calls.append(("setup", start_time))
        self.t = start_time
        self.x = self.x0.copy()
        self.u = np.zeros(len(self.input_names))
        for name, value in start_values.items():
            self.u[self.input_names.index(name)] = value
        self.slope = np.zeros_like(self.u)
        self._last = (self.x.copy(), self.u.copy(), self.slope.copy(), 0.0)

    def initialize(self) -> None:
        self.calls.append(("initialize",))

    def set_inputs(self) -> None:
        self.calls.append(("set_inputs",))
        self.u[self._input_map()] = self.inputs.values[VariableType.REAL]
        self.slope[:] = 0.0

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        self.calls.append(("set_input_slopes",))
        self.slope[self._input_map()] = slopes

    def _advance(self, x, u, slope, h):
        phi, gamma0, gamma1 = self._transition(h)
        return phi @ x + gamma0 @ u + gamma1 @ slope

    def do_step(self, t: float, h: float) -> None:
        self.calls.append(("do_step", t, h))
        self._last = (self.x.copy(), self.u.copy(), self.slope.copy(), h)
        self.x = self._advance(self.x, self.u, self.slope, h)
        self.t = t + h

    def _output_values(self) -> np.ndarray:
        return self.C @ self.x + self.D @ (self.u + self.slope * self._last[3])

    def get_outputs(self) -> None:
        self.calls.append(("get_outputs",))
        y = self._output_values()
        names = self.outputs.names[VariableType.REAL]
        self.outputs.values[VariableType.REAL][:] = [y[self.output_names.index(n)]
                                                     for n in names]

    def save_state(self) -> int:
        self.calls.append(("save_state",))
        self._next += 1
        self._states[self._next] = (self.t, self.x.copy(), self.u.copy(), self.slope.copy(),
                                    self._last)
        return self._next

    def restore_state(self, index: int) -> None:
        self.calls.append(("restore_state", index))
        t, x, u, slope, last = self._states[index]
        self.t, self.x, self.u, self.slope, self._last = t, x.copy(), u.copy(), slope.copy(), last

    def release_state(self, index: int) -> None:
        self.calls.append(("release_state", index))
        del self._states[index]

    def output_input_jacobian(self) -> np.ndarray:
        _, gamma0, _ = self._transition(self._last[3])
        full = self.C @ gamma0 + self.D
        rows = [self.output_names.index(n) for n in self.outputs.names[VariableType.REAL]]
        return full[np.ix_(rows, self._input_map())]
