"""Metrics against hand-computed values on analytic signals."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.results import RunFile, RunMetadata, RunWriter, layout
from cosim.results.metrics import (
    METRICS_VERSION,
    bridge_metrics,
    contact_losses,
    coupling_metrics,
    derailment_factor,
    offload_factor,
    peak_abs,
    run_metrics,
    wheel_maxima,
)
from cosim.results.metrics_store import write_metrics
from cosim.results.spectra import amplitude_spectrum
from cosim.results.summary import _length, format_summary, run_summary, summary_rows

DT = 0.001


def test_peak_abs_finds_the_signed_extreme_and_its_time():
    """x = −2.5·sin(2π·1.25·t) peaks at |x| = 2.5 at t = 0.2 s (a grid point, dt = 1 ms)."""
    t = np.arange(2001) * DT
    x = -2.5 * np.sin(2 * np.pi * 1.25 * t)
    peak = peak_abs(t, x)
    assert peak.abs == pytest.approx(2.5, abs=1e-12)
    assert peak.value == pytest.approx(-2.5, abs=1e-12)
    assert peak.time_s == pytest.approx(0.2, abs=1e-12)
    # Masking out t < 0.5 s leaves the next extreme, +2.5 at t = 0.6 s.
    later = peak_abs(t, x, t >= 0.5)
    assert later.value == pytest.approx(2.5, abs=1e-12)
    assert later.time_s == pytest.approx(0.6, abs=1e-12)
    assert peak_abs(t, x, np.zeros(t.size, bool)) is None


def test_peak_abs_reports_the_column_of_a_multi_column_history():
    t = np.arange(5) * DT
    x = np.zeros((5, 3))
    x[3, 2] = -4.0
    x[1, 0] = 3.0
    peak = peak_abs(t, x)
    assert (peak.column, peak.index, peak.value) == (2, 3, -4.0)


def test_spectrum_of_a_sinusoid_peaks_at_its_frequency_with_amplitude_a_t_over_2():
    """A·sin(2πf0·t) over T = n·dt with f0·T whole: the DFT bin at f0 is exactly n·A/2, so
    dt·|X| = A·T/2 (discrete orthogonality; rounding only, rel 1e-9)."""
    n, dt, amplitude, f0 = 2000, 0.01, 3.0, 1.5
    t = np.arange(n) * dt
    x = amplitude * np.sin(2 * np.pi * f0 * t)
    f, a = amplitude_spectrum(x, dt, pad_factor=1).peak()
    assert f == pytest.approx(f0, abs=1e-12)
    assert a == pytest.approx(amplitude * n * dt / 2, rel=1e-9)
    # Zero padding keeps the peak within half the finer bin spacing 1/(4T); the sampled
    # sinc loses at most 1 − sinc(1/8) = 2.6 % of the amplitude there.
    f, a = amplitude_spectrum(x, dt).peak()
    assert f == pytest.approx(f0, abs=0.5 / (4 * n * dt))
    assert amplitude * n * dt / 2 * 0.97 < a <= amplitude * n * dt / 2 * (1 + 1e-9)
    # A Hann taper with its coherent gain divided out keeps A·T/2 to the window's
    # end-effect (symmetric window of n points: relative 1/n).
    f, a = amplitude_spectrum(x, dt, window="hann", pad_factor=1).peak()
    assert a == pytest.approx(amplitude * n * dt / 2, rel=2.0 / n)


def test_detrending_removes_the_offset_about_which_the_deck_vibrates():
    """An offset d (deflected shape) adds d·T at 0 Hz; removing the mean takes it away."""
    n, dt = 2000, 0.01
    t = np.arange(n) * dt
    x = -0.005 + 0.001 * np.sin(2 * np.pi * 1.5 * t)
    f_raw, a_raw = amplitude_spectrum(x, dt, detrend=None, pad_factor=1).peak(f_min_hz=0.0)
    assert f_raw == 0.0 and a_raw == pytest.approx(0.005 * n * dt, rel=1e-9)
    f, a = amplitude_spectrum(x, dt, pad_factor=1).peak(f_min_hz=0.0)
    assert f == pytest.approx(1.5) and a == pytest.approx(0.001 * n * dt / 2, rel=1e-9)


def test_wheel_factors_by_hand():
    """Q/P = |Q|/P, NaN for P ≤ 0; ΔP/P = (P_static − P)/P_static."""
    P = np.array([[70e3, 35e3, 0.0, -1e3, 70e3, 84e3, 7e3, 70e3]])
    Q = np.array([[7e3, -28e3, 1e3, 1e3, 0.0, 42e3, 7e3, -56e3]])
    P_static = np.full(8, 70e3)
    qp = derailment_factor(P, Q)
    np.testing.assert_allclose(qp[0, [0, 1, 4, 5, 6, 7]], [0.1, 0.8, 0.0, 0.5, 1.0, 0.8])
    assert np.isnan(qp[0, 2]) and np.isnan(qp[0, 3])
    np.testing.assert_allclose(
        offload_factor(P, P_static)[0], [0.0, 0.5, 1.0, 71 / 70, 0.0, -0.2, 0.9, 0.0]
    )


def test_wheel_maxima_count_only_samples_on_the_bridge():
    """A larger factor while the wheel is off the bridge is ignored: also while other wheels
    of the vehicle are on it (each wheel's own flag counts, not the vehicle's)."""
    t = np.arange(4) * 0.5
    factor = np.zeros((4, 8))
    factor[0, 2] = 5.0  # off the bridge
    factor[1, 2] = 4.0  # wheel 3 not yet on the bridge, the wheels ahead of it on it
    factor[2, 2] = 0.7
    factor[3, 5] = 0.9
    on = np.zeros((4, 8), bool)
    on[1:, :] = True
    on[1, 2:] = False
    result = wheel_maxima(t, factor, on, limit=0.8)
    assert (result["max"], result["wheel"], result["time_s"]) == (0.9, 6, 1.5)
    assert result["exceeded"] is True
    assert result["per_wheel"][2] == {"max": 0.7, "time_s": 1.0}
    never = wheel_maxima(t, factor, np.zeros((4, 8), bool), limit=0.8)
    assert never["max"] is None and never["exceeded"] is False


def test_contact_losses_are_grouped_into_events():
    """Negative P on samples 3–5 of wheel 2 and a false contact flag on sample 8 of wheel 7
    give two events with their times and the smallest P."""
    t = np.arange(10) * 0.1
    P = np.full((10, 8), 7e4)
    P[3:6, 1] = [-10.0, -50.0, -20.0]
    contact = np.ones((10, 8), bool)
    contact[8, 6] = False
    on = np.zeros((10, 8), bool)
    on[5:, :] = True
    loss, negative, events = contact_losses(t, P, contact, on, "vehicle_03")
    assert (loss, negative) == (4, 3)
    first, second = events
    assert (first["vehicle"], first["wheel"], first["samples"]) == ("vehicle_03", 2, 3)
    assert first["start_s"] == pytest.approx(0.3) and first["end_s"] == pytest.approx(0.5)
    assert first["min_P_N"] == -50.0 and first["on_bridge"] is True
    assert (second["wheel"], second["start_s"], second["samples"]) == (7, 0.8, 1)


def _vehicle_run(path, time, values, p_static):
    meta = RunMetadata(
        scenario_toml="",
        record_label="none",
        solver="monolithic",
        step_s=DT,
        case="coupled",
        earthquake_start_s=0.0,
    )
    with RunWriter(path, meta) as writer:
        writer.define_all(layout.bridge_signals() + layout.vehicle_signals(1))
        writer.define_constant("vehicle_01/P_static", p_static, "N", "static wheel loads")
        writer.append_block(time, values)
    return path


def test_run_metrics_of_a_vehicle_with_known_peaks(tmp_path):
    """Hand-placed extremes: the car-body and wheel peaks off the bridge are ignored, the
    ones on it are reported with vehicle, point, wheel and time, against the limits; the
    wheelsets' lateral position gives its largest change from the start and its largest
    |value|, at different samples."""
    n = 1000
    t = np.arange(n) * DT
    on = np.zeros((n, 8), bool)
    on[200:800, :] = True
    az = np.zeros((n, 3))
    az[100, 0] = 9.0  # off the bridge
    az[300, 2] = -2.4  # rear bogie, on the bridge
    ay = np.zeros((n, 3))
    ay[500, 1] = 1.2
    P = np.full((n, 8), 60e3)
    P[600, 4] = 18e3  # ΔP/P = 0.7 on wheel 5 at 0.6 s
    Q = np.zeros((n, 8))
    Q[700, 7] = -54e3  # Q/P = 0.9 on wheel 8 at 0.7 s
    Q[50, 0] = 60e3  # Q/P = 1.0 off the bridge
    dy = np.full((n, 4), -0.03)  # wheelsets 30 mm off the rail centre at the start
    dy[400, 2] = -0.01  # the largest change, 20 mm, on wheelset 3 at 0.4 s
    dy[900, 1] = -0.045  # the largest |dy|, 45 mm (a change of 15 mm), wheelset 2 at 0.9 s
    uz = -0.004 + 0.001 * np.sin(2 * np.pi * 2.0 * t)
    ur = 0.002 * np.sin(2 * np.pi * 1.5 * t)
    values = {
        "bridge/midpoint_uz": uz,
        "bridge/midpoint_ur": ur,
        "vehicle_01/carbody_az": az,
        "vehicle_01/carbody_ay": ay,
        "vehicle_01/P": P,
        "vehicle_01/Q": Q,
        "vehicle_01/on_bridge": on,
        "vehicle_01/contact": np.ones((n, 8), bool),
        "vehicle_01/wheelset_dy": dy,
    }
    path = _vehicle_run(tmp_path / "run.h5", t, values, np.full(8, 60e3))
    with RunFile(path) as run:
        m = run_metrics(run)
        summary = run_summary(run)
    vertical = m["train"]["carbody_vertical"]
    assert (vertical["abs"], vertical["value"], vertical["point"]) == (2.4, -2.4, "rear bogie")
    assert vertical["time_s"] == pytest.approx(0.3) and vertical["exceeded"] is True
    lateral = m["train"]["carbody_lateral"]
    assert (lateral["abs"], lateral["point"], lateral["exceeded"]) == (1.2, "centre", False)
    derail = m["train"]["derailment"]
    assert derail["max"] == pytest.approx(0.9) and derail["wheel"] == 8
    assert derail["time_s"] == pytest.approx(0.7) and derail["exceeded"] is True
    offload = m["train"]["offload"]
    assert offload["max"] == pytest.approx(0.7) and offload["wheel"] == 5
    assert offload["vehicle"] == "vehicle_01" and offload["exceeded"] is True
    assert m["contact"]["rigid_contact_holds"] is True
    assert m["coupling"] is None
    shift = m["train"]["wheelset_lateral"]
    assert shift["start_m"] == [-0.03] * 4 and shift["vehicle"] == "vehicle_01"
    assert (shift["max_change_m"], shift["change_wheelset"]) == (pytest.approx(0.02), 3)
    assert shift["change_time_s"] == pytest.approx(0.4)
    assert (shift["max_abs_m"], shift["value_m"], shift["wheelset"]) == (0.045, -0.045, 2)
    assert shift["time_s"] == pytest.approx(0.9)
    own = m["vehicles"]["vehicle_01"]["wheelset_lateral"]
    assert own["first_change_s"] == [pytest.approx(0.4), None]  # 10 mm passed, 50 mm not
    assert "first_change_s" not in shift  # the train entry gives the train's passings
    assert shift["first_change"] == [{"time_s": pytest.approx(0.4), "vehicle": "vehicle_01"},
                                     None]
    # Bridge: peak of −0.004 + 0.001·sin(4πt) is −0.005 at t = 0.375 s; 1 s holds 2 cycles.
    vz = m["bridge"]["vertical"]
    assert vz["peak_m"] == pytest.approx(0.005) and vz["time_s"] == pytest.approx(0.375)
    assert vz["spectral_peak_hz"] == pytest.approx(2.0, abs=0.5 / 4)
    assert m["bridge"]["radial"]["spectral_peak_hz"] == pytest.approx(1.5, abs=0.5 / 4)
    peaks = summary["vehicles"]["vehicle_01"]
    assert peaks["offload"]["wheel"] == 5 and peaks["offload"]["max"] == pytest.approx(0.7)
    assert peaks["carbody_vertical"]["point"] == "rear bogie"
    text = format_summary(summary)
    assert "0.9 (vehicle_01, wheel 8, τ = 0.700 s; limit 0.8, EXCEEDED)" in text
    assert "macro steps" in text and "999 (step 0.001 s)" in text
    assert ("moves up to 20 mm from its start (vehicle_01, wheelset 3, τ = 0.400 s); first "
            "by more than 10 mm at τ = 0.400 s (vehicle_01), 50 mm never") in text
    # metrics stored by code that had no passings yet: the line without them
    older = {**summary, "wheelset_lateral": {
        k: v for k, v in summary["wheelset_lateral"].items()
        if k not in ("first_change", "change_limits_m")}}
    line = dict(summary_rows(older))["wheelset lateral position"]
    assert line.startswith("moves up to 20 mm from its start") and "first by" not in line


def test_bridge_metrics_need_both_midpoint_signals(tmp_path):
    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=DT)
    with RunWriter(tmp_path / "g.h5", meta) as writer:
        writer.define_all(layout.ground_signals())
        writer.append(0.0, {"ground/a_east": 0, "ground/a_north": 0, "ground/a_up": 0})
    with RunFile(tmp_path / "g.h5") as run:
        assert bridge_metrics(run) is None


def _coupling_run(path, iterations, residual):
    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=DT)
    with RunWriter(path, meta) as writer:
        writer.define_all(layout.coupling_signals())
        writer.append_block(np.arange(len(iterations)) * DT,
                            {"coupling/iterations": np.asarray(iterations),
                             "coupling/residual": np.asarray(residual, dtype=float)})
    return path


def test_coupling_means_are_over_the_macro_steps_not_the_initial_sample(tmp_path):
    """Sample 0 is the initial state and holds 0 iterations: four macro steps of 3, 3, 4, 2
    iterations average 3.0 (not 12/5 = 2.4 with the initial sample); the largest residual
    is that of the steps. The stored /metrics agree. A file with only the initial sample
    has no coupling metrics."""
    path = _coupling_run(tmp_path / "c.h5", [0, 3, 3, 4, 2], [5.0, 1e-6, 2e-6, 4e-6, 1e-7])
    with RunFile(path) as run:
        coupling = coupling_metrics(run)
        stored = run.metrics()["coupling"]
    assert coupling == {"mean_iterations": 3.0, "max_iterations": 4, "max_residual": 4e-6}
    assert stored == coupling
    with RunFile(_coupling_run(tmp_path / "one.h5", [0], [0.0])) as run:
        assert coupling_metrics(run) is None


def test_lengths_print_in_mm_below_a_metre_and_in_m_from_it():
    """The summary's lengths: three significant figures, never "1e+03 mm"."""
    assert _length(0.017) == "17 mm" and _length(0.9994) == "999 mm"
    assert _length(0.9996) == "1 m" and _length(6.035) == "6.04 m"


