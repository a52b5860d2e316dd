"""A small, realistic parameter table per flavour and the PARAM protocol's vehicle side.

PARAM_REQUEST_LIST is answered with every PARAM_VALUE (index and count filled in),
PARAM_REQUEST_READ with one (by name, or by index when ``param_index`` >= 0), PARAM_SET
with the value as stored (cast to the parameter's type). A name the vehicle does not
have, or a NaN / infinite value, gets no answer: ArduPilot's GCS_MAVLINK::handle_param_set
(libraries/GCS_MAVLink/GCS_Param.cpp) returns without a word, and a ground station
times out and says so.

ArduPilot sends every value as a float whatever its type; PX4 encodes integer
parameters byte-wise in the float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
src/modules/mavlink/mavlink_parameters.cpp), and reads PARAM_SET the same way.

Stock defaults, with the file each comes from:

- ArduCopter: AUTO_OPTIONS 0 (ArduCopter/Parameters.cpp), WPNAV_SPEED 1000 cm/s,
  WPNAV_RADIUS 200 cm, WPNAV_SPEED_UP 250 cm/s, WPNAV_SPEED_DN 150 cm/s
  (libraries/AC_WPNav/AC_WPNav.cpp), WPNAV_ACCEL 250 cm/s/s (AC_WPNav.h),
  WP_YAW_BEHAVIOR 2 and RTL_ALT 1500 cm (ArduCopter/config.h), FENCE_ENABLE 0
  (libraries/AC_Fence/AC_Fence.cpp), ARMING_CHECK 1 (libraries/AP_Arming/AP_Arming.cpp).
- ArduPlane (ArduPlane/config.h, Parameters.cpp): WP_RADIUS 90 m, WP_LOITER_RAD 60 m,
  AIRSPEED_CRUISE 12 m/s, AIRSPEED_MIN 9 m/s, AIRSPEED_MAX 22 m/s, RTL_ALTITUDE 100 m,
  RTL_RADIUS 0; TKOFF_ALT 50 m (ArduPlane/mode_takeoff.cpp).
- PX4: MPC_XY_CRUISE 5 m/s (src/modules/mc_pos_control), NAV_ACC_RAD 10 m
  (src/modules/navigator/navigator_params.c), MIS_TAKEOFF_ALT 2.5 m
  (src/modules/navigator/mission_params.c), RTL_RETURN_ALT 60 m, NAV_DLL_ACT 0,
  COM_DISARM_LAND 2 s.

Where the simulated airframe has its own value (cruise speed, climb and descent rates,
takeoff and RTL altitudes from :class:`~mavlink_io.sim.config.SimVehicleConfig`), the
table reports that value (the stock one for the default airframe), and setting it
changes the airframe: WPNAV_SPEED / AIRSPEED_CRUISE / MPC_XY_CRUISE set the cruise
speed. AUTO_OPTIONS bit 0 lets ArduCopter arm in AUTO (:mod:`mavlink_io.sim.arming`).
The others are stored and read back only.

Example:
    >>> table = ParamTable.for_vehicle("ardupilot", 2, cruise_speed_m_s=10.0,
    ...     climb_rate_m_s=2.5, descent_rate_m_s=1.5, takeoff_altitude_m=10.0,
    ...     rtl_altitude_m=15.0)
    >>> table.value("WPNAV_SPEED"), table.value("AUTO_OPTIONS")
    (1000.0, 0.0)
    >>> table.set("AUTO_OPTIONS", 1.4)
    1.0
    >>> table.set("NO_SUCH_PARAM", 1.0) is None
    True
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mavlink_io.wire import Message, build_message, const

REAL32 = const("MAV_PARAM_TYPE_REAL32")
INT8 = const("MAV_PARAM_TYPE_INT8")
INT16 = const("MAV_PARAM_TYPE_INT16")
INT32 = const("MAV_PARAM_TYPE_INT32")
_INT_RANGES = {INT8: (-128, 127), INT16: (-32768, 32767), INT32: (-(1 << 31), (1 << 31) - 1)}
_FIXED_WING_TYPES = frozenset({1, 19, 20, 21, 22, 23, 24, 25})


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its name, MAV_PARAM_TYPE and stock value (in the parameter's unit)."""

    name: str
    param_type: int
    default: float
    # What the airframe setting changes when this is set (None: stored only).
    airframe: str | None = None


