"""Settings of a simulated vehicle: airframe, sockets, telemetry rates, mission server.

Everything is a frozen dataclass checked on construction, so a bad value fails at once
with one line naming it.

Example:
    >>> cfg = SimVehicleConfig(system_id=3, autopilot="px4", time_scale=50.0)
    >>> cfg.mission_server_settings().item_request_timeout_s  # PX4 re-requests after 250 ms
    0.25
    >>> try:
    ...     SimVehicleConfig(system_id=0)
    ... except SimConfigError as exc:
    ...     print(exc)
    system_id must be 1..255, got 0
"""

from __future__ import annotations

import ipaddress
import math
from dataclasses import dataclass, fields, replace
from typing import Literal

from mavlink_io.autopilots import autopilot_named
from mavlink_io.autopilots.base import FIXED_WING_TYPES
from mavlink_io.sim.kinematics import FixedWingFlight, flight_for
from mavlink_io.sim.params import SEEDED_SETTINGS, ParamTable
from mavlink_io.sim.vehicle_model import VehicleParams
from mavlink_io.types import MavlinkIoError


class SimConfigError(MavlinkIoError, ValueError):
    """A simulator setting out of range (names the setting and what is accepted)."""


@dataclass(frozen=True)
class TelemetryRates:
    """Stream rates in Hz (wall clock; 0 turns a stream off). A ground station can change
    them at run time with MAV_CMD_SET_MESSAGE_INTERVAL."""

    heartbeat_hz: float = 1.0
    global_position_int_hz: float = 4.0
    attitude_hz: float = 4.0
    vfr_hud_hz: float = 2.0
    sys_status_hz: float = 1.0
    battery_status_hz: float = 1.0
    gps_raw_int_hz: float = 1.0
    extended_sys_state_hz: float = 1.0
    mission_current_hz: float = 1.0
    home_position_hz: float = 0.2
    ekf_status_report_hz: float = 0.0  # ArduPilot's estimator report (ardupilotmega dialect)
    estimator_status_hz: float = 0.0  # PX4's

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (value >= 0 and math.isfinite(value)):
                raise SimConfigError(f"telemetry {f.name} must be >= 0 Hz, got {value}")

    @classmethod
    def stock(cls, autopilot: str, vehicle_type: int = 2) -> TelemetryRates:
        """What the firmware streams on a link nobody has configured or asked anything of.

        ArduCopter: heartbeat only: every SRn_ stream rate defaults to 0 for Copter
        (libraries/GCS_MAVLink/GCS_MAVLink_Parameters.cpp, AP_MAV_DEFAULT_STREAM_RATE_*),
        and HEARTBEAT is always at 1 s (GCS_Common.cpp:
        initialise_message_intervals_from_streamrates). ArduPlane: every stream group
        at 1 Hz (same file, the Plane defaults). PX4: its "normal" mode table
        (src/modules/mavlink/mavlink_main.cpp: streams_mode_normal), MISSION_CURRENT from
        the mission manager's slow repeat (mavlink_mission.cpp: MavlinkMissionManager::send).

        >>> TelemetryRates.stock("ardupilot", 2).by_message()["GLOBAL_POSITION_INT"]
        0.0
        >>> TelemetryRates.stock("ardupilot", 1).by_message()["GLOBAL_POSITION_INT"]
        1.0
        >>> TelemetryRates.stock("px4").by_message()["GLOBAL_POSITION_INT"]
        5.0
        """
        ap = autopilot_named(autopilot)
        if ap.name == "px4":
            return cls(heartbeat_hz=1.0, global_position_int_hz=5.0, attitude_hz=15.0,
                       vfr_hud_hz=4.0, sys_status_hz=1.0, battery_status_hz=0.5,
                       gps_raw_int_hz=5.0, extended_sys_state_hz=1.0, mission_current_hz=1.0,
                       home_position_hz=0.5, ekf_status_report_hz=0.0, estimator_status_hz=0.5)
        off = cls.quiet()
        if vehicle_type in _FIXED_WING_TYPES:
            # Every group at 1 Hz: what ArduPlane's stock SRn_ rates give.
            return off.with_changes(**{f"{name.lower()}_hz": 1.0 for name in ARDUPILOT_STREAM_GROUPS[0]})
        return off

    @classmethod
    def quiet(cls) -> TelemetryRates:
        """Heartbeat only: for benchmarks that time transfers over a narrow link."""
        return cls(**{f.name: 0.0 for f in fields(cls)} | {"heartbeat_hz": 1.0})

    def with_changes(self, **rates_hz: float) -> TelemetryRates:
        """A copy with some rates changed, e.g. ``with_changes(heartbeat_hz=10)``."""
        return replace(self, **rates_hz)

    def by_message(self) -> dict[str, float]:
        """``{"HEARTBEAT": 1.0, "GLOBAL_POSITION_INT": 4.0, ...}``."""
        return {f.name.removesuffix("_hz").upper(): getattr(self, f.name) for f in fields(self)}


