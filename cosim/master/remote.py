"""FMUs hosted in a worker process, stepped while the master steps the others.

A Python FMU runs inside the interpreter of the process that loads it, so FMUs in one
process step one after the other whatever the master does (threads gain nothing: the
GIL). A :class:`FmuHost` starts one worker process that loads FMUs of its own; each is seen
by the master through a :class:`RemoteFmu`, a :class:`~cosim.master.subsystem.Subsystem`
like any other. Its hot-path calls do not wait: :meth:`RemoteFmu.start_advance` copies the
inputs into shared memory and posts the step, and :meth:`RemoteFmu.finish_advance` waits
for it and copies the outputs back, so a scheme that starts the steps of subsystems that do
not feed each other (the vehicles of a train) before finishing them runs the worker's
FMUs while the master steps its own (:class:`~cosim.master.implicit.ImplicitScheme`).

Every call of a remote FMU is that of the same :class:`~cosim.master.fmu.FmuSubsystem` (or
subclass) in the worker, built there from the same arguments, with the same values in and
out: results are those of the FMU in the master process, bit for bit.

Transport:

- the state calls and the steps go through a ring of commands in shared memory, executed
  in the order posted; the worker polls it (a round trip under a microsecond, where a pipe
  takes 30–100 µs) and sleeps after :data:`SPIN_S` without work;
- every other call (set-up, initialisation, termination, the slow path of
  ``set_inputs``/``do_step``/``get_outputs``, the directional derivatives) goes through a
  pipe, after the ring has been worked off;
- an error of a posted command is kept with its sequence number and raised by the first
  wait for that command or a later one (with its type and message: a rejected step is a
  :class:`~cosim.master.rejection.StepRejectedError` in the master too); the worker goes on
  with the commands after it, as the FMU's own later calls would fail or not, and a
  failed sweep takes the errors of the steps it no longer needs
  (:meth:`RemoteFmu.abandon_advance`);
- the worker's log records are passed on to the master's loggers of the same names;
- a worker that dies is reported as a :class:`~cosim.errors.SubsystemError` naming the FMU
  waited for and the exit code, not waited for forever.
"""

from __future__ import annotations

import contextlib
import logging
import logging.handlers
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
import weakref
from collections.abc import Mapping
from multiprocessing import shared_memory
from typing import Any

import numpy as np

from cosim.collection import young_collections_only
from cosim.errors import SubsystemError
from cosim.master.subsystem import IOBinding, Subsystem
from cosim.master.variables import TYPES

__all__ = ["SPIN_S", "FmuHost", "RemoteFmu", "start_method"]

log = logging.getLogger(__name__)

SPIN_S = 0.005
"""Seconds the worker polls the command ring without work before it sleeps between polls
(:data:`_NAP_S`): inside a run it finds the next command while polling; between runs and
during long pauses of the master it leaves the core alone."""

_NAP_S = 2e-4
_RING = 512

# control words: commands posted, commands done, the first failed command not yet reported
# (0: none)
_POSTED, _DONE, _FAILED = 0, 1, 2
_CONTROL_WORDS = 8
_SAVE, _RESTORE, _RELEASE, _ADVANCE = 1.0, 2.0, 3.0, 4.0


def start_method() -> str:
    """How a worker process starts: ``fork`` on Linux while the master runs no other
    thread (the worker then inherits the master's imported modules and numba's initialised
    registries: the paper case's set-up 0.67–0.88 s instead of 1.00–1.40 s; the threads
    forwarding the log records of workers started before do not count),
    else ``spawn`` (a new interpreter: on macOS and Windows, where forking is not safe or
    not available, and beside other threads, a lock one of them holds at the fork would
    stay held in the worker)."""
    others = [t for t in threading.enumerate()
              if t is not threading.current_thread() and t not in _FORWARDING]
    if sys.platform.startswith("linux") and not others:
        return "fork"
    return "spawn"


_FORWARDING: weakref.WeakSet[threading.Thread] = weakref.WeakSet()
"""The threads forwarding the workers' log records (:class:`FmuHost`): waiting on their
queues, whose locks a forked process does not use, they do not keep a later worker from
being forked."""