def _spec(name: str, param_type: int, default: float, airframe: str | None = None) -> ParamSpec:
    return ParamSpec(name, param_type, default, airframe)


_ARDUCOPTER = (
    _spec("ARMING_CHECK", INT32, 1),
    _spec("AUTO_OPTIONS", INT32, 0),
    _spec("FENCE_ENABLE", INT8, 0),
    _spec("RTL_ALT", INT32, 1500, "rtl_altitude_cm"),
    _spec("WPNAV_ACCEL", REAL32, 250.0),
    _spec("WPNAV_RADIUS", REAL32, 200.0),
    _spec("WPNAV_SPEED", REAL32, 1000.0, "cruise_speed_cm_s"),
    _spec("WPNAV_SPEED_DN", REAL32, 150.0, "descent_rate_cm_s"),
    _spec("WPNAV_SPEED_UP", REAL32, 250.0, "climb_rate_cm_s"),
    _spec("WP_YAW_BEHAVIOR", INT8, 2),
)
_ARDUPLANE = (
    _spec("AIRSPEED_CRUISE", REAL32, 12.0, "cruise_speed_m_s"),
    _spec("AIRSPEED_MAX", INT16, 22),
    _spec("AIRSPEED_MIN", INT16, 9),
    _spec("ARMING_CHECK", INT32, 1),
    _spec("FENCE_ENABLE", INT8, 0),
    _spec("RTL_ALTITUDE", REAL32, 100.0, "rtl_altitude_m"),
    _spec("RTL_RADIUS", INT16, 0),
    _spec("TKOFF_ALT", REAL32, 50.0, "takeoff_altitude_m"),
    _spec("WP_LOITER_RAD", INT16, 60),
    _spec("WP_RADIUS", INT16, 90),
)
_PX4_MULTICOPTER = (
    _spec("COM_DISARM_LAND", REAL32, 2.0),
    _spec("MIS_TAKEOFF_ALT", REAL32, 2.5, "takeoff_altitude_m"),
    _spec("MPC_XY_CRUISE", REAL32, 5.0, "cruise_speed_m_s"),
    _spec("MPC_Z_VEL_MAX_DN", REAL32, 1.5, "descent_rate_m_s"),
    _spec("MPC_Z_VEL_MAX_UP", REAL32, 3.0, "climb_rate_m_s"),
    _spec("NAV_ACC_RAD", REAL32, 10.0),
    _spec("NAV_DLL_ACT", INT32, 0),
    _spec("RTL_RETURN_ALT", REAL32, 60.0, "rtl_altitude_m"),
)
_PX4_FIXED_WING = (
    _spec("COM_DISARM_LAND", REAL32, 2.0),
    _spec("FW_AIRSPD_TRIM", REAL32, 15.0, "cruise_speed_m_s"),
    _spec("MIS_TAKEOFF_ALT", REAL32, 2.5, "takeoff_altitude_m"),
    _spec("NAV_ACC_RAD", REAL32, 10.0),
    _spec("NAV_DLL_ACT", INT32, 0),
    _spec("NAV_LOITER_RAD", REAL32, 80.0),
    _spec("RTL_RETURN_ALT", REAL32, 60.0, "rtl_altitude_m"),
)
# The airframe settings, in the unit a parameter names, from SI.
_AIRFRAME_SCALE = {"cruise_speed_cm_s": ("cruise_speed_m_s", 100.0),
                   "climb_rate_cm_s": ("climb_rate_m_s", 100.0),
                   "descent_rate_cm_s": ("descent_rate_m_s", 100.0),
                   "rtl_altitude_cm": ("rtl_altitude_m", 100.0)}


def _stored(spec: ParamSpec, value: float) -> float:
    """``value`` as the parameter's type holds it."""
    if spec.param_type == REAL32:
        return struct.unpack("<f", struct.pack("<f", value))[0]
    low, high = _INT_RANGES[spec.param_type]
    return float(max(low, min(high, round(value))))


