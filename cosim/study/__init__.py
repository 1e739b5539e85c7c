"""The seismic train–bridge study: scenario files to run files.

Modules
-------
setup
    :class:`RunPlan`: a scenario and an analysis case turned into geometry, start positions,
    the time grid and the analysis window.
bridge_data
    The bridge parameters of a scenario (the calibrated paper bridge with the scenario's
    geometry) and their parameter file for the bridge FMU.
ground
    The ground motion of a run and the in-process ground-motion source of the co-simulation.
signals
    The run file's signal declarations and one sample's values, shared by both solvers.
cosim_backend
    The co-simulation: bridge FMU, one vehicle FMU per vehicle and the ground source.
monolithic_backend
    The same run with the monolithic solver (``cosim.monolithic``).
contact_loss
    Loss of wheel–rail contact under rigid contact, watched after every step of either
    solver, and the policy ``solver.on_contact_loss`` (``warn``, ``stop``).
run
    :func:`run_scenario` and :func:`run_scenario_file`: one case, one run file.
study
    :func:`run_study`: the paper's three cases and the earthquake-timing study, figures and
    report.
"""
