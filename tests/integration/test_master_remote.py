"""FMUs in a worker process (``cosim.master.remote``): the same results as in the master's
process, bit for bit, under every scheme; their failures raised in the master with their
type and message; a rejected step retried; a worker that dies reported, not waited for;
a forked worker (Linux, no other thread in the master) and a spawned one alike.

The stiff split of ``test_master_stiff_split.py`` (two mass–spring C FMUs, penalty 1e4 N/m,
H = 0.1 s) is run with one or both FMUs in a worker and compared with the run of the same
system in the master's process: every recorded value and every iteration count must be
equal (the same calls with the same values in the same order give the same bits; any
reordering of a sweep or a value lost on the way would show).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

import cosim.master.remote as remote_module
from cosim.errors import SubsystemError
from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmiCallError, FmuSubsystem, StepDiscardedError
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder, Observer
from cosim.master.remote import FmuHost, RemoteFmu
from cosim.master.retry import DiscardRetry
from cosim.master.schemes import make_scheme
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.systems import STIFF_CONNECTIONS, stiff_split_fmus

K_P = 1e4
H = 0.1
STOP = 3.0
MEASURES = [ConvergenceMeasure("absolute", 1e-12, "mass.f_in", K_P),
            ConvergenceMeasure("absolute", 1e-10, "penalty.u", 1.0)]


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def system_with(fmu, host: FmuHost | None, remote: tuple[str, ...],
                extra: dict | None = None) -> CoupledSystem:
    """The stiff split with the FMUs named in ``remote`` in ``host``'s worker."""
    reference = stiff_split_fmus(fmu, K_P)
    subsystems = [host.add(FmuSubsystem, fmu, name) if name in remote
                  else FmuSubsystem(fmu, name) for name in ("mass", "penalty")]
    start = {k: dict(v) for k, v in reference.start_values.items()}
    for name, values in (extra or {}).items():
        start[name].update(values)
    return CoupledSystem(subsystems, STIFF_CONNECTIONS, start)


def scheme_for(kind: str):
    if kind == "explicit gauss-seidel":
        return make_scheme("gauss-seidel")
    return make_scheme(kind, implicit=True, acceleration=make_acceleration("iqn-ils"),
                       measures=MEASURES, max_iterations=100)


def run(system: CoupledSystem, kind: str, **options):
    memory, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    Execution(system, scheme_for(kind), [memory, diagnostics], **options).run(STOP, H)
    values = np.column_stack([memory.values(n) for n in
                              ("mass.x", "mass.v", "penalty.x", "penalty.f_out")])
    return values, [d.iterations for d in diagnostics.steps]


@pytest.mark.parametrize("kind", ["gauss-seidel", "jacobi", "explicit gauss-seidel"])
@pytest.mark.parametrize("remote", [("penalty",), ("mass", "penalty")])
def test_results_are_those_of_the_fmus_in_the_master_process(fmu, kind, remote):
    local_values, local_iterations = run(system_with(fmu, None, ()), kind)
    with FmuHost() as host:
        values, iterations = run(system_with(fmu, host, remote), kind)
    assert values.tobytes() == local_values.tobytes()
    assert iterations == local_iterations
    if kind != "explicit gauss-seidel":
        assert np.mean(iterations) > 1  # the re-iterations restore the remote states


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_a_forked_and_a_spawned_worker_give_the_same_results(fmu, method):
    """Either way of starting the worker gives the master process's results bit for bit
    (the test run's own timeout thread makes :func:`remote.start_method` spawn it here)."""
    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {method} on this platform")
    local_values, local_iterations = run(system_with(fmu, None, ()), "gauss-seidel")
    with FmuHost(method=method) as host:
        assert host.method == method
        values, iterations = run(system_with(fmu, host, ("mass", "penalty")),
                                 "gauss-seidel")
    assert values.tobytes() == local_values.tobytes()
    assert iterations == local_iterations