def test_metrics_of_another_version_are_computed_again(tmp_path):
    """A run file whose stored metrics are of another metrics version (here: an earlier one
    without the wheelset entry, or none named) is summarised from its signals with this
    version's definitions, and the summary says so; stored metrics of this version are
    used as they are."""
    n = 200
    t = np.arange(n) * DT
    dy = np.zeros((n, 4))
    dy[150, 1] = 0.012  # 12 mm on wheelset 2 at 0.15 s
    values = {"bridge/midpoint_uz": np.zeros(n), "bridge/midpoint_ur": np.zeros(n),
              "vehicle_01/carbody_az": np.zeros((n, 3)), "vehicle_01/carbody_ay": np.zeros((n, 3)),
              "vehicle_01/P": np.full((n, 8), 60e3), "vehicle_01/Q": np.zeros((n, 8)),
              "vehicle_01/on_bridge": np.ones((n, 8), bool),
              "vehicle_01/contact": np.ones((n, 8), bool), "vehicle_01/wheelset_dy": dy}
    path = _vehicle_run(tmp_path / "run.h5", t, values, np.full(8, 60e3))
    with RunFile(path) as run:
        current = run_metrics(run)
        assert run_summary(run)["metrics"] == "stored"
    older = {**current, "metrics_version": 1,
             "train": {k: v for k, v in current["train"].items() if k != "wheelset_lateral"}}
    for stored, named in ((older, "1"), ({k: v for k, v in older.items()
                                          if k != "metrics_version"}, "unknown")):
        write_metrics(path, stored)
        with RunFile(path) as run:
            assert run.metrics()["train"].get("wheelset_lateral") is None
            summary = run_summary(run)
        assert summary["metrics"] == (f"computed from the signals (the stored ones are of "
                                      f"metrics version {named}, this is {METRICS_VERSION})")
        shift = summary["wheelset_lateral"]
        assert (shift["max_change_m"], shift["change_wheelset"]) == (0.012, 2)
        assert dict(summary_rows(summary))["metrics"] == summary["metrics"]


