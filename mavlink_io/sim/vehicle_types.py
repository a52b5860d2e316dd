"""The simulated vehicle's value types: behaviours, parameters, state, events, track.

Example:
    >>> VehicleParams(cruise_speed_m_s=12.0).mission_end
    'land'
    >>> Behaviour("mission") is Behaviour.MISSION
    True
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from mavlink_io.sim.kinematics import FixedWingFlight, MultirotorFlight
from mavlink_io.types import MavlinkIoError, MissionItem

FlightModel = MultirotorFlight | FixedWingFlight


class Behaviour(Enum):
    """What the vehicle is doing, independent of how a firmware names the mode."""

    MANUAL = "manual"  # a pilot mode: on the ground it waits, in the air it hovers
    MISSION = "mission"
    HOLD = "hold"
    RETURN = "return"
    LAND = "land"
    TAKEOFF = "takeoff"  # climb to the takeoff altitude, then hold
    GUIDED = "guided"


class LandedState(Enum):
    ON_GROUND = "on_ground"
    TAKING_OFF = "taking_off"
    IN_AIR = "in_air"
    LANDING = "landing"


class MissionState(Enum):
    NO_MISSION = "no_mission"
    NOT_STARTED = "not_started"
    ACTIVE = "active"
    PAUSED = "paused"
    COMPLETE = "complete"


class VehicleRefused(MavlinkIoError):
    """The vehicle will not do what was asked (not armed, no mission, flying, ...)."""


@dataclass(frozen=True)
class VehicleParams:
    """Performance and behaviour of the simulated airframe (SI units in the names).

    A simulated autopilot builds these from its parameter table
    (``SimVehicleConfig.vehicle_params``: cruise speed, climb and descent rates,
    altitudes and ``flight`` all come from mavlink_io/sim/params.py); the defaults here
    serve a bare :class:`~mavlink_io.sim.vehicle_model.VehicleModel` (the ideal point).
    """

    cruise_speed_m_s: float = 10.0
    climb_rate_m_s: float = 3.0
    descent_rate_m_s: float = 1.5
    takeoff_altitude_m: float = 10.0  # when a takeoff names no altitude
    rtl_altitude_m: float = 15.0  # RTL climbs to at least this before flying home
    battery_endurance_s: float = 1800.0  # flight time from full to empty
    battery_cells: int = 4
    battery_capacity_mah: float = 5000.0
    battery_failsafe_fraction: float = 0.1  # below this it returns home (0 disables)
    mission_end: str = "land"  # "land" | "hold" | "rtl" when the last item is done
    home_slot: bool = False  # ArduPilot: mission seq 0 is home and never flown
    track_interval_s: float = 1.0  # simulated seconds between recorded track points
    # How it flies: None is an ideal point that flies every leg exactly at the cruise
    # speed (for protocol tests that want exact timings); a MultirotorFlight or
    # FixedWingFlight flies like the autopilot it imitates (mavlink_io.sim.kinematics).
    flight: FlightModel | None = None

    @property
    def fixed_wing(self) -> bool:
        return isinstance(self.flight, FixedWingFlight)

    def __post_init__(self) -> None:
        for name in ("cruise_speed_m_s", "climb_rate_m_s", "descent_rate_m_s",
                     "battery_endurance_s", "track_interval_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"vehicle {name} must be > 0, got {getattr(self, name)}")
        if self.mission_end not in ("land", "hold", "rtl"):
            raise ValueError(f"mission_end must be 'land', 'hold' or 'rtl', got {self.mission_end!r}")


@dataclass(frozen=True)
class TrackPoint:
    """One recorded position: simulated time, WGS-84 degrees, metres above home."""

    time_s: float
    latitude_deg: float
    longitude_deg: float
    relative_altitude_m: float
    mission_seq: int


@dataclass(frozen=True)
class VehicleEvent:
    """Something the protocol side reports: ``item_reached``, ``current_changed``,
    ``mission_complete``, ``behaviour_changed``, ``landed``, ``disarmed``, ``text``."""

    kind: str
    seq: int | None = None
    text: str = ""
    behaviour: Behaviour | None = None


@dataclass(frozen=True)
class VehicleState:
    """A snapshot of the model (the simulator adds mode name, lists and link facts)."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    relative_altitude_m: float
    heading_deg: float
    ground_speed_m_s: float
    climb_rate_m_s: float
    velocity_north_m_s: float
    velocity_east_m_s: float
    armed: bool
    behaviour: Behaviour
    landed_state: LandedState
    mission_seq: int
    mission_count: int
    mission_state: MissionState
    cruise_speed_m_s: float
    battery_fraction: float
    battery_voltage_v: float
    battery_current_a: float
    battery_consumed_mah: float
    flight_time_s: float
    sim_time_s: float
    home_latitude_deg: float
    home_longitude_deg: float
    home_altitude_amsl_m: float


@dataclass(frozen=True)
class SimState(VehicleState):
    """Everything about the vehicle at one moment (model state plus firmware facts)."""

    system_id: int
    autopilot: str
    mode: str
    mission: tuple[MissionItem, ...]  # as a download returns it (ArduPilot: home at seq 0)
    fence: tuple[MissionItem, ...]
    rally: tuple[MissionItem, ...]
    alive: bool  # False once it died silently
    failsafe: str | None
    rebooting: bool
    peer_count: int


@dataclass(frozen=True)
class SimEvent:
    """A line of the vehicle's log: ``wall_s`` since start, ``sim_s`` simulated time."""

    wall_s: float
    sim_s: float
    kind: str
    detail: str = ""
