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

Stock defaults, with the file each comes from, are beside each parameter below
(ArduPilot 4.7: ArduCopter/Parameters.cpp, config.h, libraries/AC_WPNav/AC_WPNav.cpp,
ArduPlane/Parameters.cpp, config.h, libraries/AP_L1_Control, AP_TECS; PX4:
src/modules/mc_pos_control/multicopter_autonomous_params.c, src/modules/navigator).

This table is the one place the simulated airframe's numbers live. A parameter with a
``setting`` is one of the vehicle's airframe settings in the parameter's own unit:
cruise speed (WPNAV_SPEED, AIRSPEED_CRUISE, MPC_XY_CRUISE), climb and descent rates,
takeoff and RTL altitudes, and what the flight model of
:mod:`mavlink_io.sim.kinematics` flies (accelerations, jerk, waypoint and loiter radii,
L1 period and damping, bank limit, landing speed). The first five are seeded from
:class:`~mavlink_io.sim.config.SimVehicleConfig` (its None: the stock value); the
flight model and the vehicle's speeds are built from :meth:`ParamTable.settings`, and a
PARAM_SET of any of them changes the flight from then on (``on_change``). AUTO_OPTIONS
bit 0 lets ArduCopter arm in AUTO (:mod:`mavlink_io.sim.arming`). The others are stored
and read back only.

Example:
    >>> table = ParamTable.for_vehicle("ardupilot", 2, seeds={"cruise_speed_m_s": 8.0})
    >>> table.value("WPNAV_SPEED"), table.value("WPNAV_SPEED_UP"), table.value("AUTO_OPTIONS")
    (800.0, 250.0, 0.0)
    >>> table.settings()["cruise_speed_m_s"]
    8.0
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
    """One parameter: its name, MAV_PARAM_TYPE and stock value (in the parameter's unit).

    ``setting`` names the airframe setting it is (an SI name such as
    ``"cruise_speed_m_s"``, read by :meth:`ParamTable.settings`; None: stored only) and
    ``per_si`` how many of the parameter's units make one SI unit (100 for cm/s).
    """

    name: str
    param_type: int
    default: float
    setting: str | None = None
    per_si: float = 1.0


def _spec(name: str, param_type: int, default: float, setting: str | None = None,
          per_si: float = 1.0) -> ParamSpec:
    return ParamSpec(name, param_type, default, setting, per_si)


# The settings a SimVehicleConfig field seeds (None there: the flavour's stock value).
SEEDED_SETTINGS = ("cruise_speed_m_s", "climb_rate_m_s", "descent_rate_m_s",
                   "takeoff_altitude_m", "rtl_altitude_m")

