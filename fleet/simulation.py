"""The fleet file's vehicles as simulated vehicles on loopback (``fleet sim``, the demo
and the end-to-end tests).

A vehicle's connection string says where the ground station will find it, so the
simulator serves exactly that: ``udpout:127.0.0.1:P`` (the station sends to P) makes the
simulated vehicle bind UDP port P; ``tcp:127.0.0.1:P`` makes it serve TCP on P;
``udpin:127.0.0.1:P`` (the station listens on P) makes it send to P, as SITL does
toward 14550.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from fleet.config import ConfigError, FleetConfig, VehicleConfig
from mavlink_io.links import parse_connection_string
from mavlink_io.sim import SimFleet, SimVehicleConfig, TelemetryRates

_MAV_TYPE_FIXED_WING = 1
_MAV_TYPE_QUADROTOR = 2
_LOOPBACK = {"127.0.0.1", "localhost"}


@dataclass(frozen=True)
class SimOptions:
    """Settings for every simulated vehicle: time scale, faults, signing."""

    time_scale: float = 1.0
    loss_rate: float = 0.0
    latency_s: float = 0.0
    duplicate_rate: float = 0.0
    reorder_rate: float = 0.0
    bandwidth_bytes_s: float | None = None
    seed: int = 0
    home_altitude_amsl_m: float = 600.0
    #: None: each flavour's stock streams (a stock ArduCopter streams nothing until the
    #: ground station asks, as the real one). A rate: the vehicle streams its position at
    #: that rate unasked, for tests faster than real time that want a dense track.
    position_rate_hz: float | None = None


def sim_config_for(vehicle: VehicleConfig, index: int, home_deg: tuple[float, float],
                   options: SimOptions, signing_key: bytes | None,
                   connection: str | None = None) -> SimVehicleConfig:
    """One simulated vehicle serving ``connection`` (default: the vehicle's own)."""
    conn = connection or vehicle.connection
    try:
        parsed = parse_connection_string(conn)
    except ValueError as exc:
        raise ConfigError(f"vehicle {vehicle.name!r}: {exc}") from None
    kind = parsed.kind
    host = parsed.host
    if host not in _LOOPBACK:
        raise ConfigError(f"vehicle {vehicle.name!r}: the simulator only serves loopback "
                          f"addresses; use 127.0.0.1 in {conn!r}")
    udp_port: int | None = None
    tcp_port: int | None = None
    udp_targets: tuple[tuple[str, int], ...] = ()
    if kind == "udpout":
        udp_port = parsed.port
    elif kind in ("tcp",):
        tcp_port = parsed.port
    elif kind == "udpin":
        udp_targets = (("127.0.0.1", int(parsed.port)),)
    else:
        raise ConfigError(f"vehicle {vehicle.name!r}: cannot simulate a vehicle behind "
                          f"{conn!r}; use udpout:, udpin: or tcp: with 127.0.0.1")
    system_id = vehicle.system_id if vehicle.system_id is not None else index + 1
    return SimVehicleConfig(
        system_id=system_id,
        autopilot=vehicle.autopilot,
        vehicle_type=_MAV_TYPE_FIXED_WING if vehicle.min_turn_radius_m > 0 else _MAV_TYPE_QUADROTOR,
        home=(home_deg[0], home_deg[1], options.home_altitude_amsl_m),
        cruise_speed_m_s=vehicle.cruise_speed_m_s,
        battery_endurance_s=vehicle.endurance_s,
        mission_end="land",
        time_scale=options.time_scale,
        udp_port=udp_port,
        tcp_port=tcp_port,
        udp_targets=udp_targets,
        signing_key=signing_key,
        seed=options.seed + index,
        telemetry=None if options.position_rate_hz is None else TelemetryRates(
            global_position_int_hz=options.position_rate_hz,
            vfr_hud_hz=min(options.position_rate_hz, 10.0),
            mission_current_hz=min(options.position_rate_hz, 10.0)),
    )


def simulated_fleet(config: FleetConfig, homes_deg: Mapping[str, tuple[float, float]],
                    options: SimOptions | None = None,
                    connections: Mapping[str, str] | None = None) -> SimFleet:
    """A (not yet started) :class:`SimFleet` of the fleet file's vehicles."""
    options = options or SimOptions()
    configs = [
        sim_config_for(v, i, homes_deg[v.name], options, config.signing_key(),
                       (connections or {}).get(v.name))
        for i, v in enumerate(config.vehicles)
    ]
    fleet = SimFleet(configs)
    for sim in fleet.vehicles:
        sim.faults.set(loss_rate=options.loss_rate, latency_s=options.latency_s,
                       duplicate_rate=options.duplicate_rate, reorder_rate=options.reorder_rate,
                       bandwidth_bytes_s=options.bandwidth_bytes_s)
    return fleet


def with_free_ports(config: FleetConfig) -> FleetConfig:
    """The same fleet with every vehicle on a free loopback UDP port (demo, tests)."""
    import socket

    vehicles = []
    for v in config.vehicles:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        vehicles.append(replace(v, connection=f"udpout:127.0.0.1:{port}"))
    return replace(config, vehicles=tuple(vehicles))