def test_the_worker_is_forked_on_linux_unless_other_threads_run():
    """Forked on Linux while the master runs no other thread than those forwarding its
    workers' log records; spawned beside one (a lock it held at the fork would stay held
    in the worker) and off Linux."""
    if not sys.platform.startswith("linux"):
        assert remote_module.start_method() == "spawn"
        return
    # a process of one thread (this one runs the timeout's too), with two workers: the
    # first one's log forwarding thread does not keep the second from being forked
    alone = subprocess.run(
        [sys.executable, "-c", "from cosim.master.remote import FmuHost\n"
         "with FmuHost('a') as a, FmuHost('b') as b: print(a.method, b.method)"],
        capture_output=True, text=True, check=True, timeout=60)
    assert alone.stdout.split() == ["fork", "fork"]
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert remote_module.start_method() == "spawn"
    finally:
        release.set()
        other.join()


def test_a_forked_worker_does_not_write_through_the_masters_handlers(fmu, tmp_path):
    """A handler of the master's on a named logger (a file, whose descriptor a forked
    worker inherits) gets the worker's log record once, forwarded by the master, not a
    second time from the worker itself."""
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform")
    failing = {"penalty": {"fail_time": 0.25, "fail_until": 10.0, "fail_status": 3}}
    logger = logging.getLogger("cosim.master.fmu")
    handler = logging.FileHandler(tmp_path / "log.txt")
    logger.addHandler(handler)
    try:
        with FmuHost(method="fork") as host, pytest.raises(FmiCallError):
            run(system_with(fmu, host, ("penalty",), failing), "gauss-seidel")
    finally:
        logger.removeHandler(handler)
        handler.close()
    lines = (tmp_path / "log.txt").read_text().splitlines()
    failed = [line for line in lines if line.startswith("penalty [")]
    assert len(failed) == 1, lines


def test_a_remote_fmu_shows_the_variables_and_capabilities_of_its_class(fmu):
    local = FmuSubsystem(fmu, "mass")
    with FmuHost() as host:
        remote = host.add(FmuSubsystem, fmu, "mass")
        assert isinstance(remote, RemoteFmu) and remote.asynchronous
        assert remote.name == "mass"
        assert remote.capabilities == local.capabilities
        assert sorted(remote.variables) == sorted(local.variables)


def test_an_error_in_the_worker_is_raised_in_the_master_with_its_type_and_message(
        fmu, caplog):
    """The FMU fails its step ending after 0.25 s (fmi2Error): the run stops with the same
    FmiCallError, naming the same instance, call and time, as in the master's process, and
    the FMU's log message reaches the master's log."""
    failing = {"penalty": {"fail_time": 0.25, "fail_until": 10.0, "fail_status": 3}}
    with pytest.raises(FmiCallError) as local:
        run(system_with(fmu, None, (), failing), "gauss-seidel")
    caplog.clear()
    with caplog.at_level(logging.INFO), FmuHost() as host, \
            pytest.raises(FmiCallError) as remote:
        run(system_with(fmu, host, ("penalty",), failing), "gauss-seidel")
    assert type(remote.value) is type(local.value)
    assert str(remote.value) == str(local.value)
    assert (remote.value.instance, remote.value.call, remote.value.status) == (
        "penalty", "fmi2DoStep", 3)
    messages = [r.getMessage() for r in caplog.records if r.name == "cosim.master.fmu"]
    assert any(m.startswith("penalty [") for m in messages)


def test_a_rejected_step_in_the_worker_is_retried_as_in_the_master_process(fmu):
    """fmi2Discard for steps ending in (0.25, 0.3] s longer than 0.025 s: the retry halves
    the step as it does with the FMU in the master's process, to the same results."""
    window = {"penalty": {"fail_time": 0.25, "fail_until": 0.3, "max_step": 0.025,
                          "fail_status": 2}}
    local = run(system_with(fmu, None, (), window), "jacobi",
                discard=DiscardRetry(min_step_size=0.01))
    with FmuHost() as host:
        remote = run(system_with(fmu, host, ("penalty",), window), "jacobi",
                     discard=DiscardRetry(min_step_size=0.01))
    assert remote[0].tobytes() == local[0].tobytes()
    assert remote[1] == local[1]
    with FmuHost() as host, pytest.raises(StepDiscardedError):  # and without a retry
        run(system_with(fmu, host, ("penalty",), window), "jacobi")