_ARDUCOPTER = (
    _spec("ARMING_CHECK", INT32, 1),
    _spec("AUTO_OPTIONS", INT32, 0),
    _spec("FENCE_ENABLE", INT8, 0),
    # ArduCopter/Parameters.cpp with ArduCopter/config.h; the types from Parameters.h.
    _spec("LAND_ALT_LOW", INT16, 1000, "land_slow_below_m", 100.0),
    _spec("LAND_SPEED", INT16, 50, "land_speed_m_s", 100.0),
    _spec("RTL_ALT", INT32, 1500, "rtl_altitude_m", 100.0),
    _spec("RTL_LOIT_TIME", INT32, 5000, "rtl_loiter_s", 1000.0),
    # libraries/AC_WPNav/AC_WPNav.cpp (WPNAV_ACCELERATION in AC_WPNav.h).
    _spec("WPNAV_ACCEL", REAL32, 250.0, "accel_m_s2", 100.0),
    _spec("WPNAV_ACCEL_C", REAL32, 0.0, "corner_accel_m_s2", 100.0),  # 0: 2 x WPNAV_ACCEL
    _spec("WPNAV_JERK", REAL32, 1.0, "jerk_m_s3"),
    _spec("WPNAV_RADIUS", REAL32, 200.0, "waypoint_radius_m", 100.0),
    _spec("WPNAV_SPEED", REAL32, 1000.0, "cruise_speed_m_s", 100.0),
    _spec("WPNAV_SPEED_DN", REAL32, 150.0, "descent_rate_m_s", 100.0),
    _spec("WPNAV_SPEED_UP", REAL32, 250.0, "climb_rate_m_s", 100.0),
    _spec("WP_YAW_BEHAVIOR", INT8, 2),
)
_ARDUPLANE = (
    # ArduPlane/Parameters.cpp with ArduPlane/config.h (AIRSPEED_CRUISE is 4.7's name of
    # the old TRIM_ARSPD_CM: Parameters.cpp converts it, convert_centi_parameter).
    _spec("AIRSPEED_CRUISE", REAL32, 12.0, "cruise_speed_m_s"),
    _spec("AIRSPEED_MAX", INT16, 22),
    _spec("AIRSPEED_MIN", INT16, 9),
    _spec("ARMING_CHECK", INT32, 1),
    _spec("FENCE_ENABLE", INT8, 0),
    # libraries/AP_L1_Control/AP_L1_Control.cpp.
    _spec("NAVL1_DAMPING", REAL32, 0.75, "l1_damping"),
    _spec("NAVL1_PERIOD", REAL32, 17.0, "l1_period_s"),
    _spec("ROLL_LIMIT_DEG", REAL32, 45.0, "roll_limit_deg"),
    _spec("RTL_ALTITUDE", REAL32, 100.0, "rtl_altitude_m"),
    _spec("RTL_RADIUS", INT16, 0, "rtl_radius_m"),  # 0: WP_LOITER_RAD
    # libraries/AP_TECS/AP_TECS.cpp: the climb and sink rates TECS flies at.
    _spec("TECS_CLMB_MAX", REAL32, 5.0, "climb_rate_m_s"),
    _spec("TECS_SINK_MAX", REAL32, 5.0, "descent_rate_m_s"),
    _spec("TKOFF_ALT", REAL32, 50.0, "takeoff_altitude_m"),
    _spec("WP_LOITER_RAD", INT16, 60, "loiter_radius_m"),
    _spec("WP_RADIUS", INT16, 90, "waypoint_radius_m"),
)
_PX4_MULTICOPTER = (
    _spec("COM_DISARM_LAND", REAL32, 2.0),
    _spec("MIS_TAKEOFF_ALT", REAL32, 2.5, "takeoff_altitude_m"),
    # src/modules/mc_pos_control/multicopter_autonomous_params.c.
    _spec("MPC_ACC_HOR", REAL32, 3.0, "accel_m_s2"),
    _spec("MPC_JERK_AUTO", REAL32, 4.0, "jerk_m_s3"),
    # src/modules/mc_pos_control: MPC_LAND_SPEED below MPC_LAND_ALT2 (MPC_LAND_ALT1's ramp
    # is left out).
    _spec("MPC_LAND_ALT2", REAL32, 5.0, "land_slow_below_m"),
    _spec("MPC_LAND_SPEED", REAL32, 0.7, "land_speed_m_s"),
    _spec("MPC_XY_CRUISE", REAL32, 5.0, "cruise_speed_m_s"),
    _spec("MPC_XY_TRAJ_P", REAL32, 0.5, "corner_accel_share"),
    _spec("MPC_Z_V_AUTO_DN", REAL32, 1.5, "descent_rate_m_s"),
    _spec("MPC_Z_V_AUTO_UP", REAL32, 3.0, "climb_rate_m_s"),
    # The manual-mode limits: stored only (auto modes fly MPC_Z_V_AUTO_*).
    _spec("MPC_Z_VEL_MAX_DN", REAL32, 1.5),
    _spec("MPC_Z_VEL_MAX_UP", REAL32, 3.0),
    _spec("NAV_ACC_RAD", REAL32, 10.0, "waypoint_radius_m"),
    _spec("NAV_DLL_ACT", INT32, 0),
    _spec("RTL_LAND_DELAY", REAL32, 0.0, "rtl_loiter_s"),  # src/modules/navigator/rtl_params.c
    _spec("RTL_RETURN_ALT", REAL32, 60.0, "rtl_altitude_m"),
)
_PX4_FIXED_WING = (
    _spec("COM_DISARM_LAND", REAL32, 2.0),
    _spec("FW_AIRSPD_TRIM", REAL32, 15.0, "cruise_speed_m_s"),
    _spec("MIS_TAKEOFF_ALT", REAL32, 2.5, "takeoff_altitude_m"),
    # A fixed wing accepts a waypoint at its L1 distance, not NAV_ACC_RAD: stored only.
    _spec("NAV_ACC_RAD", REAL32, 10.0),
    _spec("NAV_DLL_ACT", INT32, 0),
    _spec("NAV_LOITER_RAD", REAL32, 80.0, "loiter_radius_m"),
    _spec("RTL_RETURN_ALT", REAL32, 60.0, "rtl_altitude_m"),
)


