"""One analysis case of a scenario, one run file: the entry point of ``cosim run`` and of
the batch sweeps (``cosim.study.run:run_scenario_file``)."""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim import input_record
from cosim.collection import young_collections_only
from cosim.errors import ConfigurationError
from cosim.ground_motion import GroundMotion
from cosim.results import RunMetadata, RunWriter
from cosim.scenario.config import SOLVERS, Scenario, TrainSection, load_scenario, to_dict
from cosim.scenario.toml_writer import dumps_tables
from cosim.study.contact_loss import ContactLossMonitor
from cosim.study.ground import run_ground_motion
from cosim.study.input_files import run_input_files
from cosim.study.setup import RunPlan, plan_run
from cosim.study.signals import RunSink

if TYPE_CHECKING:
    from cosim.study.fmus import VehicleFmu

log = logging.getLogger(__name__)


def stored_scenario_toml(scenario: Scenario, case: str) -> str:
    """The scenario as a run of ``case`` stores it (``scenario_toml``, read back by
    :meth:`cosim.results.RunFile.scenario`)."""
    return dumps_tables(to_dict(scenario),
                        header=f"Scenario {scenario.scenario.name}, case {case}")


def _metadata(plan: RunPlan, motion: GroundMotion | None, solver: str,
              input_files: Mapping[str, Path]) -> RunMetadata:
    sc = plan.scenario
    return RunMetadata(
        scenario_toml=stored_scenario_toml(sc, plan.case),
        record_label="none" if motion is None else motion.display_label,
        solver=solver, step_s=plan.step_s,
        record_synthetic=bool(motion is not None and motion.synthetic),
        case=plan.case,
        earthquake_start_s=plan.earthquake_start_s if motion is not None else None,
        name=sc.scenario.name,
        extra={"window_start_s": 0.0,
               "window_end_s": plan.window_end_s,
               "run_start_s": -plan.entry_time_s,
               "n_vehicles": plan.n_vehicles,
               "speed_mps": plan.speed_mps,
               "track": plan.track_index,
               input_record.ATTRIBUTE: input_record.input_record(input_files)},
    )


def run_plan(plan: RunPlan, out_file: str | Path, solver: str = "cosim",
             progress: bool = False, base_dir: str | Path | None = None,
             vehicle_fmu: VehicleFmu | None = None) -> Path:
    """Run ``plan`` with ``solver`` (``cosim`` or ``monolithic``) into ``out_file``.

    ``vehicle_fmu`` is the located and checked FMU of ``train.vehicle_fmu``
    (:func:`cosim.study.fmus.third_party_vehicle`), found here when not given.

    The file is written as the run goes (``docs/results.md``); a failure closes it with
    ``status = failed`` and re-raises. Under rigid contact the run is watched for loss of
    contact (:mod:`cosim.study.contact_loss`, policy ``solver.on_contact_loss``); a step a
    vehicle (or the bridge FMU) rejects is retried with smaller steps and recorded
    (:mod:`cosim.study.retries`, ``solver.retry_min_step_s``).

    Raises
    ------
    ConfigurationError
        Unknown solver.
    cosim.errors.CosimError
        The run failed: :class:`~cosim.master.fmu.FmiCallError` and other
        :class:`~cosim.errors.SubsystemError` s (an FMU or physics step failing, non-finite
        outputs, a rejected step not retried:
        :class:`~cosim.master.retry.DiscardNotRetriedError`),
        :class:`~cosim.errors.ConvergenceError` (policy ``raise``),
        :class:`~cosim.study.contact_loss.ContactLossError` (policy ``stop``).
    """
    if solver not in SOLVERS:
        raise ConfigurationError([f"solver {solver!r} is not one of {', '.join(SOLVERS)}"],
                                 plan.scenario.scenario.name)
    if plan.scenario.train.vehicle_fmu is None:
        vehicle_fmu = None
    else:
        if solver != "cosim" and plan.n_vehicles:
            raise ConfigurationError(
                ["train.vehicle_fmu: the monolithic solver runs the project's vehicle model; "
                 "a vehicle FMU runs with solver.kind = 'cosim'"], plan.scenario.scenario.name)
        if vehicle_fmu is None:  # checked in the case without vehicles too
            vehicle_fmu = named_vehicle_fmu(plan.scenario.train, base_dir)
    with contextlib.ExitStack() as workers:
        workers.enter_context(young_collections_only())
        places = None
        if solver == "cosim":  # vehicle FMUs' worker processes start first (solver.cores)
            from cosim.study.cosim_backend import run_cosim, vehicle_places

            places = vehicle_places(plan.scenario.solver.cores, plan.n_vehicles, workers)
        motion = run_ground_motion(plan, base_dir)
        out_file = Path(out_file)
        started = time.perf_counter()
        metadata = _metadata(plan, motion, solver,
                             run_input_files(plan, base_dir, vehicle_fmu))
        writer = RunWriter(out_file, metadata,
                           flush_interval_s=plan.scenario.output.flush_s)
        watched = plan.scenario.train.contact == "rigid" and plan.n_vehicles > 0
        with writer:
            sink = RunSink(writer, plan.n_vehicles, coupling=solver == "cosim",
                           contact_events=watched)
            monitor = (ContactLossMonitor(plan.scenario.solver.on_contact_loss,
                                          plan.n_vehicles, plan.entry_time_s,
                                          sink.record_contact_loss)
                       if watched else None)
            if solver == "cosim":
                run_cosim(plan, motion, sink, progress=progress, contact_loss=monitor,
                          vehicle_fmu=vehicle_fmu if plan.n_vehicles else None,
                          places=places)
            else:
                from cosim.study.monolithic_backend import run_monolithic

                run_monolithic(plan, motion, sink, progress=progress, contact_loss=monitor)
    log.info("%s (%s, %s): %d steps in %.1f s -> %s", plan.scenario.scenario.name, plan.case,
             solver, plan.n_steps, time.perf_counter() - started, out_file)
    return out_file