_FIXED_WING_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})  # MAV_TYPE_FIXED_WING, VTOLs

# REQUEST_DATA_STREAM's stream ids and the messages of ours in each, from ArduPilot's
# libraries/GCS_MAVLink/GCS_MAVLink_Parameters.cpp (STREAM_*_msgs) and the id -> stream
# switch in GCS_Param.cpp: handle_request_data_stream. 0 is MAV_DATA_STREAM_ALL.
# HOME_POSITION and EXTENDED_SYS_STATE are in no group: only SET_MESSAGE_INTERVAL or
# REQUEST_MESSAGE get them.
ARDUPILOT_STREAM_GROUPS: dict[int, tuple[str, ...]] = {
    2: ("SYS_STATUS", "MISSION_CURRENT", "GPS_RAW_INT"),  # EXTENDED_STATUS
    6: ("GLOBAL_POSITION_INT",),  # POSITION
    10: ("ATTITUDE",),  # EXTRA1
    11: ("VFR_HUD",),  # EXTRA2
    12: ("BATTERY_STATUS", "EKF_STATUS_REPORT"),  # EXTRA3
}
ARDUPILOT_STREAM_GROUPS[0] = tuple(n for group in ARDUPILOT_STREAM_GROUPS.values() for n in group)


RequestStyle = Literal["int", "legacy", "mixed"]


