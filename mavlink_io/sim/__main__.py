"""Run simulated vehicles until stdin closes or Ctrl-C: ``python -m mavlink_io.sim``.

Prints the connection strings (one JSON line with ``--json``), e.g.::

    $ python -m mavlink_io.sim --count 2 --autopilot ardupilot,px4 --time-scale 10
    vehicle 1 (ardupilot): udpout:127.0.0.1:40211
    vehicle 2 (px4): udpout:127.0.0.1:51877
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from typing import TypedDict

from mavlink_io.sim.config import DEFAULT_HOME, SimConfigError, SimVehicleConfig, TelemetryRates
from mavlink_io.sim.fleet import SimFleet
from mavlink_io.types import MavlinkIoError


class _FixTiming(TypedDict, total=False):
    """The GPS-fix timings given on the command line (the others keep their defaults)."""

    gps_fix_after_s: float
    arming_delay_after_fix_s: float


def _home(text: str) -> tuple[float, float, float]:
    try:
        lat, lon, alt = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"home must be LAT,LON,ALT in degrees and metres, got {text!r}") from None
    return lat, lon, alt


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        if not sep or not name:
            raise ValueError
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"a parameter is NAME=VALUE, e.g. AUTO_OPTIONS=1, got {text!r}") from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mavlink_io.sim",
                                     description="Simulated MAVLink vehicles on loopback.")
    parser.add_argument("--count", type=int, default=1, help="number of vehicles")
    parser.add_argument("--first-system-id", type=int, default=1)
    parser.add_argument("--autopilot", default="ardupilot",
                        help="ardupilot, px4, or a comma list cycled over the vehicles")
    parser.add_argument("--time-scale", type=float, default=1.0)
    parser.add_argument("--home", type=_home, default=DEFAULT_HOME, help="LAT,LON,ALT")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--port", type=int, default=0,
                        help="UDP port of the first vehicle, the next ones count up (0: any)")
    parser.add_argument("--tcp", action="store_true", help="also serve TCP on any free port")
    parser.add_argument("--shared-port", type=int, default=None,
                        help="one UDP port reaching every vehicle (0: any free port)")
    parser.add_argument("--quiet-telemetry", action="store_true",
                        help="heartbeats only (the same as --streams quiet)")
    parser.add_argument("--streams", choices=("stock", "all", "quiet"), default="stock",
                        help="stock: what the firmware streams unasked (ArduCopter: heartbeats "
                             "until a ground station asks); all: every stream, as a port with "
                             "its stream rates set; quiet: heartbeats only")
    parser.add_argument("--gps-fix-after-s", type=float, default=None,
                        help="seconds after boot before the GPS has its 3D fix")
    parser.add_argument("--arming-delay-after-fix-s", type=float, default=None,
                        help="seconds after the fix before arming is accepted "
                             "(default: the autopilot's; PX4 1 s, ArduPilot 0)")
    parser.add_argument("--param", action="append", default=[], type=_param,
                        metavar="NAME=VALUE", help="a stock parameter changed, e.g. AUTO_OPTIONS=1")
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args(argv)
    streams = "quiet" if args.quiet_telemetry else args.streams
    rates = {"stock": None, "all": TelemetryRates(), "quiet": TelemetryRates.quiet()}[streams]
    fix: _FixTiming = {}
    if args.gps_fix_after_s is not None:
        fix["gps_fix_after_s"] = args.gps_fix_after_s
    if args.arming_delay_after_fix_s is not None:
        fix["arming_delay_after_fix_s"] = args.arming_delay_after_fix_s
    autopilots = [a.strip() for a in args.autopilot.split(",")]
    try:
        base = SimVehicleConfig(
            autopilot=autopilots[0], time_scale=args.time_scale, home=args.home, seed=args.seed,
            tcp_port=0 if args.tcp else None, telemetry=rates, parameters=tuple(args.param),
            **fix)
        fleet = SimFleet.spawn(args.count, base, first_system_id=args.first_system_id,
                               autopilots=autopilots,
                               shared_udp_port=args.shared_port)
        if args.port:
            fleet = SimFleet([v.config.with_changes(udp_port=args.port + i)
                              for i, v in enumerate(fleet.vehicles)],
                             shared_udp_port=args.shared_port)
        fleet.start()
    except (MavlinkIoError, SimConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        if args.json:
            print(json.dumps({
                "vehicles": fleet.connection_strings,
                "tcp": {v.system_id: v.tcp_connection_string for v in fleet
                        if v.tcp_connection_string},
                "shared": fleet.shared_connection_string,
            }), flush=True)
        else:
            for v in fleet:
                print(f"vehicle {v.system_id} ({v.autopilot.name}): {v.connection_string}",
                      flush=True)
            if fleet.shared_connection_string:
                print(f"all vehicles: {fleet.shared_connection_string}", flush=True)
        # Stop when stdin closes (the parent process went away) or on a signal.
        def stop_at_end_of_stdin() -> None:
            sys.stdin.read()
            stop.set()

        watcher = threading.Thread(target=stop_at_end_of_stdin, daemon=True)
        watcher.start()
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        fleet.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
