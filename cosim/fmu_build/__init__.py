"""Building the project's FMUs: the pythonfmu bridge and vehicle FMUs and the C vehicle FMU.

:func:`build_all` writes ``bridge.fmu``, ``vehicle.fmu`` and ``vehicle_c.fmu`` into a folder
(``fmus/build`` by default) and skips an FMU whose sources have not changed since it was
built (a stamp of the source hashes is kept beside it).
"""

from cosim.fmu_build.build_all import BuildReport, build_all

__all__ = ["BuildReport", "build_all"]