@dataclass(frozen=True)
class MissionServerSettings:
    """How the vehicle plays the server side of the mission protocol.

    ``request_style``: ask for items with MISSION_REQUEST_INT, the legacy MISSION_REQUEST
    (older ArduPilot sends it; clients must answer with MISSION_ITEM_INT anyway), or
    ``"mixed"`` (legacy for odd sequence numbers). ``nack_out_of_sequence``: answer an
    item *ahead* of the one requested with MAV_MISSION_INVALID_SEQUENCE, as ArduPilot
    does (an item behind is a duplicate and is always ignored). ``rerequest_on_retry``:
    when the client re-sends the item before the one requested (it never saw our
    request), ask again at once instead of waiting for the item timeout as the firmware
    does. Capacities count every item of the list as the vehicle numbers it
    (ArduPilot's home slot included).
    """

    request_style: RequestStyle = "int"
    item_request_timeout_s: float = 1.0
    transfer_timeout_s: float = 8.0
    nack_out_of_sequence: bool = False
    rerequest_on_retry: bool = True
    mission_capacity: int = 700
    fence_capacity: int = 256
    rally_capacity: int = 50
    deny_upload_while_flying: bool = False
    # Keep items as the autopilot stores them (mavlink_io/sim/storage.py: ArduPilot's
    # zeroed params and rewritten frames, PX4's dropped params); False keeps them verbatim.
    store_as_autopilot: bool = True
    supported_commands: frozenset[int] | None = None  # None: every command is accepted

    def __post_init__(self) -> None:
        if self.request_style not in ("int", "legacy", "mixed"):
            raise SimConfigError(f"request_style must be 'int', 'legacy' or 'mixed', "
                                 f"got {self.request_style!r}")
        for name in ("item_request_timeout_s", "transfer_timeout_s"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise SimConfigError(f"{name} must be > 0 seconds, got {value}")
        for name in ("mission_capacity", "fence_capacity", "rally_capacity"):
            value = getattr(self, name)
            if not 0 <= value <= 65535:
                raise SimConfigError(f"{name} must be 0..65535 items, got {value}")

    @classmethod
    def for_autopilot(cls, autopilot: str) -> MissionServerSettings:
        """The firmware's own timings: ArduPilot re-requests after 1 s and gives up after
        8 s; PX4 re-requests after 250 ms and gives up after 5 s."""
        ap = autopilot_named(autopilot)
        if ap.name == "px4":
            return cls(item_request_timeout_s=0.25, transfer_timeout_s=5.0,
                       mission_capacity=ap.default_mission_capacity)
        return cls(item_request_timeout_s=1.0, transfer_timeout_s=8.0, nack_out_of_sequence=True,
                   mission_capacity=ap.default_mission_capacity)


def _is_ip(text: object) -> bool:
    try:
        ipaddress.ip_address(text)  # type: ignore[arg-type]
    except ValueError:
        return False
    return True


DEFAULT_HOME = (47.397742, 8.545594, 488.0)  # PX4 SITL's Zurich field (lat, lon deg, AMSL m)


@dataclass(frozen=True)
class SimVehicleConfig:
    """One simulated vehicle. ``udp_port=0``/``tcp_port=0`` pick a free port; ``None``
    turns that server off. ``udp_targets`` are listening ground stations to send to
    (what SITL does toward 14550). ``time_scale`` speeds up flight and battery drain,
    not the protocol's timers or telemetry rates.

    ``telemetry=None`` streams what the firmware streams unasked
    (:meth:`TelemetryRates.stock`: nothing but HEARTBEAT on ArduCopter); explicit rates
    are a link whose stream rates were configured (ArduPilot's SRn_ parameters).
    ``gps_fix_after_s`` (wall-clock seconds after each boot) is when the GPS gets its
    3D fix: before it, positions read lat = lon = 0, GPS_RAW_INT has no fix, home is
    not set, the estimator is not ready and arming is refused. Arming is refused for
    ``arming_delay_after_fix_s`` more after the fix (the estimator has yet to take the
    GPS in: PX4 answers TEMPORARILY_REJECTED then, as issue 12 saw right after "Ready
    for takeoff"); positions are already real by then. ``parameters`` overrides
    stock parameter values by name, e.g. ``(("AUTO_OPTIONS", 1.0),)``.

    ``cruise_speed_m_s``, ``climb_rate_m_s``, ``descent_rate_m_s``,
    ``takeoff_altitude_m`` and ``rtl_altitude_m`` seed the flavour's parameters for them
    (:mod:`mavlink_io.sim.params`: WPNAV_SPEED, WPNAV_SPEED_UP, ... ; None: the stock
    value, e.g. ArduCopter climbs at 2.5 m/s, PX4 at 3); ``parameters`` comes after them.
    The vehicle flies its parameter table (:meth:`vehicle_params`), so a PARAM_SET
    changes the flight.
    """

    system_id: int = 1
    component_id: int = 1
    autopilot: str = "ardupilot"
    vehicle_type: int = 2  # MAV_TYPE_QUADROTOR
    home: tuple[float, float, float] = DEFAULT_HOME
    # Seeds of the firmware's parameters (WPNAV_SPEED, WPNAV_SPEED_UP / _DN, RTL_ALT, ...):
    # the vehicle flies what its parameter table says, and None keeps the stock value.
    cruise_speed_m_s: float = 10.0
    climb_rate_m_s: float | None = None
    descent_rate_m_s: float | None = None
    takeoff_altitude_m: float = 10.0
    rtl_altitude_m: float = 15.0
    battery_endurance_s: float = 1800.0
    battery_failsafe_fraction: float = 0.1
    mission_end: Literal["land", "hold", "rtl"] = "land"
    time_scale: float = 1.0
    physics_rate_hz: float = 50.0
    track_interval_s: float = 1.0
    bind_host: str = "127.0.0.1"
    udp_port: int | None = 0
    tcp_port: int | None = None
    udp_targets: tuple[tuple[str, int], ...] = ()
    peer_timeout_s: float = 10.0
    telemetry: TelemetryRates | None = None  # None: the firmware's stock streams
    gps_fix_after_s: float = 1.0
    arming_delay_after_fix_s: float | None = None  # None: the flavour's (PX4 1 s, ArduPilot 0)
    parameters: tuple[tuple[str, float], ...] = ()
    mission_server: MissionServerSettings | None = None  # None: the autopilot's defaults
    signing_key: bytes | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if not 1 <= self.system_id <= 255:
            raise SimConfigError(f"system_id must be 1..255, got {self.system_id}")
        if not 1 <= self.component_id <= 255:
            raise SimConfigError(f"component_id must be 1..255, got {self.component_id}")
        autopilot_named(self.autopilot)  # raises a one-line error naming the choices
        if len(self.home) != 3:
            raise SimConfigError(f"home must be (latitude_deg, longitude_deg, altitude_m), "
                                 f"got {self.home!r}")
        lat, lon, alt = self.home
        if not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(alt)):
            raise SimConfigError(f"home {self.home!r} is not a position: latitude -90..90, "
                                 "longitude -180..180 degrees, altitude in metres")
        if not (self.gps_fix_after_s >= 0 and math.isfinite(self.gps_fix_after_s)):
            raise SimConfigError(f"gps_fix_after_s must be >= 0 seconds, got {self.gps_fix_after_s}")
        delay = self.arming_delay_after_fix_s
        if delay is not None and not (delay >= 0 and math.isfinite(delay)):
            raise SimConfigError(f"arming_delay_after_fix_s must be >= 0 seconds or None, "
                                 f"got {delay}")
        for entry in self.parameters:
            if (len(entry) != 2 or not isinstance(entry[0], str)
                    or not isinstance(entry[1], int | float) or not math.isfinite(entry[1])):
                raise SimConfigError(f"parameter {entry!r} must be (NAME, number), "
                                     "e.g. ('AUTO_OPTIONS', 1.0)")
        for name in ("time_scale", "physics_rate_hz", "peer_timeout_s"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise SimConfigError(f"{name} must be > 0, got {value}")
        for name in ("udp_port", "tcp_port"):
            port = getattr(self, name)
            if port is not None and not 0 <= port <= 65535:
                raise SimConfigError(f"{name} must be 0..65535 (0 = any free port) or None, "
                                     f"got {port}")
        for target in self.udp_targets:
            if (len(target) != 2 or not _is_ip(target[0]) or not isinstance(target[1], int)
                    or not 1 <= target[1] <= 65535):
                raise SimConfigError(f"UDP target {target!r} must be (IP address, port 1..65535),"
                                     " e.g. ('127.0.0.1', 14550)")
        if not _is_ip(self.bind_host):
            raise SimConfigError(f"bind_host must be an IP address such as 127.0.0.1, "
                                 f"got {self.bind_host!r}")
        if self.udp_port is None and self.tcp_port is None and not self.udp_targets:
            raise SimConfigError("the vehicle needs a socket: set udp_port, tcp_port "
                                 "(0 = any free port) or udp_targets")
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise SimConfigError(f"signing_key must be 32 bytes, got {len(self.signing_key)}")
        for name in SEEDED_SETTINGS:
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int | float) and math.isfinite(value)):
                raise SimConfigError(f"{name} must be a number or None (the stock value), "
                                     f"got {value!r}")
        try:
            self.vehicle_params()
        except ValueError as exc:
            raise SimConfigError(str(exc)) from None

    def vehicle_params(self, table: ParamTable | None = None) -> VehicleParams:
        """The airframe as ``table`` (default: :meth:`param_table`) sets it: speeds,
        altitudes and the flight model all come from the parameters.

        >>> SimVehicleConfig().vehicle_params().climb_rate_m_s  # WPNAV_SPEED_UP 250 cm/s
        2.5
        >>> SimVehicleConfig(autopilot="px4").vehicle_params().flight.waypoint_radius_m
        10.0
        """
        table = table or self.param_table()
        # A setting the flavour has no parameter for (ArduCopter's default takeoff
        # altitude) is the config's own.
        settings = {name: getattr(self, name) for name in SEEDED_SETTINGS
                    if getattr(self, name) is not None} | table.settings()
        fixed_wing = self.vehicle_type in FIXED_WING_TYPES
        flight = flight_for(autopilot_named(self.autopilot).name, fixed_wing, settings)
        if isinstance(flight, FixedWingFlight):
            # One datum: the plane climbs and sinks at its TECS limits.
            climb_m_s, descent_m_s = flight.climb_rate_m_s, flight.sink_rate_m_s
        else:
            climb_m_s, descent_m_s = settings["climb_rate_m_s"], settings["descent_rate_m_s"]
        return VehicleParams(
            cruise_speed_m_s=settings["cruise_speed_m_s"], climb_rate_m_s=climb_m_s,
            descent_rate_m_s=descent_m_s, takeoff_altitude_m=settings["takeoff_altitude_m"],
            rtl_altitude_m=settings["rtl_altitude_m"],
            battery_endurance_s=self.battery_endurance_s,
            battery_failsafe_fraction=self.battery_failsafe_fraction,
            mission_end=self.mission_end,
            home_slot=autopilot_named(self.autopilot).mission_home_at_seq0,
            track_interval_s=self.track_interval_s,
            flight=flight,
        )

    def param_table(self) -> ParamTable:
        """The flavour's parameters seeded with this airframe's values, then the overrides."""
        return ParamTable.for_vehicle(
            autopilot_named(self.autopilot).name, self.vehicle_type,
            seeds={name: getattr(self, name) for name in SEEDED_SETTINGS},
            overrides=self.parameters)

    def arming_ready_after_s(self) -> float:
        """Seconds after boot from which the pre-arm checks pass."""
        delay = self.arming_delay_after_fix_s
        if delay is None:
            delay = 1.0 if autopilot_named(self.autopilot).name == "px4" else 0.0
        return self.gps_fix_after_s + delay

    def telemetry_rates(self) -> TelemetryRates:
        """The rates streamed from boot: the configured ones, or the firmware's stock."""
        return self.telemetry or TelemetryRates.stock(self.autopilot, self.vehicle_type)

    def mission_server_settings(self) -> MissionServerSettings:
        return self.mission_server or MissionServerSettings.for_autopilot(self.autopilot)

    def with_changes(self, **changes: object) -> SimVehicleConfig:
        """A copy with some fields changed (``SimFleet`` derives vehicles this way)."""
        return replace(self, **changes)  # type: ignore[arg-type]
