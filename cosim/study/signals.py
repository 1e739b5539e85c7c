"""The run file's signals for a run plan, shared by the co-simulation and the monolithic run.

Both solvers gather their instants into blocks of plain arrays; :class:`RunSink` turns a
block into the standard signals of ``docs/results.md`` (layout version 1) and appends it to
a :class:`~cosim.results.RunWriter`, which writes them to the file as the run goes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.results import RunWriter, standard_signals, vehicle_group
from cosim.results.events import CONTACT_LOSS, CONTACT_LOSS_TABLE, ContactLossEvent
from cosim.study.wheelset_watch import WheelsetExcursionWatch


@dataclass(frozen=True)
class VehicleSample:
    """One vehicle at one instant.

    Attributes
    ----------
    carbody_az, carbody_ay
        Car-body floor vertical and lateral accelerations [m/s²] at the front bogie, the
        centre and the rear bogie, shape (3,); NaN where the solver has no value.
    force
        Force of each wheel on the rail, components in T [N], shape (8, 3).
    on_bridge
        The wheel's contact point lies on the bridge, shape (8,).
    contact
        The wheel is in contact, shape (8,).
    wheelset_dy
        Lateral position of each wheelset relative to the rails under it [m], shape (4,)
        (:meth:`vehicle_fmu.model.VehicleModel.wheelset_lateral_position`); NaN where the
        solver has no value.
    """

    carbody_az: np.ndarray
    carbody_ay: np.ndarray
    force: np.ndarray
    on_bridge: np.ndarray
    contact: np.ndarray
    wheelset_dy: np.ndarray

    @classmethod
    def of_block(cls, floor: np.ndarray, force: np.ndarray, on_bridge: np.ndarray,
                 contact: np.ndarray, wheelset_dy: np.ndarray) -> list[VehicleSample]:
        """One block sample per vehicle from arrays over (instant, vehicle, ...): floor
        accelerations (m, nv, 2, 3) (vertical, lateral × the three points) [m/s²], forces
        (m, nv, 8, 3) [N], on-bridge and contact flags (m, nv, 8), wheelset positions
        (m, nv, 4) [m]; the samples are views."""
        return [cls(carbody_az=floor[:, v, 0], carbody_ay=floor[:, v, 1], force=force[:, v],
                    on_bridge=on_bridge[:, v], contact=contact[:, v],
                    wheelset_dy=wheelset_dy[:, v])
                for v in range(force.shape[1])]

    @property
    def vertical_load(self) -> np.ndarray:
        """P = −Fz [N], positive in compression, shape (8,) (or (m, 8) for a block)."""
        return -np.asarray(self.force)[..., 2]

    @property
    def lateral_force(self) -> np.ndarray:
        """Q = Fy [N], lateral force on the rail in T, positive left, shape (8,) (or
        (m, 8) for a block)."""
        return np.asarray(self.force)[..., 1]


class RunSink:
    """Declares the standard signals of a run and appends samples to its writer (and warns
    of a wheelset that has run off the rails, :attr:`wheelset_watch`).

    Parameters
    ----------
    writer
        The open run file.
    n_vehicles
        Vehicles of the run (0 for the bridge alone).
    coupling
        Record the coupling iterations and residual (co-simulation).
    contact_events
        Declare the ``/events/contact_loss`` table (runs watched for loss of contact under
        the rigid-contact assumption, :mod:`cosim.study.contact_loss`).
    """

    def __init__(self, writer: RunWriter, n_vehicles: int, coupling: bool,
                 contact_events: bool = False) -> None:
        self.writer = writer
        self.n_vehicles = n_vehicles
        self.coupling = coupling
        writer.define_all(standard_signals(n_vehicles, coupling=coupling))
        if contact_events:
            writer.define_events(CONTACT_LOSS_TABLE)
        self._static_written = False
        self.wheelset_watch = WheelsetExcursionWatch()

    def declare_static_loads(self, loads: Sequence[np.ndarray]) -> None:
        """Store each vehicle's static wheel loads P_static [N], (8,) each, before the first
        sample."""
        for number, p_static in enumerate(loads, start=1):
            self.writer.define_constant(
                f"{vehicle_group(number)}/P_static", np.asarray(p_static, dtype=float), "N",
                "static wheel loads: vertical loads of wheels 1..8 in quasi-static equilibrium "
                "at the start position (curved, canted track at the running speed)")

    def record_contact_loss(self, event: ContactLossEvent) -> None:
        """Add one loss of contact to the run file's ``/events/contact_loss`` table."""
        self.writer.append_event(CONTACT_LOSS, event.row())

    def append_block(self, times_s: np.ndarray, midpoint: np.ndarray, ground: np.ndarray,
                     vehicles: Sequence[VehicleSample], iterations: np.ndarray,
                     residual: np.ndarray) -> None:
        """Append m samples at once.

        Parameters
        ----------
        times_s
            Analysis times τ [s], (m,).
        midpoint
            Deck-midpoint (vertical, radial) displacement [m], (m, 2).
        ground
            Ground acceleration (east, north, up) [m/s²], (m, 3).
        vehicles
            One :class:`VehicleSample` per vehicle, from the front of the train, each field
            with a leading axis of length m (:meth:`VehicleSample.of_block`).
        iterations, residual
            Coupling iterations and final residual of each step, (m,) (co-simulation only).

        A wheelset that has moved more than 50 mm sideways relative to the rails is warned of
        once (:class:`~cosim.study.wheelset_watch.WheelsetExcursionWatch`).
        """
        self.wheelset_watch.check(times_s, [v.wheelset_dy for v in vehicles])
        self.writer.append_block(times_s, self._values(midpoint.T, ground.T, vehicles,
                                                       iterations, residual))

    def flush_due(self) -> bool:
        """Whether the run file writes its buffer at the next sample (its flush interval has
        passed): the moment for a caller that batches samples to hand them over."""
        return self.writer.flush_due()

    def _values(self, midpoint: np.ndarray, ground: np.ndarray,
                vehicles: Sequence[VehicleSample], iterations, residual) -> dict[str, object]:
        values: dict[str, object] = {
            "bridge/midpoint_uz": midpoint[0],
            "bridge/midpoint_ur": midpoint[1],
            "ground/a_east": ground[0],
            "ground/a_north": ground[1],
            "ground/a_up": ground[2],
        }
        for number, veh in enumerate(vehicles, start=1):
            g = vehicle_group(number)
            values.update({
                f"{g}/carbody_az": veh.carbody_az, f"{g}/carbody_ay": veh.carbody_ay,
                f"{g}/P": veh.vertical_load, f"{g}/Q": veh.lateral_force,
                f"{g}/on_bridge": veh.on_bridge, f"{g}/contact": veh.contact,
                f"{g}/wheelset_dy": veh.wheelset_dy,
            })
        if self.coupling:
            values["coupling/iterations"] = iterations
            values["coupling/residual"] = residual
        return values