def test_the_first_events_kept_are_the_earliest(tmp_path):
    """A vehicle with more than MAX_EVENTS losses: wheel 8 loses contact once at 0.1 s,
    wheel 1 fifty-five times from 3 s on. The vehicle's and the train's lists keep the
    earliest events, wheel 8's first (a list built wheel by wheel and cut at 50 would start
    at 3 s with wheel 1), and the summary names it as the first loss."""
    from cosim.results.metrics import MAX_EVENTS

    n = 3200
    time = np.arange(n) * DT
    P = np.full((n, 8), 7e4)
    P[100, 7] = -1.0
    starts = 3000 + 2 * np.arange(55)
    P[starts, 0] = -5.0
    contact = np.ones((n, 8), bool)
    on = np.ones((n, 8), bool)
    _, _, events = contact_losses(time, P, contact, on, "vehicle_01")
    assert len(events) == 56 > MAX_EVENTS
    assert [e["start_s"] for e in events] == sorted(e["start_s"] for e in events)
    assert (events[0]["wheel"], events[0]["start_s"]) == (8, pytest.approx(0.1))
    path = tmp_path / "many.h5"
    _vehicle_run(path, time, {
        "bridge/midpoint_uz": np.zeros(n), "bridge/midpoint_ur": np.zeros(n),
        "vehicle_01/carbody_az": np.zeros((n, 3)), "vehicle_01/carbody_ay": np.zeros((n, 3)),
        "vehicle_01/P": P, "vehicle_01/Q": np.zeros_like(P), "vehicle_01/on_bridge": on,
        "vehicle_01/contact": contact, "vehicle_01/wheelset_dy": np.zeros((n, 4))},
        np.full(8, 7e4))
    with RunFile(path) as run:
        metrics = run_metrics(run)
        first = run_summary(run)["contact"]["first_events"][0]
    assert (first["wheel"], first["start_s"]) == (8, pytest.approx(0.1))
    for listed in (metrics["vehicles"]["vehicle_01"]["contact"]["first_events"],
                   metrics["contact"]["first_events"]):
        assert len(listed) == MAX_EVENTS
        assert (listed[0]["wheel"], listed[0]["start_s"]) == (8, pytest.approx(0.1))
    assert metrics["contact"]["events"] == 56