def run_scenario(scenario: Scenario, out_file: str | Path, case: str | None = None,
                 solver: str | None = None, progress: bool = False,
                 base_dir: str | Path | None = None) -> Path:
    """Run one case of ``scenario`` into the run file ``out_file``.

    Parameters
    ----------
    scenario
        The scenario.
    out_file
        HDF5 run file to write.
    case
        ``train-only``, ``ec8-mass`` or ``coupled``; default the scenario's ``scenario.case``.
    solver
        ``cosim`` or ``monolithic``; default the scenario's ``solver.kind``.
    progress
        Progress bar on standard error.
    base_dir
        Folder relative record files are resolved against.

    Returns
    -------
    Path
        ``out_file``.
    """
    solver = solver or scenario.solver.kind
    plan = plan_run(anchored_vehicle_file(scenario, base_dir), case)
    scenario = plan.scenario
    located = named_vehicle_fmu(scenario.train, base_dir)
    if located is not None and plan.n_vehicles and solver == "cosim":
        from cosim.study.fmus import wheelset_span

        # the train placed with the FMU's own wheels, when it runs (not in ec8-mass)
        span = wheelset_span(located)
        if span is not None:
            plan = plan_run(scenario, plan.case, span)
    return run_plan(plan, out_file, solver, progress, base_dir, located)


def named_vehicle_fmu(train: TrainSection, base_dir: str | Path | None) -> VehicleFmu | None:
    """The vehicle FMU ``train.vehicle_fmu`` names, located and checked against the contact
    interface (:func:`cosim.study.fmus.third_party_vehicle`), or ``None`` when it names
    none (the project's vehicle FMU runs).

    Raises
    ------
    ConfigurationError
        As :func:`~cosim.study.fmus.third_party_vehicle`: no such file, a malformed mapping,
        an FMU that departs from the interface.
    """
    if train.vehicle_fmu is None:
        return None
    from cosim.study.fmus import third_party_vehicle  # FMPy: only for a run that uses it

    return third_party_vehicle(train, base_dir)


def anchored_vehicle_file(scenario: Scenario, base_dir: str | Path | None) -> Scenario:
    """``scenario`` with a relative vehicle parameter file (``train.vehicle`` ending in
    ``.toml``) found as given or else in ``base_dir`` (the scenario file's folder), as
    record files and vehicle FMUs are, made absolute; a parameter set's name is left.

    Raises
    ------
    ConfigurationError
        The file is in neither place (both named).
    """
    name = scenario.train.vehicle
    if not name.endswith(".toml"):
        return scenario
    from cosim.study.fmus import found_candidate, vehicle_fmu_candidates

    found = found_candidate(name, base_dir)
    if found is None:
        raise ConfigurationError(
            [f"train.vehicle: vehicle parameter file {name} not found (looked for "
             + " and ".join(str(p) for p in vehicle_fmu_candidates(name, base_dir)) + ")"],
            scenario.scenario.name)
    path = str(found.resolve())
    return scenario if path == name else scenario.with_overrides({"train.vehicle": path})


def run_scenario_file(path_or_scenario: str | Path | Scenario, out_file: str | Path,
                      overrides: Mapping[str, Any] | None = None) -> None:
    """Run a scenario file (or scenario) with optional dotted-key overrides into
    ``out_file``: the case runner of ``cosim batch`` (it returns ``None``, so the sweep reads
    the metrics from the run file)."""
    if isinstance(path_or_scenario, Scenario):
        scenario, base_dir = path_or_scenario, None
    else:
        scenario = load_scenario(path_or_scenario)
        base_dir = Path(path_or_scenario).resolve().parent
    if overrides:
        scenario = scenario.with_overrides(dict(overrides))
    run_scenario(scenario, out_file, base_dir=base_dir)
