"""Fig. 3's drawing (``cosim.results.figures.ground.plot_components``) on a sinusoid whose
peak and frequency are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.ground_motion.units import STANDARD_GRAVITY_MPS2
from cosim.results.figures import ground, style


def test_a_sinusoid_is_drawn_with_its_peak_and_its_frequency(tmp_path, monkeypatch):
    """2 m/s² at 3 Hz over 20 s sampled at 100 Hz: the history is drawn from the start time
    given, the panel names the peak in m/s² and g, the marked spectral peak is 3.00 Hz
    (a bin of the 0.05 Hz grid, the resolution given with it), and the figure says what
    the record is."""
    saved = {}
    monkeypatch.setattr(style, "save", lambda fig, path: saved.setdefault("fig", fig) and path)
    dt, f0 = 0.01, 3.0
    t = np.arange(2000) * dt
    acc = 2.0 * np.sin(2 * np.pi * f0 * t)
    component = ground.PlottedComponent("U-D", acc, dt, start_s=1.5)
    ground.plot_components([component], tmp_path / "fig3.png", "Title", "Record: test")
    fig = saved["fig"]
    history, spectrum = fig.axes[0], fig.axes[1]
    x, y = history.lines[0].get_data()
    assert x[0] == 1.5 and x[-1] == pytest.approx(1.5 + 1999 * dt)
    np.testing.assert_array_equal(y, acc)
    peak = np.max(np.abs(acc))
    title = history.get_title(loc="left")
    assert f"peak {peak:.2f} m/s² ({peak / STANDARD_GRAVITY_MPS2:.3f} g)" in title
    labels = spectrum.get_legend_handles_labels()[1]
    assert "peak 3.00 Hz (smoothed, Δf = 0.05 Hz)" in labels
    assert fig.get_suptitle() == "Title\nRecord: test"


def test_the_marked_peak_lies_in_the_plotted_band(tmp_path, monkeypatch):
    """A 20 Hz sine of 3 m/s² over a 2 Hz one of 1 m/s²: the spectrum is drawn to 15 Hz,
    so the marked peak is the largest within it, at 2 Hz, not the 20 Hz one off the axes.
    (The 0.2 Hz running mean spreads each line over four 0.05 Hz bins, 1.95–2.10 Hz; which
    one is the maximum is round-off.)"""
    saved = {}
    monkeypatch.setattr(style, "save", lambda fig, path: saved.setdefault("fig", fig) and path)
    dt = 0.005
    t = np.arange(4000) * dt
    acc = 3.0 * np.sin(2 * np.pi * 20.0 * t) + np.sin(2 * np.pi * 2.0 * t)
    ground.plot_components([ground.PlottedComponent("E-W", acc, dt)], tmp_path / "f.png",
                           "Title", "Record: test", f_max_hz=15.0)
    spectrum = saved["fig"].axes[1]
    marker = next(line for line in spectrum.lines if line.get_label().startswith("peak"))
    assert marker.get_xdata()[0] == pytest.approx(2.0, abs=0.1 + 1e-9)
