"""cosim: co-simulation of trains running over seismically excited railway bridges.

The package holds the generic FMI master algorithm, the seismic train–bridge scenarios,
the monolithic reference solver, result handling and the command-line interface.
The structural and vehicle physics live in the sibling packages ``bridge_fmu`` and
``vehicle_fmu``.
"""

__version__ = "0.1.0"
