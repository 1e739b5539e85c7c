"""Build the pythonfmu test FMU of ``fmus/test_fmus/cosim_master_mass_slave.py``.

The FMU runs inside the loading Python process (pythonfmu's wrapper does not link libpython);
its slave module has a unique name so it cannot shadow another FMU's code.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from cosim.paths import DEFAULT_FMU_DIR, FMU_SOURCES

MASS_SLAVE = FMU_SOURCES / "test_fmus" / "cosim_master_mass_slave.py"


def build_python_mass_fmu(out_dir: Path | None = None) -> Path:
    """Build (or reuse) the pythonfmu mass FMU; return the ``.fmu`` path."""
    from pythonfmu import FmuBuilder

    digest = hashlib.sha1(MASS_SLAVE.read_bytes()).hexdigest()[:10]
    out_dir = Path(out_dir) if out_dir is not None else DEFAULT_FMU_DIR / "test_fmus"
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"python_mass_{digest}.fmu"
    if target.exists():
        return target
    with tempfile.TemporaryDirectory(prefix="cosim-pyfmu-", dir=out_dir) as tmp:
        built = FmuBuilder.build_FMU(MASS_SLAVE, dest=tmp, canGetAndSetFMUstate="true")
        os.replace(built, target)
    return target