def _summary(**changes) -> dict:
    base = {"status": "completed", "error": None, "record_label": "r", "case": "coupled",
            "solver": "cosim", "earthquake_start_s": 5.67, "metrics": "stored",
            "bridge": {"vertical": {"peak_m": 0.01, "value_m": -0.01, "time_s": 2.0,
                                    "spectral_peak_hz": 1.6}},
            "carbody_vertical": None, "carbody_lateral": None,
            "derailment": {"max": 0.459, "vehicle": "vehicle_01", "wheel": 8, "time_s": 6.0,
                           "limit": 0.8, "exceeded": False},
            "offload": {"max": 1.4, "vehicle": "vehicle_01", "wheel": 3, "time_s": 6.5,
                        "limit": 0.6, "exceeded": True},
            "wheelset_lateral": None, "vehicles": {},
            "contact": {"events": 1, "loss_samples": 3, "first_events": [
                {"vehicle": "vehicle_01", "wheel": 3, "start_s": 6.2, "end_s": 6.3}]},
            "wall_time_s": 1.0, "macro_steps": 10, "step_s": 0.005, "coupling": None,
            "end_s": 7.0, "qp_ceiling": 0.4592}
    return {**base, **changes}


def test_the_summary_says_what_its_safety_figures_cannot_show():
    """Q/P at the friction ceiling of the flangeless model is said to be no derailment
    assessment (the report had shown "limit 0.8, not exceeded" as a pass); ΔP/P after the
    first contact loss is marked so; a run cut before its earthquake began has no spectral
    peak, as a run without earthquake; times are on the analysis clock τ."""
    rows = dict(summary_rows(_summary()))
    assert rows["max Q/P"] == ("0.459 (vehicle_01, wheel 8, τ = 6.000 s; limit 0.8, not "
                               "exceeded; the flangeless model caps Q/P at 0.459 by friction "
                               "(more as a wheelset's roll tilts its contact): reached, so this "
                               "is no derailment assessment)")
    assert rows["max ΔP/P"].endswith("limit 0.6, EXCEEDED; after the first contact loss at "
                                     "τ = 6.200 s, where rigid contact no longer holds)")
    assert "spectral peak 1.6 Hz" in rows["bridge midpoint vertical peak"]
    below = dict(summary_rows(_summary(derailment={**_summary()["derailment"], "max": 0.3},
                                       end_s=5.0)))
    assert below["max Q/P"].endswith("caps Q/P at 0.459 by friction (more as a wheelset's "
                                     "roll tilts its contact))")
    assert "spectral peak – (no earthquake)" in below["bridge midpoint vertical peak"]
    unknown = dict(summary_rows(_summary(qp_ceiling=None, contact=None)))
    assert unknown["max Q/P"].endswith("limit 0.8, not exceeded)")
    # a vehicle without lateral forces (the vertical-plane FMU) had read as a pass
    flat = dict(summary_rows(_summary(derailment={**_summary()["derailment"], "max": 0.0},
                                      qp_ceiling=None, contact=None)))
    assert flat["max Q/P"].endswith("(vehicle_01, wheel 8, τ = 6.000 s; no lateral wheel force "
                                    "in the whole run (a vehicle model without lateral "
                                    "dynamics), so this is no derailment assessment)")
    assert "not exceeded" not in flat["max Q/P"]


