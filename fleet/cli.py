"""The ``fleet`` command line: sim, plan, run, agent, keys, review, demo.

Exit codes scripts can rely on are :class:`fleet.exit_codes.ExitCode` (also in
``fleet --help``), the same for every command and for ``fleet agent``. With ``--json``
a command prints exactly one JSON object on stdout, failures included (``error`` and
``exit_code`` set).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import textwrap
from collections.abc import Callable, Sequence
from types import FrameType

from fleet.error_codes import error_line, exit_code_for
from fleet.errors import summary_of
from fleet.exit_codes import ExitCode, epilog_line

_EPILOG = textwrap.fill(f"exit codes: {epilog_line()}.", width=78) + "\n\nTry it: fleet demo"


def _add_sim_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("simulated vehicles")
    g.add_argument("--time-scale", type=float, default=1.0, metavar="X",
                   help="fly X times faster than real time (default 1)")
    g.add_argument("--loss", type=float, default=0.0, metavar="FRACTION",
                   help="packet loss each way, e.g. 0.1")
    g.add_argument("--latency", type=float, default=0.0, metavar="S", help="one-way latency (s)")
    g.add_argument("--duplicate", type=float, default=0.0, metavar="FRACTION",
                   help="duplicated packets")
    g.add_argument("--reorder", type=float, default=0.0, metavar="FRACTION",
                   help="reordered packets")
    g.add_argument("--bandwidth", type=float, default=None, metavar="BYTES_S",
                   help="link bandwidth cap, e.g. 5760 for a 57600-baud radio")
    g.add_argument("--seed", type=int, default=0, help="fault and simulation seed")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fleet",
        description="fleet-bridge: heterogeneous MAVLink vehicles negotiate how to split a "
        "survey area, get a lawnmower mission each, upload, fly and record it.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def command(name: str, help_text: str, example: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help_text, description=help_text,
                              epilog=f"example:\n  {example}\n\n{_EPILOG.split('Try')[0]}",
                              formatter_class=argparse.RawDescriptionHelpFormatter)

    p = command("sim", "start the fleet's vehicles as simulated vehicles on loopback",
                "fleet sim fleet.toml --time-scale 20 --loss 0.05")
    p.add_argument("fleet_file", metavar="FLEET.toml")
    _add_sim_options(p)
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds (default: run until interrupted)")

    p = command("plan", "negotiate and write each vehicle's mission, without flying",
                "fleet plan fleet.toml --out plans/")
    p.add_argument("fleet_file", metavar="FLEET.toml")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default: the fleet file's [output] folder)")
    p.add_argument("--live", action="store_true",
                   help="take start positions from the live vehicles instead of the file")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")

    p = command("run", "connect, negotiate, upload and verify every mission (and fly it)",
                "fleet run fleet.toml --start")
    p.add_argument("fleet_file", metavar="FLEET.toml")
    p.add_argument("--start", action="store_true",
                   help="arm, start and follow the survey to the end")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder")
    p.add_argument("--connect-timeout", type=float, default=15.0, metavar="S",
                   help="how long to wait for each vehicle's heartbeat and position")
    p.add_argument("--survey-timeout", type=float, default=3600.0, metavar="S",
                   help="give up following the survey after S seconds")
    p.add_argument("--on-exit", choices=("rtl", "hold", "land", "none"), default="rtl",
                   help="what a run that gives up (timeout, Ctrl-C, SIGTERM, error) does with "
                   "each vehicle still in the air (default rtl)")
    p.add_argument("--position-rate", type=float, default=None, metavar="HZ",
                   help="position messages per second asked of each vehicle (default 5; "
                   "raise it for simulated vehicles run faster than real time)")
    p.add_argument("--stall-after", type=float, default=30.0, metavar="S",
                   help="a vehicle whose current item has not changed for S seconds while it "
                   "flies away from it is stalled: sent to hold, then RTL (default 30)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")

    p = command("agent", "run one vehicle's side of the negotiation (companion computer)",
                "fleet agent --connect udpout:127.0.0.1:14571 --vehicle hexa fleet.toml")
    p.add_argument("fleet_file", metavar="FLEET.toml")
    p.add_argument("--connect", required=True, metavar="CONN",
                   help="the vehicle's link, e.g. udpout:127.0.0.1:14571 or /dev/ttyAMA0,921600")
    p.add_argument("--vehicle", required=True, metavar="NAME", help="which vehicle this is")
    p.add_argument("--timeout", type=float, default=120.0, metavar="S",
                   help="give up if no negotiation completes within S seconds")
    p.add_argument("--json", action="store_true", help="print the outcome as JSON")

    p = command("keys", "make a MAVLink signing key, give it to every vehicle, or clear it",
                "fleet keys generate fleet.key && fleet keys provision fleet.toml")
    keys = p.add_subparsers(dest="keys_command", metavar="ACTION", required=True)
    k = keys.add_parser("generate", help="write a new random 32-byte key (hex, mode 0600)")
    k.add_argument("key_file", metavar="FILE")
    k.add_argument("--force", action="store_true", help="replace an existing key file")
    for name, text in (("provision", "send the fleet file's [signing] key to every vehicle "
                        "(SETUP_SIGNING) and confirm it then signs"),
                       ("clear", "turn signing off on every vehicle")):
        k = keys.add_parser(name, help=text)
        k.add_argument("fleet_file", metavar="FLEET.toml")
        k.add_argument("--over-key", default=None, metavar="FILE",
                       help="the key the vehicles hold now, to send it over a signed link "
                       "(clear: default the fleet file's key)")
        k.add_argument("--timeout", type=float, default=10.0, metavar="S",
                       help="how long to wait for each vehicle")
        k.add_argument("--json", action="store_true", help="print the result as one JSON object")

    p = command("review", "summarise a recorded run (.rrd)", "fleet review demo.rrd --json")
    p.add_argument("recording", metavar="RUN.rrd")
    p.add_argument("--open", action="store_true", help="open the Rerun viewer on it")
    p.add_argument("--web", action="store_true",
                   help="serve the Rerun web viewer on it until Ctrl-C; prints the address")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                   help="address the viewer listens on (default 127.0.0.1: this machine only)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")

    p = command("demo", "three different simulated vehicles survey a sample field, end to end",
                "fleet demo --out /tmp/demo")
    p.add_argument("--out", default=".", metavar="DIR",
                   help="where demo.rrd and the mission files go (default: here)")
    p.add_argument("--time-scale", type=float, default=25.0, metavar="X",
                   help="simulation speed-up (default 25)")
    p.add_argument("--json", action="store_true", help="print the review as JSON")
    return parser


def _handlers() -> dict[str, Callable[[argparse.Namespace], int]]:
    from fleet import commands

    return {
        "sim": commands.cmd_sim, "plan": commands.cmd_plan, "run": commands.cmd_run,
        "agent": commands.cmd_agent, "keys": commands.cmd_keys, "review": commands.cmd_review,
        "demo": commands.cmd_demo,
    }


def _sigterm_as_interrupt(signum: int, frame: FrameType | None) -> None:
    """SIGTERM ends a command as Ctrl-C does, so a run still sends its vehicles home."""
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return ExitCode.OK
    previous = signal.signal(signal.SIGTERM, _sigterm_as_interrupt)
    try:
        return int(_handlers()[args.command](args))
    except BaseException as exc:  # noqa: BLE001 - every ending becomes one line and a code
        if isinstance(exc, SystemExit):
            raise
        return _report(args, exc)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _report(args: argparse.Namespace, exc: BaseException) -> int:
    """One line on stderr (and, with ``--json``, one object on stdout); the exit code."""
    code = exit_code_for(exc)
    line = error_line(exc)
    print(f"fleet {args.command}: error: {line}", file=sys.stderr)
    if getattr(args, "json", False):
        payload: dict[str, object] = dict(summary_of(exc) or {})
        payload.update({"error": line, "exit_code": int(code)})
        print_json(payload)
    return int(code)


def print_json(value: object) -> None:
    print(json.dumps(value, indent=2, sort_keys=False, default=str))


if __name__ == "__main__":
    sys.exit(main())
