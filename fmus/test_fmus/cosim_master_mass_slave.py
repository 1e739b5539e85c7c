"""pythonfmu test slave: a mass on a wall spring driven by a force input, backward Euler.

m (v1 − v0)/h = −k_wall·x1 + f_in(t + h), x1 = x0 + h·v1, with f_in read as the end-of-step
value (the project's input convention). Outputs x [m] and v [m/s]. The FMU state is the
slave's own (x, v) pair, deep-copied on save and restore.

Fault injection: with ``fail_time >= 0``, ``do_step`` raises a RuntimeError for every step
ending after ``fail_time`` [s], as a slave whose physics fails would.
"""

import copy

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class CosimMasterMass(Fmi2Slave):
    """Mass–spring slave with end-of-step force input."""

    author = "cosim"
    description = "mass on a wall spring, backward Euler, force input"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m = 1.0
        self.k_wall = 1.0
        self.x0 = 0.0
        self.fail_time = -1.0
        self.f_in = 0.0
        self.x = 0.0
        self.v = 0.0
        for name in ("m", "k_wall", "x0", "fail_time"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("f_in", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.x, self.v = self.x0, 0.0

    def do_step(self, current_time, step_size):
        h = step_size
        if self.fail_time >= 0.0 and current_time + h > self.fail_time + 1e-12:
            raise RuntimeError(f"injected failure in the step from t = {current_time:g} s: "
                               f"displacement {self.x:g} m")
        v1 = (self.m * self.v / h - self.k_wall * self.x + self.f_in) / (
            self.m / h + h * self.k_wall)
        self.x, self.v = self.x + h * v1, v1
        return True

    def _get_fmu_state(self):
        return copy.deepcopy({"x": self.x, "v": self.v, "f_in": self.f_in})

    def _set_fmu_state(self, state):
        state = copy.deepcopy(state)
        self.x, self.v, self.f_in = state["x"], state["v"], state["f_in"]