class FailingSetup(FmuSubsystem):
    """Refuses its set-up (in the worker; the local twin is never set up)."""

    def setup(self, start_time, stop_time, start_values):
        raise SubsystemError(self.name, "fmi2Instantiate", start_time, "refused for the test")


def test_a_failed_set_up_in_the_worker_stops_the_run_before_its_first_step(fmu):
    with FmuHost() as host:
        subsystems = [FmuSubsystem(fmu, "mass"), host.add(FailingSetup, fmu, "penalty")]
        system = CoupledSystem(subsystems, STIFF_CONNECTIONS,
                               stiff_split_fmus(fmu, K_P).start_values)
        memory = MemoryRecorder()
        with pytest.raises(SubsystemError, match="penalty: fmi2Instantiate failed at t = 0 s: "
                                                 "refused for the test"):
            Execution(system, scheme_for("gauss-seidel"), [memory]).run(STOP, H)


def test_rejections_in_both_processes_are_retried_as_in_one(fmu):
    """Both FMUs reject the steps ending in (0.25, 0.3] s longer than 0.025 s, one of them
    in a worker, under Jacobi (the worker's step started before the master's own): the
    attempt fails with the error the sweep in order meets first, the other's error of that
    attempt is dropped (in one process its step would not have been taken), and the retries,
    values and iterations are those of the run in one process."""
    window = {"fail_time": 0.25, "fail_until": 0.3, "max_step": 0.025, "fail_status": 2}
    both = {"mass": dict(window), "penalty": dict(window)}

    def retried(host, remote):
        memory, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
        Execution(system_with(fmu, host, remote, both), scheme_for("jacobi"),
                  [memory, diagnostics], discard=DiscardRetry(min_step_size=0.01)).run(STOP, H)
        values = np.column_stack([memory.values(n) for n in ("mass.x", "penalty.x")])
        return values.tobytes(), list(diagnostics.iterations), diagnostics.retries

    local = retried(None, ())
    with FmuHost() as host:
        for remote in (("mass",), ("penalty",)):
            assert retried(host, remote) == local
    assert [name for *_, name in local[2]] == ["mass", "mass"]


class FailingInitialize(FmuSubsystem):
    """Refuses to leave initialisation."""

    def initialize(self):
        raise SubsystemError(self.name, "fmi2ExitInitializationMode", 0.0,
                             "refused for the test")


class RecordedInitialize(FmuSubsystem):
    """Notes its initialisation in ``INITIALIZED`` (in the master's process)."""

    def initialize(self):
        INITIALIZED.append(self.name)
        super().initialize()


INITIALIZED: list[str] = []


def test_a_failed_initialisation_in_the_worker_is_raised_after_the_masters_own(fmu):
    """The worker's FMUs initialise while the master's do (sent first, read last): a worker
    FMU that refuses is raised with its message once the master's own have initialised, and
    the host still serves a run after it."""
    INITIALIZED.clear()
    with FmuHost() as host:
        subsystems = [host.add(FailingInitialize, fmu, "penalty"),
                      RecordedInitialize(fmu, "mass")]
        system = CoupledSystem(subsystems, STIFF_CONNECTIONS,
                               stiff_split_fmus(fmu, K_P).start_values)
        with pytest.raises(SubsystemError, match="penalty: fmi2ExitInitializationMode failed "
                                                 "at t = 0 s: refused for the test"):
            Execution(system, scheme_for("gauss-seidel"), []).run(STOP, H)
        assert INITIALIZED == ["mass"]
        values, _ = run(system_with(fmu, host, ("penalty",)), "gauss-seidel")
    assert values.tobytes() == run(system_with(fmu, None, ()), "gauss-seidel")[0].tobytes()