class ParamTable:
    """A vehicle's parameters. ``on_change(name, value)`` hears every accepted set."""

    def __init__(self, specs: tuple[ParamSpec, ...], values: dict[str, float],
                 bytewise: bool) -> None:
        self._specs = {s.name: s for s in specs}
        self._order = [s.name for s in specs]
        self._values = {name: _stored(self._specs[name], values.get(name, s.default))
                        for name, s in self._specs.items()}
        self.bytewise = bytewise
        self.on_change: Callable[[str, float], None] = lambda name, value: None

    @classmethod
    def for_vehicle(cls, autopilot: str, vehicle_type: int, *, cruise_speed_m_s: float,
                    climb_rate_m_s: float, descent_rate_m_s: float,
                    takeoff_altitude_m: float, rtl_altitude_m: float,
                    overrides: tuple[tuple[str, float], ...] = ()) -> ParamTable:
        """The flavour's table, with the airframe's own values and then ``overrides``
        (unknown names are refused with a one-line error)."""
        fixed_wing = vehicle_type in _FIXED_WING_TYPES
        if autopilot == "px4":
            specs = _PX4_FIXED_WING if fixed_wing else _PX4_MULTICOPTER
        else:
            specs = _ARDUPLANE if fixed_wing else _ARDUCOPTER
        airframe = {"cruise_speed_m_s": cruise_speed_m_s, "climb_rate_m_s": climb_rate_m_s,
                    "descent_rate_m_s": descent_rate_m_s,
                    "takeoff_altitude_m": takeoff_altitude_m, "rtl_altitude_m": rtl_altitude_m}
        values: dict[str, float] = {}
        for spec in specs:
            if spec.airframe is not None:
                si_name, scale = _AIRFRAME_SCALE.get(spec.airframe, (spec.airframe, 1.0))
                values[spec.name] = airframe[si_name] * scale
        names = {s.name for s in specs}
        for name, value in overrides:
            if name not in names:
                raise ValueError(f"the simulated {autopilot} has no parameter {name!r}; "
                                 f"it has {', '.join(sorted(names))}")
            values[name] = value
        return cls(specs, values, bytewise=autopilot == "px4")

    # --- values -----------------------------------------------------------------------

    def names(self) -> list[str]:
        return list(self._order)

    def value(self, name: str) -> float:
        return self._values[name]

    def set(self, name: str, value: float) -> float | None:
        """Store ``value`` (cast to the type); the stored value, or None if refused."""
        spec = self._specs.get(name)
        if spec is None or not math.isfinite(value):
            return None
        stored = _stored(spec, value)
        self._values[name] = stored
        self.on_change(name, stored)
        return stored

    def airframe_setting(self, name: str) -> tuple[str, float] | None:
        """(SI airframe setting, value in SI) a parameter stands for, if any."""
        spec = self._specs[name]
        if spec.airframe is None:
            return None
        si_name, scale = _AIRFRAME_SCALE.get(spec.airframe, (spec.airframe, 1.0))
        return si_name, self._values[name] / scale

    # --- protocol ---------------------------------------------------------------------

    def handle(self, peer: Any, msg: Message, send: Callable[[Any, Message], None],
               broadcast: Callable[[Message], None]) -> bool:
        """Answer a PARAM_* message; False when it is not one."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            for name in self._order:
                send(peer, self._message(name))
            return True
        if kind == "PARAM_REQUEST_READ":
            if msg.param_index >= 0:
                if msg.param_index < len(self._order):
                    send(peer, self._message(self._order[msg.param_index]))
            elif _name(msg.param_id) in self._values:
                send(peer, self._message(_name(msg.param_id)))
            return True
        if kind == "PARAM_SET":
            name = _name(msg.param_id)
            spec = self._specs.get(name)
            if spec is None:
                return True
            value = self._decode(spec, msg.param_value)
            if self.set(name, value) is not None:
                broadcast(self._message(name))  # every link hears the new value
            return True
        return False

    def _message(self, name: str) -> Message:
        spec = self._specs[name]
        return build_message("PARAM_VALUE", param_id=name.encode("ascii"),
                             param_value=self._encode(spec, self._values[name]),
                             param_type=spec.param_type, param_count=len(self._order),
                             param_index=self._order.index(name))

    def _encode(self, spec: ParamSpec, value: float) -> float:
        if not self.bytewise or spec.param_type == REAL32:
            return value
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]

    def _decode(self, spec: ParamSpec, wire_value: float) -> float:
        if not self.bytewise or spec.param_type == REAL32:
            return wire_value
        return float(struct.unpack("<i", struct.pack("<f", wire_value))[0])


def _name(param_id: str | bytes) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", "replace")
    return param_id.rstrip("\x00")
