"""FMU variables under other names and units (``FmuSubsystem.present_as``,
``cosim.master.aliases``), through the stiff split of two mass–spring C FMUs.

The light mass is presented in millimetres and kilonewtons, each with an offset as well:
its displacement ``x`` [m] as ``x_mm`` = 1000·x + 7, its force input ``f_in`` [N] as
``f_kN`` = 1e-3·f_in + 3 and its start position ``x0`` [m] as ``x0_mm`` = 1000·x0 + 7. The
connections then carry the conversions back (``x_mm`` to the heavy body's ``u`` [m] as
1e-3·x_mm − 7e-3, its ``f_out`` [N] to ``f_kN`` as 1e-3·f_out + 3), so the system is the
same and must give the same run: every value the master moves is converted both ways
(start value, inputs, outputs, input slopes, and the directional derivatives the interface
Newton method takes), and a conversion wrong in any of them moves the motion by its factor
or its offset.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from cosim.master.acceleration import make_acceleration
from cosim.master.aliases import Conversion, VariableAlias, aliased_variables
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmuSubsystem
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.system import ConnectionSpec
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.systems import (
    STIFF_CONNECTIONS,
    STIFF_MASSES,
    STIFF_WALLS,
    stiff_monolithic_backward_euler,
    stiff_split_fmus,
)

K_P, H, N_STEPS = 1e4, 0.1, 30
ALIASES = {"x_mm": VariableAlias("x", "mm", 1000.0, 7.0),
           "f_kN": VariableAlias("f_in", "kN", 1e-3, 3.0),
           "x0_mm": VariableAlias("x0", "mm", 1000.0, 7.0)}


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


def _aliased_system(fmu) -> CoupledSystem:
    mass = FmuSubsystem(fmu, "mass")
    mass.present_as(ALIASES)
    (m1, m2), (k1, k2) = STIFF_MASSES, STIFF_WALLS
    return CoupledSystem(
        [mass, FmuSubsystem(fmu, "penalty")],
        [ConnectionSpec("mass", "x_mm", "penalty", "u", scale=1e-3, offset=-7e-3),
         ConnectionSpec("penalty", "f_out", "mass", "f_kN", scale=1e-3, offset=3.0)],
        {"mass": {"m": m1, "k_wall": k1, "x0_mm": 1007.0, "method": 1},
         "penalty": {"m": m2, "k_wall": k2, "k_couple": K_P, "x0": 0.0, "method": 1}})


def _run(system, force_measure: str, force_scale: float, acceleration: str,
         interpolate: bool = False):
    measures = [ConvergenceMeasure("absolute", 1e-12, force_measure, force_scale),
                ConvergenceMeasure("absolute", 1e-10, "penalty.u", 1.0)]
    scheme = make_scheme("jacobi", True, acceleration=make_acceleration(acceleration),
                         measures=measures, max_iterations=30, interpolate_inputs=interpolate)
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    Execution(system, scheme, [recorder, diagnostics]).run(N_STEPS * H, H)
    return recorder, diagnostics.iterations


@pytest.mark.parametrize(("acceleration", "interpolate", "tolerance"),
                         [("newton", False, 1e-12), ("newton", True, 1e-10),
                          ("iqn-ils", False, 1e-10)])
def test_an_aliased_fmu_runs_as_the_plain_one(fmu, acceleration, interpolate, tolerance):
    """The same displacements, the master seeing the light mass in (offset) millimetres.

    Newton's method on the interface is invariant to the units (its directional
    derivatives ∂f_out/∂u and ∂x/∂f_in pass through the conversion): the same iterations,
    and the displacements equal to 1e-12 m, the round-off of the conversions. With the
    inputs interpolated (inputs set apart from the step, with their slopes) the FMU forms
    u + slope·(τ − t) from converted values, rounded otherwise: the iterations are the
    same and the steps agree within the displacement tolerance, 1e-10 m. IQN-ILS's
    least squares weigh the coupling values in their units (kN instead of N), so its
    iterates differ; the converged steps agree within the displacement tolerance, 1e-10 m.
    A conversion wrong anywhere would be off by its factor of 1000 or its offset. The
    plain run is itself within 1e-8 m of monolithic backward Euler (the stiff-split test's
    bound)."""
    plain, plain_iterations = _run(stiff_split_fmus(fmu, K_P), "mass.f_in", K_P, acceleration,
                                   interpolate)
    aliased, iterations = _run(_aliased_system(fmu), "mass.f_kN", K_P * 1e-3, acceleration,
                               interpolate)
    x_plain = plain.values("mass.x")
    if acceleration == "newton":
        np.testing.assert_array_equal(iterations, plain_iterations)
    np.testing.assert_allclose((aliased.values("mass.x_mm") - 7.0) / 1000.0, x_plain, rtol=0,
                               atol=tolerance)
    np.testing.assert_allclose(aliased.values("penalty.x"), plain.values("penalty.x"),
                               rtol=0, atol=tolerance)
    np.testing.assert_allclose(aliased.values("penalty.f_out"), plain.values("penalty.f_out"),
                               rtol=0, atol=K_P * 2 * tolerance)
    assert aliased.values("mass.x_mm")[0] == pytest.approx(1007.0)
    if not interpolate:
        reference = stiff_monolithic_backward_euler(K_P, H, N_STEPS)
        assert np.max(np.abs(x_plain - reference[:, 0])) < 1e-8


def test_the_master_sees_only_the_alias_names(fmu):
    """The aliased variables carry the alias names, units and converted start values; the
    FMU's own names of them are gone, its other variables stay; the connections of the plain
    system no longer fit."""
    mass = FmuSubsystem(fmu, "mass")
    mass.present_as(ALIASES)
    assert {"x_mm", "f_kN", "x0_mm", "v", "k_wall"} <= set(mass.variables)
    assert not {"x", "f_in", "x0"} & set(mass.variables)
    assert mass.variables["x0_mm"].unit == "mm"
    assert mass.variables["x0_mm"].start == 7.0  # 1000 · 0 m + 7
    assert mass.variables["f_kN"].value_reference == FmuSubsystem(fmu, "m").variables[
        "f_in"].value_reference
    with pytest.raises(ConfigurationError, match="f_in"):
        CoupledSystem([mass, FmuSubsystem(fmu, "penalty")], STIFF_CONNECTIONS, {})


def test_bad_aliases_are_refused_each_named(fmu):
    """An alias naming no variable, two aliases of one variable, a scaled Integer, a zero and
    a non-numeric scale, and a conversion without its unit: one ValueError naming each; and
    aliases once the subsystem is bound."""
    mass = FmuSubsystem(fmu, "mass")
    with pytest.raises(ValueError) as info:
        mass.present_as({"a": VariableAlias("nope"), "b": VariableAlias("x"),
                         "c": VariableAlias("x"), "d": VariableAlias("method", scale=2.0),
                         "e": VariableAlias("v", "mm/s", scale=0.0),
                         "f": VariableAlias("m", "t", scale="heavy"),
                         "g": VariableAlias("k_wall", scale=1e-3)})
    text = str(info.value)
    for part in ("'a': the FMU has no Real, Integer or Boolean variable 'nope'",
                 "'c' and 'b' both name 'x'", "'d': an Integer variable cannot be scaled",
                 "'e': scale 0.0", "'f': scale 'heavy' and offset 0.0 must be numbers",
                 "'g': an alias that converts values must state the unit"):
        assert part in text
    bound = stiff_split_fmus(fmu, K_P).subsystems[0]  # the system binds its subsystems
    with pytest.raises(ValueError, match="before the subsystem is bound"):
        bound.present_as(ALIASES)


def test_the_conversion_of_values_and_rates():
    """Master = scale·FMU + offset both ways (a temperature in °C shown in K); rates drop
    the offset; without any conversion the FMU buffer is the master's own."""
    aliases = {"T": VariableAlias("T_C", "K", 1.0, 273.15), "p": VariableAlias("p_kPa", "Pa",
                                                                              1e3)}
    master = np.array([300.0, 2e5, 7.0])
    conv = Conversion(["T", "p", "plain"], aliases, master)
    conv.to_fmu()
    np.testing.assert_allclose(conv.fmu, [300.0 - 273.15, 200.0, 7.0])
    conv.fmu[:] = [0.0, 1.0, 3.0]
    conv.to_master()
    np.testing.assert_allclose(master, [273.15, 1e3, 3.0])
    np.testing.assert_allclose(conv.rates_to_fmu(np.array([1.0, 1e3, 2.0])), [1.0, 1.0, 2.0])
    view = np.zeros(2)
    assert Conversion(["a", "b"], {}, view).fmu is view
    assert aliased_variables({}, {}) == {}