def _portable(exc: BaseException) -> bytes:
    """An exception as bytes for the other process: pickled itself when it comes back from
    a pickle with its type and text (the OSError family keeps its fields that way); else as
    ``(type, args, attributes)``, which pickles where the exception does not (a custom
    ``__init__``, as :class:`~cosim.errors.SubsystemError`'s); a ``RuntimeError`` with its
    type's name and text when even that fails."""
    try:
        payload = pickle.dumps(exc)
        back = pickle.loads(payload)
        if type(back) is type(exc) and str(back) == str(exc):
            return payload
    except Exception:
        pass
    try:
        return pickle.dumps(("rebuild", type(exc), exc.args, dict(vars(exc))))
    except Exception:
        return pickle.dumps(RuntimeError(f"{type(exc).__name__}: {exc}"))


def _buffer_layout(sizes: list[int]) -> tuple[list[tuple[int, int, np.dtype]], int]:
    """Where the arrays of a buffers segment lie: per type of :data:`TYPES` the inputs'
    values, then per type the outputs' (``sizes`` in that order), each of its type's dtype
    and aligned to 8 bytes, as ``(offset, size, dtype)``; and the segment's size [bytes]."""
    layout, offset = [], 0
    for size, dtype in zip(sizes, [np.dtype(t.dtype) for t in TYPES] * 2, strict=True):
        layout.append((offset, size, dtype))
        offset += 8 * -(-size * dtype.itemsize // 8)
    return layout, max(offset, 8)


def _typed_arrays(buffer, sizes: list[int]) -> list[np.ndarray]:
    """The arrays of a buffers segment (:func:`_buffer_layout`)."""
    return [np.ndarray(size, dtype, buffer, offset)
            for offset, size, dtype in _buffer_layout(sizes)[0]]


def _control_arrays(buffer) -> tuple[np.ndarray, np.ndarray]:
    """The control words and the command ring ((_RING, 5): operation, FMU, argument, t, h)
    of a host's control segment."""
    words = np.ndarray(_CONTROL_WORDS + 5 * _RING, np.float64, buffer)
    return words[:_CONTROL_WORDS], words[_CONTROL_WORDS:].reshape(_RING, 5)


def _attached(name: str) -> shared_memory.SharedMemory:
    """A segment the master made (and unlinks). A worker (forked or spawned) shares the
    master's resource tracker, whose record of the segment is a set: attaching adds
    nothing."""
    return shared_memory.SharedMemory(name=name)


def _rebuilt(payload: bytes) -> BaseException:
    """The exception :func:`_portable` made bytes of."""
    found = pickle.loads(payload)
    if isinstance(found, BaseException):
        return found
    _, kind, args, attributes = found
    exc = kind.__new__(kind)
    BaseException.__init__(exc, *args)
    vars(exc).update(attributes)
    return exc


class _Forwarder:
    """Hands the worker's log records to the master's loggers of the same names."""

    @staticmethod
    def handle(record: logging.LogRecord) -> None:
        logger = logging.getLogger(record.name)
        if logger.isEnabledFor(record.levelno):
            logger.handle(record)


class FmuHost:
    """A worker process hosting FMUs for the master (see the module docstring).

    Parameters
    ----------
    name
        For messages (``"worker 1"``, say).
    method
        How the worker starts, ``"fork"`` or ``"spawn"``; default :func:`start_method`.

    Use as a context manager, or call :meth:`close`: the worker is stopped (and killed if it
    does not stop) and the shared memory freed.
    """

    def __init__(self, name: str = "worker", method: str | None = None) -> None:
        self.name = name
        self.method = start_method() if method is None else method
        if self.method not in ("fork", "spawn"):
            raise ValueError(f"start method must be 'fork' or 'spawn', got {self.method!r}")
        context = multiprocessing.get_context(self.method)
        self._control_memory = shared_memory.SharedMemory(
            create=True, size=8 * (_CONTROL_WORDS + 5 * _RING))
        self._control, self._ring = _control_arrays(self._control_memory.buf)
        self._control[:] = 0.0
        self._posted = 0
        self._log_queue = context.Queue()
        self._listener = logging.handlers.QueueListener(self._log_queue, _Forwarder())
        self._pipe, child = context.Pipe()
        self._replies = 0  # calls sent whose reply is still to be read
        self._sent = 0  # calls sent
        self._fmus: list[RemoteFmu] = []
        self._buffers: list[shared_memory.SharedMemory] = []
        self._process = context.Process(
            target=_serve, name=f"cosim {name}", daemon=True,
            args=(child, self._control_memory.name, self._log_queue,
                  logging.getLogger().getEffectiveLevel()))
        self._process.start()
        self._listener.start()  # after the start: a forked worker inherits no thread of it
        _FORWARDING.add(self._listener._thread)
        child.close()
        self._closed = False

    # -- the FMUs ---------------------------------------------------------------------------
    def add(self, kind: type, *args: Any, **kwargs: Any) -> RemoteFmu:
        """An FMU of class ``kind`` (an :class:`~cosim.master.fmu.FmuSubsystem`), built as
        ``kind(*args, **kwargs)`` both here (for its variables and capabilities) and in the
        worker (which runs it). The arguments must pickle."""
        local = kind(*args, **kwargs)
        fmu = RemoteFmu(self, len(self._fmus), local)
        self._send(("add", kind, args, kwargs))
        self._fmus.append(fmu)
        return fmu

    # -- the pipe ---------------------------------------------------------------------------
    def _send(self, message: tuple) -> None:
        """Send a call whose reply is collected by the next :meth:`_call` (its failure
        raised there)."""
        self._refuse_if_closed()
        self._pipe.send(message)
        self._replies += 1
        self._sent += 1

    def _call(self, message: tuple) -> Any:
        """Work off the ring, send ``message`` and return the worker's reply (raising its
        error, or that of an earlier call or posted command)."""
        if message[0] != "errors":
            self.wait(self._posted, None)
        self._send(message)
        return self.collect(self._sent)

    def collect(self, sent: int) -> Any:
        """Read the replies of the calls sent so far up to the ``sent``-th (of this host's
        calls, counted from 1); the last one read, or the first error among them raised."""
        first_error, result = None, None
        while self._replies and self._sent - self._replies < sent:
            while not self._pipe.poll(1.0):
                if not self._process.is_alive():
                    self._lost(None, f"exited with code {self._process.exitcode}")
            try:
                reply = self._pipe.recv_bytes()
            except EOFError:
                self._lost(None, "closed its end")
            self._replies -= 1  # counted as soon as it is read, whatever it holds
            try:
                ok, value = pickle.loads(reply)
            except Exception as exc:  # a reply that does not unpickle here
                ok, value = False, _portable(RuntimeError(
                    f"{self.name}: a reply of the worker process could not be read: {exc}"))
            if not ok and first_error is None:
                first_error = value
            result = value
        if first_error is not None:
            raise _rebuilt(first_error)
        return result

    # -- the ring ---------------------------------------------------------------------------
    def post(self, op: float, index: int, argument: float = 0.0, t: float = 0.0,
             h: float = 0.0) -> int:
        """Post one command to the ring; its sequence number (1, 2, …)."""
        self._refuse_if_closed()
        control, sequence = self._control, self._posted + 1
        while sequence - control[_DONE] > _RING:  # full: let the worker catch up
            self._spin_until(sequence - _RING, None)
        self._ring[self._posted % _RING] = (op, index, argument, t, h)
        control[_POSTED] = sequence  # published after the slot (x86-64 keeps store order)
        self._posted = sequence
        return sequence

    def wait(self, sequence: int, fmu: RemoteFmu | None) -> None:
        """Until the commands up to ``sequence`` are done; raise the error of the first of
        them that failed (the errors of the others up to ``sequence`` dropped: in the
        master's process the calls after a failed one would not have been made)."""
        errors = self.settle(sequence, fmu)
        if errors:
            raise errors[0]

    def settle(self, sequence: int, fmu: RemoteFmu | None = None) -> list[BaseException]:
        """Until the commands up to ``sequence`` are done; the errors of those that failed,
        in the order posted, taken from the worker."""
        self._refuse_if_closed()
        control = self._control
        if control[_DONE] < sequence:
            self._spin_until(sequence, fmu)
        failed = control[_FAILED]
        if not failed or failed > sequence:
            return []
        return [_rebuilt(e) for e in self._call(("errors", sequence))]

    def _spin_until(self, sequence: float, fmu: RemoteFmu | None) -> None:
        control, process = self._control, self._process
        spins = 0
        while control[_DONE] < sequence:
            spins += 1
            if not spins & 0xF:  # leave the core to the worker if it waits for one
                os.sched_yield()
                if not spins & 0x3FF and not process.is_alive():
                    self._lost(fmu, f"exited with code {process.exitcode}")

    def _lost(self, fmu: RemoteFmu | None, what: str):
        name = fmu.name if fmu is not None else self.name
        code = self._process.exitcode
        self._closed = True
        raise SubsystemError(name, "worker process", None,
                             f"the {self.name} process hosting it {what}"
                             + ("" if code is None or what.startswith("exited")
                                else f" (exit code {code})"))

    def _refuse_if_closed(self) -> None:
        if self._closed:
            raise SubsystemError(self.name, "worker process", None,
                                 "the worker process is stopped")

    # -- shared buffers ---------------------------------------------------------------------
    def buffers(self, sizes: list[int]) -> tuple[str, list[np.ndarray]]:
        """A shared segment of the arrays of :func:`_typed_arrays` (zeros): its name and
        the arrays."""
        memory = shared_memory.SharedMemory(create=True, size=_buffer_layout(sizes)[1])
        self._buffers.append(memory)
        memory.buf[:] = bytes(memory.size)
        return memory.name, _typed_arrays(memory.buf, sizes)

    # -- end --------------------------------------------------------------------------------
    def close(self) -> None:
        """Stop the worker (terminating its FMUs that are not yet) and free the shared
        memory. Safe to call more than once."""
        if self._process is None:
            return
        process, self._process = self._process, None
        if not self._closed and process.is_alive():
            with contextlib.suppress(Exception):
                self._pipe.send(("stop",))
            process.join(10.0)
        if process.is_alive():
            process.kill()
            process.join(5.0)
        self._closed = True
        self._listener.stop()
        self._log_queue.close()
        self._pipe.close()
        self._control, self._ring = None, None
        for memory in [self._control_memory, *self._buffers]:
            with contextlib.suppress(Exception):
                memory.close()
                memory.unlink()
        self._buffers = []

    def __enter__(self) -> FmuHost:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


class RemoteFmu(Subsystem):
    """An FMU running in a :class:`FmuHost`'s worker (made by :meth:`FmuHost.add`).

    Its name, variables, capabilities and units are those of the local twin (the same class
    built from the same arguments, never set up); every call is the twin's in the worker.
    """

    asynchronous = True
    """Steps started by :meth:`start_advance` run while the master goes on."""

    def __init__(self, host: FmuHost, index: int, local: Subsystem) -> None:
        super().__init__()
        self.host, self.index, self.local = host, index, local
        self.name = local.name
        self.variables = local.variables
        self.string_variables = local.string_variables
        self.capabilities = local.capabilities
        self.unit_definitions = local.unit_definitions
        self.output_call = local.output_call
        self._next_state = 0
        self._last = 0
        self._initialized = 0  # the host's call count after start_initialize
        self._in_pairs: list[tuple[np.ndarray, np.ndarray]] = []
        self._out_pairs: list[tuple[np.ndarray, np.ndarray]] = []

    def present_as(self, aliases: Mapping[str, Any]) -> None:
        """As :meth:`~cosim.master.fmu.FmuSubsystem.present_as`, here and in the worker."""
        self.local.present_as(aliases)
        self.variables = self.local.variables
        self.host._send(("call", self.index, "present_as", (dict(aliases),)))

    # -- the pipe calls ---------------------------------------------------------------------
    def _call(self, method: str, *args: Any) -> Any:
        try:
            return self.host._call(("call", self.index, method, args))
        except BaseException as exc:
            self._failed_remotely(exc)
            raise

    def _failed_remotely(self, exc: BaseException) -> None:
        """Let the local twin see a failure of a worker's FMU (a rejected step noted, say:
        its own copy of the notes is the worker's)."""
        hook = getattr(self.local, "failed_remotely", None)
        if hook is not None:
            hook(exc)

    def setup(self, start_time: float, stop_time: float | None,
              start_values: Mapping[str, float | int | bool]) -> None:
        sizes = [len(self.inputs.values[t]) for t in TYPES] + [
            len(self.outputs.values[t]) for t in TYPES]
        segment, arrays = self.host.buffers(sizes)
        n = len(TYPES)
        self._in_pairs = [(a, self.inputs.values[t])
                          for a, t in zip(arrays[:n], TYPES, strict=True) if len(a)]
        self._out_pairs = [(a, self.outputs.values[t])
                           for a, t in zip(arrays[n:], TYPES, strict=True) if len(a)]
        names = ({t: list(self.inputs.names[t]) for t in TYPES},
                 {t: list(self.outputs.names[t]) for t in TYPES})
        # not waited for: the worker sets its FMU up (the first set-up also imports the
        # FMU's modules there) while the master sets up the others; a failure is raised by
        # the next call that waits (initialize)
        self.host._send(("call", self.index, "setup",
                         (segment, sizes, names, start_time, stop_time, dict(start_values))))

    def initialize(self) -> None:
        self._call("initialize")
        self._outputs_in()

    def start_initialize(self) -> None:
        """Send ``initialize`` and ``get_outputs`` without waiting: the worker initialises
        its FMU (and, the first time, loads what its step needs) while the master goes on;
        :meth:`finish_initialize` reads the replies."""
        self.host.wait(self.host._posted, None)
        self.host._send(("call", self.index, "initialize", ()))
        self.host._send(("call", self.index, "get_outputs", ()))
        self._initialized = self.host._sent

    def finish_initialize(self) -> None:
        """Wait for the calls :meth:`start_initialize` sent (and those sent before them),
        raise the first error among them, read the outputs at the start time."""
        try:
            self.host.collect(self._initialized)
        except BaseException as exc:
            self._failed_remotely(exc)
            raise
        self._outputs_in()

    def expect_rollback(self, rollback: bool) -> None:
        super().expect_rollback(rollback)
        self._call("expect_rollback", rollback)

    def set_inputs(self) -> None:
        self._wait_for_last()  # a posted step still reads the input buffers
        self._inputs_out()
        self._call("set_inputs")

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        self._call("set_input_slopes", np.array(slopes, dtype=float))

    def do_step(self, t: float, h: float) -> None:
        self._call("do_step", t, h)

    def get_outputs(self) -> None:
        self._call("get_outputs")
        self._outputs_in()

    def output_input_jacobian(self) -> np.ndarray:
        return self._call("output_input_jacobian")

    def terminate(self) -> None:
        """Terminate the worker's FMU (safe to call more than once; nothing when its worker
        is gone). An error the worker still holds is logged, not raised: the run is ending
        (as :meth:`~cosim.master.fmu.FmuSubsystem.terminate` logs what it cannot free)."""
        if self.host._closed:
            return
        try:
            self.host._call(("call", self.index, "terminate", ()))
        except Exception:
            log.warning("%s: terminating in its worker", self.name, exc_info=True)

    # -- the ring ---------------------------------------------------------------------------
    def _inputs_out(self) -> None:
        for shared, mine in self._in_pairs:
            shared[:] = mine

    def _outputs_in(self) -> None:
        for shared, mine in self._out_pairs:
            mine[:] = shared

    def start_advance(self, t: float, h: float, restore: int | None = None) -> None:
        """Post a step from ``t`` over ``h`` [s] with the current inputs (after restoring
        the state ``restore``, when given); :meth:`finish_advance` reads its outputs."""
        host = self.host
        self._wait_for_last()  # its last step still reads the input buffers
        self._inputs_out()
        if restore is not None:
            host.post(_RESTORE, self.index, restore)
        self._last = host.post(_ADVANCE, self.index, 0.0, t, h)

    def finish_advance(self) -> None:
        """Wait for the step posted last and copy its outputs into the bound views."""
        self._wait_for_last()
        self._outputs_in()

    def _wait_for_last(self) -> None:
        """Wait for this FMU's step posted last (and the commands before it); a failure of
        those is raised, seen by the local twin first."""
        try:
            self.host.wait(self._last, self)
        except BaseException as exc:
            self._failed_remotely(exc)
            raise

    def abandon_advance(self) -> BaseException | None:
        """Wait for the step posted last without reading its outputs (a subsystem before
        it in the sweep failed); its error, if it failed (taken from the worker, not
        raised), else None."""
        errors = self.host.settle(self._last, self)
        for exc in errors:
            self._failed_remotely(exc)
        return errors[0] if errors else None

    def advance(self, t: float, h: float) -> None:
        self.start_advance(t, h)
        self.finish_advance()

    def save_state(self) -> int:
        index = self._next_state
        self._next_state += 1
        self.host.post(_SAVE, self.index, index)
        return index

    def restore_state(self, index: int) -> None:
        self.host.post(_RESTORE, self.index, index)

    def release_state(self, index: int) -> None:
        self.host.post(_RELEASE, self.index, index)


# ------------------------------------------------------------------------------ the worker
class _Worker:
    """The worker's side: the FMUs, their states and the command ring."""

    def __init__(self, pipe, control_name: str) -> None:
        self.pipe = pipe
        self.memory = _attached(control_name)
        self.control, self.ring = _control_arrays(self.memory.buf)
        self.fmus: list[Any] = []
        self.states: list[dict[int, int]] = []
        self.segments: list[shared_memory.SharedMemory] = []
        self.errors: list[tuple[int, bytes]] = []
        """(sequence number, :func:`_portable` error) of the failed commands not yet
        taken, in order."""

    def run(self) -> None:
        """Work off the ring as commands come, answer the pipe in between; poll without a
        pause while there was work in the last :data:`SPIN_S`, then nap between polls."""
        control, pipe = self.control, self.pipe
        parent = os.getppid()
        done = int(control[_DONE])
        idle_since = time.perf_counter()
        worked, spins = False, 0
        while True:
            if done < control[_POSTED]:
                self.execute(done + 1, self.ring[done % _RING])
                done += 1
                control[_DONE] = done
                worked = True
                continue
            spins += 1
            if spins & 0xFF:
                if not spins & 0xF:
                    os.sched_yield()
                continue
            if worked:
                idle_since, worked = time.perf_counter(), False
            if pipe.poll():
                if not self.answer(pipe.recv()):
                    return
                idle_since = time.perf_counter()
            elif time.perf_counter() - idle_since > SPIN_S:
                if os.getppid() != parent:  # the master is gone
                    return
                if pipe.poll(_NAP_S) and not self.answer(pipe.recv()):
                    return
                if done < control[_POSTED] or pipe.poll():
                    idle_since = time.perf_counter()

    def execute(self, sequence: int, command: np.ndarray) -> None:
        # the ring's row as Python floats at once: no NumPy scalar on the way
        op, index, argument, t, h = command.tolist()
        index = int(index)
        fmu = self.fmus[index]
        try:
            if op == _ADVANCE:
                fmu.advance(t, h)
            elif op == _RESTORE:
                fmu.restore_state(self.states[index][int(argument)])
            elif op == _SAVE:
                self.states[index][int(argument)] = fmu.save_state()
            elif op == _RELEASE:
                fmu.release_state(self.states[index].pop(int(argument)))
        except BaseException as exc:
            self.errors.append((sequence, _portable(exc)))
            if not self.control[_FAILED]:
                self.control[_FAILED] = sequence

    def answer(self, message: tuple) -> bool:
        """Carry out one pipe call and reply; False for ``stop``."""
        kind = message[0]
        if kind == "stop":
            for fmu in self.fmus:
                with contextlib.suppress(Exception):
                    fmu.terminate()
            return False
        try:
            if kind == "errors":  # those of the commands up to a sequence number
                up_to = message[1]
                taken = [e for q, e in self.errors if q <= up_to]
                self.errors = [(q, e) for q, e in self.errors if q > up_to]
                self.control[_FAILED] = self.errors[0][0] if self.errors else 0.0
                self.pipe.send((True, taken))
                return True
            if kind == "add":
                _, cls, args, kwargs = message
                self.fmus.append(cls(*args, **kwargs))
                self.states.append({})
                result = None
            else:
                _, index, method, args = message
                result = (self.setup(index, *args) if method == "setup"
                          else getattr(self.fmus[index], method)(*args))
            self.pipe.send((True, result))
        except BaseException as exc:
            self.pipe.send((False, _portable(exc)))
        return True

    def setup(self, index: int, segment: str, sizes: list[int], names: tuple,
              start_time: float, stop_time: float | None, start_values: dict) -> None:
        memory = _attached(segment)
        self.segments.append(memory)
        arrays = _typed_arrays(memory.buf, sizes)
        n = len(TYPES)
        inputs = IOBinding(names[0], dict(zip(TYPES, arrays[:n], strict=True)))
        outputs = IOBinding(names[1], dict(zip(TYPES, arrays[n:], strict=True)))
        fmu = self.fmus[index]
        fmu.bind(inputs, outputs)
        fmu.setup(start_time, stop_time, start_values)


def _serve(pipe, control_name: str, log_queue, level: int) -> None:
    """The worker process's main function. Ctrl-C, which a terminal sends to the whole
    process group, is the master's to handle (it stops the run between steps and then this
    process): ignored here, where it would fail the step under way."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # forked: not the master's handler
    for logger in logging.Logger.manager.loggerDict.values():  # forked: the master's
        if isinstance(logger, logging.Logger):  # handlers would write here too
            logger.handlers.clear()
    root = logging.getLogger()
    root.handlers[:] = [logging.handlers.QueueHandler(log_queue)]
    root.setLevel(level)
    worker = _Worker(pipe, control_name)
    try:
        with young_collections_only():  # as the master's run
            worker.run()
    finally:
        with contextlib.suppress(Exception):
            log_queue.close()
            log_queue.join_thread()
        os._exit(0)

