"""Faults: an FMU failing mid-run, and FMU archives the master must refuse.

The failing FMU is the C mass–spring FMU with ``fail_time``: its first fmi2DoStep ending after
that time returns ``fail_status`` (2 = fmi2Discard, 3 = fmi2Error).
"""

from __future__ import annotations

import tempfile
import zipfile

import h5py
import numpy as np
import pytest

from cosim.cli import main
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.extraction import FmuRefusedError, extract_fmu, inspect_fmu, safe_temporary_folder
from cosim.master.fmu import FmiCallError, FmuSubsystem, StepDiscardedError
from cosim.master.hdf5_recorder import read_results
from cosim.master.schemes import make_scheme
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.systems import OSCILLATOR_CONNECTIONS, failing_pair_file


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


@pytest.mark.parametrize(("status", "name"), [(2, "fmi2Discard"), (3, "fmi2Error")])
def test_failure_mid_run_stops_with_a_named_error_and_a_clean_partial_file(
        tmp_path, fmu, capsys, status, name):
    """The step from t = 0.3 s ends after 0.35 s and fails: exit status 2, the message names
    the instance, fmi2DoStep, the time and the status; the HDF5 file opens, says 'failed'
    with the same message, and holds the four completed times 0, 0.1, 0.2, 0.3 s."""
    out = tmp_path / "partial.h5"
    code = main(["simulate", str(failing_pair_file(tmp_path, fmu, status)), "--stop", "1", "--step",
                 "0.1", "--implicit", "--acceleration", "iqn-ils", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert f"right: fmi2DoStep failed at t = 0.3 s: returned {name}" in err
    results = read_results(out)
    assert results["status"] == "failed"
    assert f"returned {name}" in results["error"]
    assert np.allclose(results["time"], [0.0, 0.1, 0.2, 0.3])
    assert np.all(np.isfinite(results["columns"]["left.x"]))
    with h5py.File(out) as f:
        assert f["diagnostics/iterations"].shape == (3,)


def test_discard_is_distinguishable_from_error(fmu):
    """fmi2Discard raises StepDiscardedError (a caller may retry a smaller step), fmi2Error and
    fmi2Warning the parent FmiCallError only; all carry instance, call, time and status."""
    for status, kind in ((2, StepDiscardedError), (3, FmiCallError), (1, FmiCallError)):
        subs = [FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right")]
        system = CoupledSystem(subs, OSCILLATOR_CONNECTIONS,
                               {"right": {"fail_time": 0.15, "fail_status": status}})
        with pytest.raises(kind) as info:
            Execution(system, make_scheme("jacobi")).run(1.0, 0.1)
        assert type(info.value) is kind
        assert (info.value.instance, info.value.call, info.value.status) == (
            "right", "fmi2DoStep", status)
        assert info.value.time == pytest.approx(0.1)


def _rewrite(source, target, xml=None, drop=(), extra=()):
    """Copy an FMU archive, replacing modelDescription.xml, dropping or adding entries."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            if item.filename in drop:
                continue
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml" and xml is not None:
                data = xml(data.decode()).encode()
            dst.writestr(item.filename, data)
        for name, data in extra:
            dst.writestr(name, data)
    return target


@pytest.mark.parametrize(("case", "reason"), [
    ("not_zip", "not a zip archive"),
    ("no_md", "modelDescription.xml is missing"),
    ("fmi3", "FMI version 3.0 is not supported"),
    ("me_only", "model exchange only"),
    ("no_binary", "no binary for this platform"),
    ("escaping", "points outside the FMU folder"),
])
def test_unusable_fmus_are_refused_with_the_reason(tmp_path, fmu, case, reason):
    """Each defect, made by rewriting the good test FMU, gives its own reason in the error."""
    target = tmp_path / f"{case}.fmu"
    if case == "not_zip":
        target.write_text("not an archive")
    elif case == "no_md":
        _rewrite(fmu, target, drop=("modelDescription.xml",))
    elif case == "fmi3":
        _rewrite(fmu, target, xml=lambda s: s.replace('fmiVersion="2.0"', 'fmiVersion="3.0"'))
    elif case == "me_only":
        _rewrite(fmu, target, xml=lambda s: s.replace("<CoSimulation", "<ModelExchange"))
    elif case == "no_binary":
        _rewrite(fmu, target, drop=("binaries/linux64/cosim_mass_spring.so",))
    else:
        _rewrite(fmu, target, extra=(("../../evil.txt", b"x"),))
    with pytest.raises(FmuRefusedError, match=reason):
        inspect_fmu(target)


def test_extraction_folder_avoids_unsafe_characters(tmp_path, fmu, monkeypatch):
    """With the temporary folder under a path holding '#', '%' and 'é', the FMU still goes to a
    folder without them, and instantiates there."""
    unsafe = tmp_path / "a#b%cé"
    unsafe.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(unsafe))
    folder = safe_temporary_folder()
    assert not any(ch in str(folder) for ch in "#%é")
    unzipped = extract_fmu(fmu, folder)
    assert (unzipped / "modelDescription.xml").is_file()
    sub = FmuSubsystem(fmu, "safe")
    CoupledSystem([sub], [])
    sub.setup(0.0, None, {})
    assert "#" not in str(sub._unzip)
    sub.terminate()


def test_warnings_can_be_tolerated(fmu, caplog):
    """With tolerate_warnings the fmi2Warning of every step after 0.15 s is logged, not raised,
    and the run reaches its stop time."""
    import logging

    subs = [FmuSubsystem(fmu, "left"), FmuSubsystem(fmu, "right", tolerate_warnings=True)]
    system = CoupledSystem(subs, OSCILLATOR_CONNECTIONS,
                           {"right": {"fail_time": 0.15, "fail_status": 1}})
    with caplog.at_level(logging.WARNING):
        summary = Execution(system, make_scheme("jacobi")).run(0.5, 0.1)
    assert summary.n_steps == 5
    assert caplog.text.count("right: fmi2DoStep returned fmi2Warning") == 4


def test_failed_instantiation_still_unloads_the_library(fmu, monkeypatch):
    """fmi2Instantiate fails (FMPy raises, as for a NULL instance): setup raises the
    SubsystemError naming fmi2Instantiate, and terminate unloads the library FMU2Slave had
    loaded (once, also when called twice) and removes the unzip folder."""
    from fmpy.fmi2 import FMU2Slave

    from cosim.errors import SubsystemError

    unloaded: list[object] = []
    free_library = FMU2Slave.freeLibrary

    def failing_instantiate(self, *args, **kwargs):
        raise Exception("Failed to instantiate model")

    def counted_free_library(self):
        unloaded.append(self)
        free_library(self)

    monkeypatch.setattr(FMU2Slave, "instantiate", failing_instantiate)
    monkeypatch.setattr(FMU2Slave, "freeLibrary", counted_free_library)
    sub = FmuSubsystem(fmu, "broken")
    CoupledSystem([sub], [])
    with pytest.raises(SubsystemError, match="broken: fmi2Instantiate failed"):
        sub.setup(0.0, None, {})
    folder = sub._unzip
    sub.terminate()
    sub.terminate()
    assert len(unloaded) == 1
    assert not folder.exists()


def test_a_terminated_or_unset_instance_refuses_every_call(fmu):
    """Before setup and after terminate, save/restore and the hot-path advance raise the
    SubsystemError 'not called: the instance is not set up or was terminated' instead of
    calling into a missing instance or an unloaded library; terminate drops the closure."""
    from cosim.errors import SubsystemError

    refused = "not called: the instance is not set up or was terminated"
    sub = FmuSubsystem(fmu, "gone")
    CoupledSystem([sub], [])
    with pytest.raises(SubsystemError, match=f"gone: fmi2GetFMUstate failed: {refused}"):
        sub.save_state()
    sub.setup(0.0, None, {})
    sub.initialize()
    index = sub.save_state()
    sub.advance(0.0, 0.1)
    sub.terminate()
    assert "advance" not in vars(sub)  # no closure over the unloaded library is left
    with pytest.raises(SubsystemError, match=refused):
        sub.restore_state(index)
    with pytest.raises(SubsystemError, match=refused):
        sub.advance(0.1, 0.1)
    with pytest.raises(SubsystemError, match=refused):
        sub.do_step(0.1, 0.1)
