"""What every autopilot module provides: the one place for a firmware's quirks.

A ground station and the simulated vehicle both ask an :class:`Autopilot` how to name
and encode flight modes, whether mission seq 0 is the home position, and which mode
means "fly the mission" or "hold here" for a vehicle type. :func:`autopilot_for`
(in :mod:`mavlink_io.autopilots`) picks the module from a heartbeat's ``autopilot``.

Example:
    >>> from mavlink_io.autopilots import autopilot_for
    >>> ap = autopilot_for(3)  # MAV_AUTOPILOT_ARDUPILOTMEGA
    >>> ap.mode_name_for(FlightIntent.MISSION, vehicle_type=2)
    'AUTO'
"""

from __future__ import annotations

import math
import struct
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from enum import Enum

from mavlink_io.types import MavlinkIoError, MissionItem, MissionType

# MAV_MODE_FLAG bits (from the MAVLink common dialect; kept here so both firmware
# modules and the simulator read them from one place).
MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MODE_FLAG_TEST_ENABLED = 2
MODE_FLAG_AUTO_ENABLED = 4
MODE_FLAG_GUIDED_ENABLED = 8
MODE_FLAG_STABILIZE_ENABLED = 16
MODE_FLAG_HIL_ENABLED = 32
MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MODE_FLAG_SAFETY_ARMED = 128

# MAV_TYPE groups.
COPTER_TYPES = frozenset({2, 3, 4, 13, 14, 15, 29, 35})  # quad, coax, heli, hexa, octo, tri, dodeca, deca
FIXED_WING_TYPES = frozenset({1, 16})
VTOL_TYPES = frozenset({19, 20, 21, 22, 23, 24, 25})
ROVER_TYPES = frozenset({10, 11})  # ground rover, surface boat
SUBMARINE_TYPES = frozenset({12})


class FlightIntent(Enum):
    """Firmware-neutral things a ground station asks a vehicle to do, mapped to modes."""

    MISSION = "mission"
    HOLD = "hold"
    RETURN = "return"
    LAND = "land"
    TAKEOFF = "takeoff"
    GUIDED = "guided"
    MANUAL = "manual"


class UnknownModeError(MavlinkIoError, ValueError):
    """A flight-mode name the autopilot (for this vehicle type) does not have."""


@dataclass(frozen=True)
class ModeCommand:
    """The params of MAV_CMD_DO_SET_MODE that select a mode on this firmware."""

    param1: float
    param2: float
    param3: float = 0.0


@dataclass(frozen=True)
class StreamRequest:
    """One message a run needs, and how often (``rate_hz``).

    ``data_stream`` is the MAV_DATA_STREAM group that carries it, for autopilots that
    still take REQUEST_DATA_STREAM as a fallback (ArduPilot); None where there is none.
    ``on_request``: the message is asked for with MAV_CMD_REQUEST_MESSAGE until it
    arrives, not streamed (HOME_POSITION).
    """

    message: str
    rate_hz: float
    data_stream: int | None = None
    on_request: bool = False


@dataclass(frozen=True)
class StartSequence:
    """How this autopilot is made to fly its uploaded mission from the ground."""

    mode_before_arming: str | None
    arm: bool
    mission_start: bool
    why: str  # one line, with the source file it comes from


# MAVLink ESTIMATOR_STATUS_FLAGS (PX4's ESTIMATOR_STATUS) and ArduPilot's EKF_STATUS_FLAGS
# (EKF_STATUS_REPORT) share their low bits: attitude 1, horizontal velocity 2, vertical
# velocity 4, horizontal position relative 8 / absolute 16, vertical absolute 32; ArduPilot
# adds CONST_POS_MODE 128 (no GPS: holding a constant position) and UNINITIALIZED 1024, and
# both put GPS_GLITCH at 32768.
ESTIMATOR_NEEDED_FLAGS = 1 | 2 | 4 | 16 | 32


