"""The cheap scenario of the study-level fault tests, and a comparison of run files.

One Pioneer vehicle starts 1 m before the paper bridge at 120 km/h (τ = 0 at run time
t_in = 0.03 s) under the embedded synthetic record scaled by 6 (peak ground acceleration
about 1.6 g horizontal, 1.1 g vertical), step 10 ms, the run cut 1.2 s after the vehicle
enters: 124 samples, under 2 s a run. Under the rigid-contact assumption the wheel loads of
the right wheels of the two rear wheelsets drop below zero about 1.1 s after the vehicle
enters (measured by the tests, not assumed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.paths import REPO_ROOT
from cosim.results import RunFile
from cosim.scenario.config import Scenario, load_scenario

QUICK = REPO_ROOT / "examples" / "quick.toml"

OVERRIDES = {"train.vehicles": 1, "track.approach_m": 1.0, "earthquake.scale": 6.0,
             "solver.step_s": 0.01, "solver.duration_s": 1.2}
"""The scenario as ``--set`` values over ``examples/quick.toml``."""

STEP_S = OVERRIDES["solver.step_s"]
ENTRY_TIME_S = OVERRIDES["track.approach_m"] / (120 / 3.6)
"""Run-clock time t_in of the first wheel entering the bridge [s] (τ = t − t_in)."""


def scenario(**overrides: object) -> Scenario:
    """The scenario, with further dotted-key ``overrides`` (``solver__on_contact_loss``
    stands for ``solver.on_contact_loss``)."""
    extra = {key.replace("__", "."): value for key, value in overrides.items()}
    return load_scenario(QUICK).with_overrides({**OVERRIDES, **extra})


def cli_arguments(out: Path, **overrides: object) -> list[str]:
    """``cosim run`` arguments running :func:`scenario` into ``out``."""
    args = ["run", str(QUICK), "-o", str(out), "--no-progress"]
    extra = {key.replace("__", "."): value for key, value in overrides.items()}
    for key, value in {**OVERRIDES, **extra}.items():
        text = f'"{value}"' if isinstance(value, str) else str(value).lower()
        args += ["--set", f"{key}={text}"]
    return args


def assert_prefix_of(partial: Path, complete: Path, of_peak: float = 0.0,
                     groups: tuple[str, ...] | None = None) -> int:
    """Assert that every sample of the run file ``partial`` equals the same sample of the
    run file ``complete`` in every time series (of ``groups``, default all): bit for bit,
    or with ``of_peak`` > 0 to ``of_peak`` times the signal's peak |value| (booleans and
    integers exactly); returns the sample count."""
    with RunFile(partial) as a, RunFile(complete) as b:
        n = a.samples
        assert 0 < n <= b.samples
        np.testing.assert_array_equal(a.time, b.time[:n])
        assert a.signal_keys() == b.signal_keys()
        keys = [k for k in a.signal_keys() if groups is None or k.split("/")[0] in groups]
        assert keys
        for key in keys:
            x, y = a.signal(key), b.signal(key)[:n]
            if of_peak and x.dtype.kind == "f":
                np.testing.assert_allclose(x, y, rtol=0, atol=of_peak * np.nanmax(np.abs(y)),
                                           err_msg=key)
            else:
                np.testing.assert_array_equal(x, y, err_msg=key)
    return n


def assert_first_samples_equal(a: Path, b: Path, n: int) -> None:
    """Assert that the first ``n`` samples of the run files ``a`` and ``b`` are equal, bit
    for bit, in time and in every time series."""
    with RunFile(a) as x, RunFile(b) as y:
        assert min(x.samples, y.samples) >= n > 0
        np.testing.assert_array_equal(x.time[:n], y.time[:n])
        assert x.signal_keys() == y.signal_keys()
        for key in x.signal_keys():
            np.testing.assert_array_equal(x.signal(key)[:n], y.signal(key)[:n], err_msg=key)