def test_a_failed_initialisation_in_the_master_leaves_the_workers_replies_read(fmu):
    """The master's own FMU refuses while the worker's initialisation is under way: that
    error is raised, the worker's replies are read when its FMU terminates, and the host
    serves the next call."""
    with FmuHost() as host:
        subsystems = [FailingInitialize(fmu, "mass"), host.add(FmuSubsystem, fmu, "penalty")]
        system = CoupledSystem(subsystems, STIFF_CONNECTIONS,
                               stiff_split_fmus(fmu, K_P).start_values)
        with pytest.raises(SubsystemError, match="mass: fmi2ExitInitializationMode"):
            Execution(system, scheme_for("gauss-seidel"), []).run(STOP, H)
        assert host._replies == 0
        values, _ = run(system_with(fmu, host, ("penalty",)), "gauss-seidel")
    assert values.tobytes() == run(system_with(fmu, None, ()), "gauss-seidel")[0].tobytes()


class FileMissingSetup(FmuSubsystem):
    """Fails its set-up with an OSError (whose text keeps the file name only when the
    exception itself crosses the process boundary)."""

    def setup(self, start_time, stop_time, start_values):
        open("/nonexistent/parameters.toml")


def test_an_os_error_in_the_worker_keeps_its_type_and_text(fmu):
    with FmuHost() as host:
        subsystems = [FmuSubsystem(fmu, "mass"), host.add(FileMissingSetup, fmu, "penalty")]
        system = CoupledSystem(subsystems, STIFF_CONNECTIONS,
                               stiff_split_fmus(fmu, K_P).start_values)
        with pytest.raises(FileNotFoundError,
                           match=r"\[Errno 2\] .*: '/nonexistent/parameters.toml'"):
            Execution(system, scheme_for("gauss-seidel"), []).run(STOP, H)


def test_an_unreadable_reply_is_an_error_and_the_next_call_is_answered(fmu, monkeypatch):
    with FmuHost() as host:
        remote = host.add(FmuSubsystem, fmu, "penalty")
        system = CoupledSystem([FmuSubsystem(fmu, "mass"), remote], STIFF_CONNECTIONS,
                               stiff_split_fmus(fmu, K_P).start_values)
        for sub in system.subsystems:
            sub.setup(0.0, STOP, system.start_values[sub.name])
        real = host._pipe.recv_bytes
        garbled = iter([True])
        monkeypatch.setattr(host._pipe, "recv_bytes",
                            lambda: real()[:-3] if next(garbled, False) else real())
        with pytest.raises(RuntimeError, match="could not be read"):
            remote.initialize()
        remote.get_outputs()  # answered: the replies are counted as read
        for sub in system.subsystems:
            sub.terminate()


def test_a_remote_fmu_of_a_closed_host_refuses_its_calls(fmu):
    host = FmuHost()
    remote = host.add(FmuSubsystem, fmu, "penalty")
    host.close()
    for call in (lambda: remote.start_advance(0.0, H), remote.set_inputs, remote.save_state):
        with pytest.raises(SubsystemError, match="stopped"):
            call()
    remote.terminate()  # nothing to do, no error


class _KillWorker(Observer):
    def __init__(self, host: FmuHost, at_step: int) -> None:
        self.host, self.at_step = host, at_step

    def recorded(self, step, time, system, diagnostics) -> None:
        if step == self.at_step:
            os.kill(self.host._process.pid, signal.SIGKILL)


def test_a_worker_that_dies_is_reported_not_waited_for(fmu):
    with FmuHost() as host:
        system = system_with(fmu, host, ("penalty",))
        with pytest.raises(SubsystemError, match=r"worker process .* exited with code -9"):
            Execution(system, scheme_for("gauss-seidel"), [_KillWorker(host, 3)]).run(STOP, H)


def test_a_closed_host_refuses_new_fmus(fmu):
    host = FmuHost()
    host.close()
    host.close()  # safe twice
    with pytest.raises(SubsystemError, match="stopped"):
        host.add(FmuSubsystem, fmu, "mass")
