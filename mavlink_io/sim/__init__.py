"""The simulated vehicle: a real MAVLink endpoint on loopback sockets that behaves like
an ArduPilot or PX4 autopilot and flies its mission kinematically.

Example:
    >>> from mavlink_io.sim import SimVehicle, SimVehicleConfig
    >>> with SimVehicle(SimVehicleConfig(system_id=1, autopilot="ardupilot",
    ...                                  time_scale=50.0)) as sim:
    ...     sim.faults.loss_rate = 0.1  # settable while it runs
    ...     sim.state.mode
    'STABILIZE'

Modules: :mod:`~mavlink_io.sim.vehicle_model` (kinematic model), ``vehicle_types`` (its
value types), ``flight_plan`` (items as segments), ``endpoint`` (sockets, peers),
``mission_server``, ``commands``, ``telemetry``, ``faults``, ``sim_vehicle`` (the
composition), ``fleet`` (many vehicles).
What makes each flavour behave like the real firmware, each from its source file:
``storage`` (what a mission item keeps), ``arming`` (arm and mode refusals),
``params`` (the PARAM protocol and stock tables); stock streams are
``TelemetryRates.stock``, the fix delay ``SimVehicleConfig.gps_fix_after_s``.
"""

from mavlink_io.sim.config import (
    DEFAULT_HOME,
    MissionServerSettings,
    SimConfigError,
    SimVehicleConfig,
    TelemetryRates,
)
from mavlink_io.sim.endpoint import EndpointError
from mavlink_io.sim.faults import RADIO_57600_BYTES_S, FaultConfigError, Faults, LinkImpairment
from mavlink_io.sim.fleet import SimFleet
from mavlink_io.sim.sim_vehicle import SimVehicle
from mavlink_io.sim.vehicle_model import Behaviour, LandedState, MissionState, TrackPoint
from mavlink_io.sim.vehicle_types import SimEvent, SimState

__all__ = [
    "DEFAULT_HOME", "RADIO_57600_BYTES_S", "Behaviour", "EndpointError", "FaultConfigError",
    "Faults", "LandedState", "LinkImpairment", "MissionServerSettings", "MissionState",
    "SimConfigError", "SimEvent", "SimFleet", "SimState", "SimVehicle", "SimVehicleConfig",
    "TelemetryRates", "TrackPoint",
]
