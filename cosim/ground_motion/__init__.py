"""Ground-motion input: PEER AT2 records, processing, the synthetic default record.

Modules
-------
at2
    Checked reader of PEER NGA ``.AT2`` files (both header styles), values to m/s².
components
    Orientation of PEER components (azimuth labels, UP/DWN) in the global frame G.
motion
    :class:`GroundMotion`: east/north/up acceleration on a grid, start time, evaluation.
processing
    Baseline correction, zero-phase Butterworth band-pass, resampling.
axes
    Projection onto the longitudinal/transverse/vertical axes of a line at azimuth ψ.
synthetic
    The seeded Clough–Penzien synthetic motion used as the embedded default record.
intensity
    PGA, PGV, Arias intensity and duration, Fourier spectrum and peak, mean period.
figure
    The layout of the paper's figure 3.
builder
    :func:`load_ground_motion`: scenario settings to the motion of a run.
"""

from cosim.ground_motion.at2 import AccelerationRecord, read_at2
from cosim.ground_motion.builder import load_ground_motion
from cosim.ground_motion.motion import GroundMotion
from cosim.ground_motion.synthetic import SyntheticParameters, default_motion, synthetic_motion

__all__ = [
    "AccelerationRecord",
    "GroundMotion",
    "SyntheticParameters",
    "default_motion",
    "load_ground_motion",
    "read_at2",
    "synthetic_motion",
]
