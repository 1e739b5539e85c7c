"""cosim: co-simulation of trains running over seismically excited railway bridges.

The package holds the generic FMI master algorithm, the seismic train–bridge scenarios,
the monolithic reference solver, result handling and the command-line interface.
The structural and vehicle physics live in the sibling packages ``bridge_fmu`` and
``vehicle_fmu``.
"""

__version__ = "0.2.0"
"""The package version (the one source: ``pyproject.toml`` reads it). 0.2.0: contact
interface 1.1, whose rail velocity along the track and yaw change the vehicles' creepages
and so every coupled result; run files record it (``version_cosim``) and batch case ids
hash it."""
