"""One call from scenario settings to the ground motion a run uses.

The scenario layer passes the ``[earthquake]`` settings; this module finds the files, reads
and checks them all, applies the optional processing in a fixed order (baseline correction,
band-pass, resampling, scaling) and sets the start time.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from cosim.errors import RecordError
from cosim.ground_motion.motion import GroundMotion
from cosim.ground_motion.processing import BaselineTarget
from cosim.ground_motion.synthetic import DEFAULT_SEED, SyntheticParameters, synthetic_motion
from cosim.paths import ground_motion_dir


def resolve_record_path(name: str | Path, base_dir: str | Path | None = None) -> Path:
    """Locate a record file: as given, then relative to ``base_dir`` (e.g. the scenario's
    folder), then in the shared ground-motion folder (``cosim.paths.ground_motion_dir``).

    Raises
    ------
    RecordError
        When none of the places holds the file; the message lists the places tried.
    """
    path = Path(name).expanduser()
    candidates = [path]
    if not path.is_absolute():
        if base_dir is not None:
            candidates.append(Path(base_dir) / path)
        shared = ground_motion_dir()
        if shared is not None:
            candidates.append(shared / path.name)
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    tried = ", ".join(str(c) for c in candidates)
    raise RecordError(str(name), f"record file not found (tried {tried})")


def load_ground_motion(
    record: Literal["synthetic", "files"] = "synthetic",
    files: Sequence[str | Path] = (),
    *,
    seed: int = DEFAULT_SEED,
    scale: float = 1.0,
    component_scale: Sequence[float] = (1.0, 1.0, 1.0),
    start_time_s: float = 0.0,
    base_dir: str | Path | None = None,
    baseline_order: int | None = None,
    baseline_target: BaselineTarget = "acceleration",
    band_hz: tuple[float | None, float | None] | None = None,
    step_s: float | None = None,
    resampling: Literal["linear", "polyphase"] = "linear",
) -> GroundMotion:
    """Build the ground motion of a run.

    Parameters
    ----------
    record
        ``"synthetic"`` for the seeded synthetic motion (the embedded default record with the
        default seed), ``"files"`` for three AT2 files.
    files
        The three component files (PEER names, e.g. ``RSN96_MANAGUA_B-ESO090.AT2``), found by
        :func:`resolve_record_path`.
    seed
        Seed of the synthetic motion.
    scale
        Factor applied to all three components.
    component_scale
        Factors on the east, north and up components, applied with ``scale``: −1 turns a
        component's sign (another reading of a record's vertical polarity), 0 leaves it out.
    start_time_s
        Earthquake start on the analysis clock [s] (zero acceleration before it).
    base_dir
        Folder relative file names are resolved against (the scenario file's folder).
    baseline_order, baseline_target
        Optional polynomial baseline correction (None: none).
    band_hz
        Optional (low, high) corners [Hz] of the zero-phase Butterworth band-pass.
    step_s, resampling
        Optional resampling to the grid k·step_s [s] and its method.

    Returns
    -------
    GroundMotion
        With ``synthetic`` set for a generated motion and the processing logged.

    Raises
    ------
    RecordError
        A file missing or failing the AT2 checks; nothing is built.
    """
    if record == "synthetic":
        motion = synthetic_motion(SyntheticParameters(seed=seed))
    elif record == "files":
        if len(files) != 3:
            raise RecordError(
                ", ".join(map(str, files)) or "<none>",
                f"three component files are needed, got {len(files)}",
            )
        motion = GroundMotion.from_files([resolve_record_path(f, base_dir) for f in files])
    else:
        raise ValueError(f"record must be 'synthetic' or 'files', not {record!r}")
    if baseline_order is not None:
        motion = motion.baseline_corrected(baseline_order, baseline_target)
    if band_hz is not None:
        motion = motion.bandpassed(*band_hz)
    if step_s is not None:
        motion = motion.resampled(step_s, resampling)
    if scale != 1.0:
        motion = motion.scaled(scale)
    if tuple(float(f) for f in component_scale) != (1.0, 1.0, 1.0):
        motion = motion.scaled_components(component_scale)
    return motion.starting_at(start_time_s)