def specs_for(autopilot: str, fixed_wing: bool) -> tuple[ParamSpec, ...]:
    """The parameters of a flavour ("ardupilot" or "px4") and airframe."""
    if autopilot == "px4":
        return _PX4_FIXED_WING if fixed_wing else _PX4_MULTICOPTER
    return _ARDUPLANE if fixed_wing else _ARDUCOPTER


def stock_settings(autopilot: str, fixed_wing: bool) -> dict[str, float]:
    """The airframe settings (SI) of the flavour's stock parameters.

    >>> stock_settings("ardupilot", fixed_wing=False)["climb_rate_m_s"]  # WPNAV_SPEED_UP
    2.5
    """
    return {s.setting: _stored(s, s.default) / s.per_si
            for s in specs_for(autopilot, fixed_wing) if s.setting is not None}


def _stored(spec: ParamSpec, value: float) -> float:
    """``value`` as the parameter's type holds it."""
    if spec.param_type == REAL32:
        # The float32 the firmware holds, as the shortest decimal that is that float32
        # (0.7, not 0.699999988: what a ground station shows, and what the model flies).
        single = struct.pack("<f", value)
        for digits in range(6, 10):
            shortest = float(f"{value:.{digits}g}")
            if struct.pack("<f", shortest) == single:
                return shortest
        return struct.unpack("<f", single)[0]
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
    def for_vehicle(cls, autopilot: str, vehicle_type: int, *,
                    seeds: dict[str, float | None] | None = None,
                    overrides: tuple[tuple[str, float], ...] = ()) -> ParamTable:
        """The flavour's table: stock values, then the airframe's ``seeds`` (SI values
        by setting name, see :data:`SEEDED_SETTINGS`; None keeps the stock value), then
        ``overrides`` by parameter name (unknown names are refused with a one-line error)."""
        specs = specs_for(autopilot, vehicle_type in _FIXED_WING_TYPES)
        values: dict[str, float] = {}
        for spec in specs:
            seed = (seeds or {}).get(spec.setting) if spec.setting is not None else None
            if seed is not None:
                values[spec.name] = seed * spec.per_si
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
        """Store ``value`` (cast to the type); the stored value, or None if refused
        (no such name, not finite, or ``on_change`` raised ValueError: unflyable)."""
        spec = self._specs.get(name)
        if spec is None or not math.isfinite(value):
            return None
        stored = _stored(spec, value)
        before = self._values[name]
        self._values[name] = stored
        try:
            self.on_change(name, stored)
        except ValueError:
            # The airframe cannot fly it (a zero speed, say): refused like an unknown name.
            self._values[name] = before
            return None
        return stored

    def airframe_setting(self, name: str) -> tuple[str, float] | None:
        """(SI airframe setting, value in SI) a parameter stands for, if any."""
        spec = self._specs[name]
        if spec.setting is None:
            return None
        return spec.setting, self._values[name] / spec.per_si

    def settings(self) -> dict[str, float]:
        """Every airframe setting the table holds, in SI: what the flight model flies
        (:func:`mavlink_io.sim.kinematics.flight_for`) and the vehicle's speeds and
        altitudes (``SimVehicleConfig.vehicle_params``) are made of."""
        return {spec.setting: self._values[name] / spec.per_si
                for name, spec in self._specs.items() if spec.setting is not None}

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
