"""The ``fleet`` command line: sim, plan, run, agent, review, demo.

Exit codes scripts can rely on (also in ``fleet --help``):

====  ================================================================
0     success
1     unexpected internal error (a bug: please report it)
2     bad command line (argparse)
3     configuration error (fleet file, area or zone files, key file)
4     link failure (no vehicle reachable, bad connection string)
5     negotiation or planning failure
6     upload failure (a mission could not be uploaded and verified)
7     the survey did not complete (a vehicle lost, area not covered)
130   interrupted (Ctrl-C)
====  ================================================================
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_USAGE = 2
EXIT_CONFIG = 3
EXIT_LINK = 4
EXIT_NEGOTIATION = 5
EXIT_UPLOAD = 6
EXIT_INCOMPLETE = 7
EXIT_INTERRUPTED = 130

_EPILOG = """\
exit codes: 0 ok, 1 internal error, 2 bad command line, 3 configuration error,
4 link failure, 5 negotiation/planning failure, 6 upload failure,
7 survey incomplete, 130 interrupted.

Try it: fleet demo"""


class CliError(Exception):
    """An error with its exit code; printed as one line."""

    def __init__(self, code: int, message: str) -> None:
        super().__init__(message)
        self.code = code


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
        "agent": commands.cmd_agent, "review": commands.cmd_review, "demo": commands.cmd_demo,
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_OK
    try:
        return _handlers()[args.command](args)
    except CliError as exc:
        print(f"fleet {args.command}: error: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print(f"fleet {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - last resort: one line, not a traceback
        from fleet.errors import exit_code_for

        code = exit_code_for(exc)
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if code == EXIT_INTERNAL:
            message = f"internal error ({type(exc).__name__}: {message}); please report it"
        print(f"fleet {args.command}: error: {message}", file=sys.stderr)
        return code


def print_json(value: object) -> None:
    print(json.dumps(value, indent=2, sort_keys=False, default=str))


if __name__ == "__main__":
    sys.exit(main())