def test_the_q_p_ceiling_comes_from_the_scenario_of_the_run(tmp_path):
    """(μ + tan δ)/(1 − μ·tan δ): 0.459 at μ = 0.4, conicity 0.05; none for a run of a
    vehicle FMU of its own or without a scenario."""
    from cosim.results.summary import _qp_ceiling

    def run_with(toml: str):
        path = tmp_path / f"r{len(toml)}.h5"
        with RunWriter(path, RunMetadata(scenario_toml=toml, record_label="none",
                                         solver="cosim", step_s=0.01)):
            pass
        return RunFile(path)

    paper = "[train]\nfriction = 0.4\n[track]\nconicity = 0.05\n"
    with run_with(paper) as run:
        assert _qp_ceiling(run) == pytest.approx(0.45 / 0.98, rel=1e-12)
    with run_with(paper.replace("[train]\n", '[train]\nvehicle_fmu = "x.fmu"\n')) as run:
        assert _qp_ceiling(run) is None
    with run_with("") as run:
        assert _qp_ceiling(run) is None


def test_the_summary_lists_the_recorded_inputs_and_whether_they_changed(tmp_path):
    """A run file's ``input_files`` record: one line per file with its path and digest,
    and whether the file still holds the bytes the run read; none for a file without the
    record (written before runs recorded their inputs)."""
    from cosim import input_record

    record = tmp_path / "R-090.AT2"
    record.write_text("one")
    path = tmp_path / "run.h5"
    extra = {input_record.ATTRIBUTE: input_record.input_record({"earthquake.files[0]": record})}
    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=DT,
                       extra=extra)
    with RunWriter(path, meta) as writer:
        writer.define_all(layout.coupling_signals())
        writer.append_block(np.arange(3) * DT, {"coupling/iterations": np.array([0, 3, 3]),
                                                "coupling/residual": np.zeros(3)})
    with RunFile(path) as run:
        line = dict(summary_rows(run_summary(run)))["input earthquake.files[0]"]
    assert line.startswith(f"{record} (SHA-256 ") and line.endswith(", unchanged)")
    record.write_text("two")
    with RunFile(path) as run:
        line = dict(summary_rows(run_summary(run)))["input earthquake.files[0]"]
    assert line.endswith("; has changed since the run read it)")
    older = tmp_path / "older.h5"
    _coupling_run(older, [0, 3], [0.0, 0.0])
    with RunFile(older) as run:
        assert run_summary(run)["inputs"] is None
        assert not any(k.startswith("input ") for k, _ in summary_rows(run_summary(run)))