def f32(x: float) -> float:
    """``x`` rounded to IEEE single precision (how autopilots hold floats)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def c_uint(x: float, bits: int) -> int:
    """C's float -> uintN_t conversion for the values a mission uses (truncation; NaN and
    negatives, undefined in C, read as 0 as they do on ARM and x86 SITL in practice)."""
    if not math.isfinite(x) or x <= 0:
        return 0
    return min(int(x), (1 << bits) - 1)


class Autopilot(ABC):
    """A firmware family's conventions. Instances are immutable singletons per module."""

    name: str
    mav_autopilot: int
    #: MAVLink spec: "the first item (seq 0) is the home position" on ArduPilot only.
    mission_home_at_seq0: bool
    #: What a vehicle accepts in one mission list when nothing better is known.
    default_mission_capacity: int = 700
    #: Whether the last item may be re-sent unasked while its ACK is awaited. PX4 answers
    #: a repeat of the last item with the ACK again (MAVSDK's server ignores it);
    #: ArduPilot answers an item after a finished upload with MAV_MISSION_ERROR, which
    #: would hide a lost ACCEPTED.
    final_item_resend_ok: bool = False
    #: The message that says whether the attitude/position estimator is healthy.
    estimator_message: str | None = None

    def telemetry_streams(self, vehicle_type: int) -> tuple[StreamRequest, ...]:
        """What a run needs this autopilot to send, and how often. Plain MAVLink: asked
        for with MAV_CMD_SET_MESSAGE_INTERVAL (HEARTBEAT and MISSION_ITEM_REACHED come
        unasked)."""
        return COMMON_STREAMS

    def start_sequence(self, vehicle_type: int) -> StartSequence:
        """How to start the uploaded mission from the ground (mode, arm, mission start)."""
        return StartSequence(self.mode_name_for(FlightIntent.MISSION, vehicle_type), True,
                             True, "plain MAVLink: the mission mode, arm, MAV_CMD_MISSION_START")

    #: Status-text fragments (lower case) that make a refused command a "not yet".
    temporary_refusal_texts: tuple[str, ...] = ("not ready",)

    def refusal_is_temporary(self, mav_result: int, status_texts: list[str]) -> bool:
        """Whether a refused command may be accepted later: MAV_RESULT_TEMPORARILY_REJECTED
        (1), or a FAILED/DENIED while the vehicle says it is not ready yet."""
        if mav_result == 1:
            return True
        if mav_result not in (2, 4):  # DENIED, FAILED
            return False
        return any(fragment in text.lower() for text in status_texts
                   for fragment in self.temporary_refusal_texts)

    def stored_form(self, item: MissionItem, vehicle_type: int) -> MissionItem:
        """``item`` as this autopilot stores it and sends it back on a download.

        The read-back check compares the download with the stored form of what was
        sent, so what the firmware legitimately drops (a NaN yaw, a frame on a command
        without a position) is no mismatch while a changed position still is. The
        plain MAVLink vehicle keeps every field.
        """
        return item

    @abstractmethod
    def mode_names(self, vehicle_type: int) -> list[str]:
        """Every mode name this firmware knows for a MAV_TYPE."""

    @abstractmethod
    def encode_mode(self, name: str, vehicle_type: int) -> tuple[int, int]:
        """``(base_mode flags without ARMED, custom_mode)`` for a heartbeat in mode ``name``."""

    @abstractmethod
    def decode_mode(self, base_mode: int, custom_mode: int, vehicle_type: int) -> str:
        """The mode name a heartbeat reports (``"Mode(0x...)"`` when it is not known)."""

    @abstractmethod
    def set_mode_command(self, name: str, vehicle_type: int) -> ModeCommand:
        """MAV_CMD_DO_SET_MODE params selecting ``name``."""

    @abstractmethod
    def mode_from_command(self, param1: float, param2: float, param3: float,
                          vehicle_type: int) -> str:
        """The mode name a received MAV_CMD_DO_SET_MODE asks for (raises UnknownModeError)."""

    @abstractmethod
    def mode_name_for(self, intent: FlightIntent, vehicle_type: int) -> str:
        """This firmware's mode for a firmware-neutral intent (raises UnknownModeError)."""

    def mode_before_takeoff(self, vehicle_type: int) -> str | None:
        """The mode to switch to before MAV_CMD_NAV_TAKEOFF, or None if none is needed."""
        return None

    def takeoff_altitude_param_m(self, relative_altitude_m: float,
                                 home_amsl_m: float | None) -> float:
        """MAV_CMD_NAV_TAKEOFF param7 for a climb to ``relative_altitude_m`` above home."""
        return relative_altitude_m

    # --- mission lists -------------------------------------------------------------------

    def has_home_slot(self, mission_type: MissionType) -> bool:
        """Whether seq 0 of this list is the vehicle's home, not one of the user's items."""
        return self.mission_home_at_seq0 and mission_type is MissionType.MISSION

    def to_vehicle_list(self, items: list[MissionItem], mission_type: MissionType,
                        home: MissionItem | None = None) -> list[MissionItem]:
        """The list to send: user items renumbered from 0, behind a home slot if needed.

        ``home`` fills the slot (ArduPilot ignores its contents and keeps its own home,
        but the slot must be there); without one a zero waypoint is used.
        """
        offset = 1 if self.has_home_slot(mission_type) else 0
        out: list[MissionItem] = []
        if offset:
            slot = home or MissionItem(seq=0, command=16, frame=0, mission_type=mission_type)
            out.append(_renumbered(slot, 0, mission_type))
        out.extend(_renumbered(it, i + offset, mission_type) for i, it in enumerate(items))
        return out

    def from_vehicle_list(self, items: list[MissionItem],
                          mission_type: MissionType) -> tuple[list[MissionItem], MissionItem | None]:
        """``(user items renumbered from 0, home item or None)`` from a downloaded list."""
        if self.has_home_slot(mission_type) and items:
            home = items[0]
            return [_renumbered(it, i, mission_type) for i, it in enumerate(items[1:])], home
        return [_renumbered(it, i, mission_type) for i, it in enumerate(items)], None

    def user_seq(self, vehicle_seq: int, mission_type: MissionType = MissionType.MISSION) -> int:
        """A vehicle-side item number (MISSION_CURRENT, MISSION_ITEM_REACHED) as user index."""
        return vehicle_seq - (1 if self.has_home_slot(mission_type) else 0)

    def vehicle_seq(self, user_seq: int, mission_type: MissionType = MissionType.MISSION) -> int:
        """A user item index as the vehicle numbers it."""
        return user_seq + (1 if self.has_home_slot(mission_type) else 0)

    def __repr__(self) -> str:
        return f"<autopilot {self.name}>"


# Plain MAVLink rates: enough for a smooth track and a responsive status line.
COMMON_STREAMS: tuple[StreamRequest, ...] = (
    StreamRequest("GLOBAL_POSITION_INT", 5.0),
    StreamRequest("GPS_RAW_INT", 1.0),
    StreamRequest("SYS_STATUS", 1.0),
    StreamRequest("MISSION_CURRENT", 1.0),
    StreamRequest("VFR_HUD", 2.0),
    StreamRequest("ATTITUDE", 2.0),
    StreamRequest("BATTERY_STATUS", 0.5),
    StreamRequest("EXTENDED_SYS_STATE", 1.0),
    StreamRequest("HOME_POSITION", 0.0, on_request=True),
)


def _renumbered(item: MissionItem, seq: int, mission_type: MissionType) -> MissionItem:
    if item.seq == seq and item.mission_type is mission_type and not item.current:
        return item
    return replace(item, seq=seq, mission_type=mission_type, current=False)
