"""Exception hierarchy shared by every part of cosim.

Bad input raises a subclass of :class:`CosimError` whose message names the place of the
problem (file and line, configuration key, FMU and FMI call, time step). The command-line
interface turns any :class:`CosimError` into a one-paragraph message and exit status 2.
"""

from __future__ import annotations

from collections.abc import Iterable


class CosimError(Exception):
    """Base class of every error cosim raises on purpose.

    Errors cross process boundaries (study workers, Dask): a subclass's ``__init__`` takes
    its own arguments, not its message, so pickling restores the instance from its message
    and attributes instead of calling ``__init__`` again (which would fail, and a process
    pool whose result cannot be unpickled breaks, failing every run in it).
    """

    def __reduce__(self) -> tuple:
        return _restore_error, (type(self), self.args, self.__dict__.copy())


def _restore_error(cls: type[BaseException], args: tuple, state: dict) -> BaseException:
    """Unpickle an error of :class:`CosimError` (see there): its message and attributes."""
    error = cls.__new__(cls, *args)
    error.args = args
    error.__dict__.update(state)
    return error


class ConfigurationError(CosimError, ValueError):
    """Invalid configuration: collects every problem found and reports them at once.

    Parameters
    ----------
    problems
        One human-readable line per problem, each naming its key or place.
    context
        What was being validated (a file name, a scenario name).
    """

    def __init__(self, problems: Iterable[str], context: str = "") -> None:
        self.problems = list(problems)
        self.context = context
        head = f"{context}: " if context else ""
        count = len(self.problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{head}{count} problem{'s' if count != 1 else ''}:\n{lines}")


class RecordError(CosimError, ValueError):
    """A ground-motion record that cannot be read; names the file and, where known, the line."""

    def __init__(self, path: str, message: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        where = f"{self.path}, line {line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class SubsystemError(CosimError, RuntimeError):
    """A subsystem (FMU) failed: names the instance, the call and the simulation time."""

    def __init__(
        self, instance: str, call: str, time: float | None, message: str = ""
    ) -> None:
        self.instance = instance
        self.call = call
        self.time = time
        when = f" at t = {time:.6g} s" if time is not None else ""
        tail = f": {message}" if message else ""
        super().__init__(f"{instance}: {call} failed{when}{tail}")


class ConvergenceError(CosimError, RuntimeError):
    """Iterations did not converge: names the step, time, iteration count and residual."""

    def __init__(
        self, step: int, time: float, iterations: int, residual: float, what: str = "coupling"
    ) -> None:
        self.step = step
        self.time = time
        self.iterations = iterations
        self.residual = residual
        self.what = what
        super().__init__(
            f"{what} did not converge at step {step} (t = {time:.6g} s) after "
            f"{iterations} iterations; residual {residual:.3e}"
        )
