"""The CLI's commands: each takes the parsed arguments and returns an exit code."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from fleet.cli import print_json
from fleet.config import FleetConfig, load_fleet
from fleet.console import TerminalConsole
from fleet.errors import LinkFailure, UsageError, attach_summary
from fleet.exit_codes import ExitCode
from fleet.negotiation_inputs import load_survey, starts_from_config
from fleet.planning import (
    negotiate_ground,
    plan_missions,
    plan_summary,
    write_plan_files,
)
from fleet.progress_watch import StallRule
from fleet.recording import Recorder, format_review, open_viewer, read_run
from fleet.run import FleetRun, RunOptions, RunResult
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet, with_free_ports

DEMO_FLEET = Path(__file__).parent / "data" / "demo_fleet.toml"


def _out_folder(config: FleetConfig, out: str | None) -> Path:
    return Path(out) if out is not None else config.output_folder


def _sim_options(args: argparse.Namespace, position_rate_hz: float | None = None) -> SimOptions:
    for name in ("loss", "duplicate", "reorder"):
        value = getattr(args, name, 0.0)
        if not 0.0 <= value < 1.0:
            raise UsageError(f"--{name} must be a fraction in [0, 1), got {value}")
    if not args.time_scale > 0:
        raise UsageError(f"--time-scale must be > 0, got {args.time_scale}")
    return SimOptions(time_scale=args.time_scale, loss_rate=getattr(args, "loss", 0.0),
                      latency_s=getattr(args, "latency", 0.0),
                      duplicate_rate=getattr(args, "duplicate", 0.0),
                      reorder_rate=getattr(args, "reorder", 0.0),
                      bandwidth_bytes_s=getattr(args, "bandwidth", None),
                      seed=getattr(args, "seed", 0), position_rate_hz=position_rate_hz)


def _homes(config: FleetConfig) -> dict[str, tuple[float, float]]:
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    return {n: (p.latitude_deg, p.longitude_deg) for n, p in starts.items()}


# --- fleet sim ---------------------------------------------------------------------------

def cmd_sim(args: argparse.Namespace) -> int:
    config = load_fleet(args.fleet_file)
    fleet = simulated_fleet(config, _homes(config), _sim_options(args))
    with fleet:
        for v, sim in zip(config.vehicles, fleet.vehicles, strict=True):
            print(f"{v.name}: system {sim.system_id} ({v.autopilot}) serving "
                  f"{sim.connection_string}", flush=True)
        print("simulated vehicles running; Ctrl-C to stop", file=sys.stderr, flush=True)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2)
    return ExitCode.OK


# --- fleet plan --------------------------------------------------------------------------

def cmd_plan(args: argparse.Namespace) -> int:
    config = load_fleet(args.fleet_file)
    out = _out_folder(config, args.out)
    console = TerminalConsole(quiet=args.json)
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    if args.live:
        starts.update(_live_starts(config, console))
    out.mkdir(parents=True, exist_ok=True)
    rrd = out / "plan.rrd"
    with Recorder(rrd) as recorder:
        rec = RunRecorder(recorder)
        rec.survey(config, survey, kind="plan")
        names = [v.name for v in config.vehicles]
        if config.negotiation.mode == "onboard":
            console.line("note: `fleet plan` negotiates at the ground station (the same "
                         "agreement as on board for the same seed); use `fleet run` to "
                         "negotiate on board")
        agreement = negotiate_ground(config, survey, starts,
                                     observer=rec.negotiation_observer(names))
        plan = plan_missions(config, survey, agreement, starts)
        rec.plan(config, plan, 0.0)
        files = write_plan_files(config, plan, out)
        summary = plan_summary(plan)
        summary["files"] = [str(f) for f in files] + [str(rrd)]
        rec.summary({k: v for k, v in summary.items() if k != "vehicles"})
    if args.json:
        print_json(summary)
    else:
        _print_plan(summary, console)
    return ExitCode.OK


def _print_plan(summary: dict, console: TerminalConsole) -> None:
    console.line(f"negotiation {summary['outcome']} in {summary['steps']} steps, "
                 f"G/dim(T) {summary['G_over_dim_T']:.4f} (after repair "
                 f"{summary['G_repaired_over_dim_T']:.6f})")
    for v in summary["vehicles"]:
        console.line(f"  {v['name']:>10}: share {v['share']:.3f} (predicted "
                     f"{v['predicted_share']:.3f}, capability {v['capability_share']:.3f}), "
                     f"{v['items']} items, {v['path_length_m']:.0f} m, "
                     f"{v['flight_time_s'] / 60:.1f} min")
    console.line(f"makespan {summary['makespan_s'] / 60:.1f} min")
    for f in summary.get("files", []):
        console.line(f"  wrote {f}")


def _live_starts(config: FleetConfig, console: TerminalConsole) -> dict:
    from mavlink_io.gcs import GroundStation
    from mavlink_io.signing import SigningConfig
    from missions.geodesy import GeoPoint

    key = config.signing_key()
    found = {}
    conns = list(dict.fromkeys(v.connection for v in config.vehicles))
    with GroundStation(conns, signing=SigningConfig(key) if key else None) as gcs:
        for v in config.vehicles:
            try:
                vehicle = gcs.wait_for_vehicle(v.system_id, timeout_s=10.0)
            except Exception as exc:  # noqa: BLE001 - reported as one line below
                raise LinkFailure(f"{v.name}: no heartbeat on {v.connection} ({exc})") from None
            if vehicle.telemetry.wait_for(lambda t: t.position is not None, 10.0):
                p = vehicle.telemetry.position
                assert p is not None  # wait_for saw it, and a position is never unset
                found[v.name] = GeoPoint(p.latitude_deg, p.longitude_deg)
                console.line(f"{v.name}: live position {p.latitude_deg:.6f}, "
                             f"{p.longitude_deg:.6f}")
    return found


# --- fleet run ---------------------------------------------------------------------------

def cmd_run(args: argparse.Namespace) -> int:
    from fleet.vehicle_calls import OnExit

    config = load_fleet(args.fleet_file)
    out = _out_folder(config, args.out)
    if not args.stall_after > 0:
        raise UsageError(f"--stall-after must be > 0 seconds, got {args.stall_after}")
    if args.position_rate is not None and not args.position_rate > 0:
        raise UsageError(f"--position-rate must be > 0 Hz, got {args.position_rate}")
    options = RunOptions(start=args.start, connect_timeout_s=args.connect_timeout,
                         survey_timeout_s=args.survey_timeout, on_exit=OnExit(args.on_exit),
                         stall=StallRule(stall_after_s=args.stall_after),
                         position_rate_hz=args.position_rate)
    console = TerminalConsole(quiet=args.json)
    summary = run_and_record(config, out, options, console, "run")
    code = _run_exit_code(summary)
    summary["exit_code"] = int(code)
    if args.json:
        print_json(summary)
    else:
        _print_run(summary, console)
    return code


def _vehicle_line(v: dict) -> str:
    state = v["state"]
    if state == "left_out":
        return f"left out ({v['left_out']})"
    if state == "not_verified":
        return f"NOT verified: {v['upload_error'] or 'no upload report'}"
    text = f"verified ({v['items']} items, {v['attempts']} attempt(s))"
    if v.get("revision"):
        text += f", mission revision {v['revision']}"
    if state == "done":
        return text + f", done ({v['done']})"
    if v["error"]:
        return text + f", {v['error']}"
    return text + ("" if state == "verified" else f", {state}")


def _print_run(summary: dict, console: TerminalConsole) -> None:
    for v in summary["vehicles"]:
        console.line(f"  {v['name']:>10}: {_vehicle_line(v)}")
    if summary.get("covered_fraction") is not None:
        console.line(f"covered {summary['covered_fraction']:.2%} of the area; "
                     f"{summary['renegotiations']} renegotiation(s)")
    for f in summary.get("files", []):
        console.line(f"  wrote {f}")
    console.line(f"outcome: {summary['outcome']}")
    console.line(f"recording: {summary['recording']} (fleet review {summary['recording']})")


def run_and_record(config: FleetConfig, out: Path, options: RunOptions,
                   console: TerminalConsole, kind: str) -> dict:
    """One recorded run; writes missions (as soon as planned, and after every takeover),
    partition and ``KIND.rrd`` into ``out``. An error that ends the run carries what it
    had done (:func:`fleet.errors.summary_of`)."""
    out.mkdir(parents=True, exist_ok=True)
    rrd = out / f"{kind}.rrd"
    options = replace(options, out_folder=out)
    with Recorder(rrd) as recorder:
        rec = RunRecorder(recorder)
        run = FleetRun(config, rec, console, options)
        try:
            result = run.run()
        except BaseException as exc:
            summary = _run_summary(run.result(), rrd)
            summary["outcome"] = "error"
            with contextlib.suppress(Exception):
                rec.summary(_recorded(summary))
            raise attach_summary(exc, summary) from None
        summary = _run_summary(result, rrd)
        rec.summary(_recorded(summary))
    return summary


def _run_summary(result: RunResult, rrd: Path) -> dict:
    summary = result.summary()
    if result.plan is not None:
        summary["plan"] = plan_summary(result.plan, [r.name for r in result.vehicles.values()
                                                     if r.state.value == "left_out"])
    summary["recording"] = str(rrd)
    return summary


def _recorded(summary: dict) -> dict:
    left_out = [v["name"] for v in summary["vehicles"] if v["state"] == "left_out"]
    return {k: v for k, v in summary.items() if k not in ("vehicles", "plan", "events")} | \
        {"left_out": left_out}


def _run_exit_code(summary: dict) -> ExitCode:
    outcome = summary["outcome"]
    if outcome == "not_verified":
        return ExitCode.UPLOAD
    if outcome in ("timeout", "incomplete"):
        return ExitCode.INCOMPLETE
    return ExitCode.OK


# --- fleet agent -------------------------------------------------------------------------

def cmd_agent(args: argparse.Namespace) -> int:
    from fleet.onboard.agent_process import run_agent

    config = load_fleet(args.fleet_file)
    config.vehicle(args.vehicle)
    out = config.output_folder
    out.mkdir(parents=True, exist_ok=True)
    with Recorder(out / f"agent-{args.vehicle}.rrd") as recorder:
        rec = RunRecorder(recorder)
        survey = load_survey(config, zones_of=[args.vehicle])  # never the others' zones
        rec.survey(config, survey, kind="agent", mode="onboard",
                   private_zones_of=[args.vehicle])
        outcome = run_agent(config, args.vehicle, args.connect, timeout_s=args.timeout,
                            observer_for=rec.negotiation_observer)
        values = outcome.to_dict()
        rec.summary({k: v for k, v in values.items() if isinstance(v, str | int | float | bool)})
    if args.json:
        print_json(values)
    else:
        print(outcome.summary(), flush=True)
    return outcome.exit_code


# --- fleet keys --------------------------------------------------------------------------

def cmd_keys(args: argparse.Namespace) -> int:
    from fleet import keys

    if args.keys_command == "generate":
        path = keys.generate_key_file(Path(args.key_file), force=args.force)
        print(f"wrote a new signing key to {path} (mode 0600); name it in the fleet file's "
              f"[signing] key_file and run: fleet keys provision FLEET.toml", file=sys.stderr)
        return ExitCode.OK
    config = load_fleet(args.fleet_file)
    over = Path(args.over_key) if args.over_key else None
    action = keys.provision if args.keys_command == "provision" else keys.clear
    results = action(config, over_key=over, timeout_s=args.timeout)
    failed = [r for r in results if not r.confirmed]
    if args.json:
        payload: dict[str, object] = {"action": args.keys_command,
                                      "vehicles": [r.to_dict() for r in results]}
        if failed:
            payload |= {"error": f"{len(failed)} of {len(results)} vehicle(s) not confirmed",
                        "exit_code": int(ExitCode.LINK)}
        print_json(payload)
    else:
        for r in results:
            mark = "ok" if r.confirmed else "FAILED"
            print(f"  {r.name:>10}: {mark}: {r.detail}", file=sys.stderr)
    if failed:
        if not args.json:
            print(f"fleet keys: error: {', '.join(r.name for r in failed)} not confirmed; "
                  "see above", file=sys.stderr)
        return ExitCode.LINK
    return ExitCode.OK


# --- fleet review ------------------------------------------------------------------------

def cmd_review(args: argparse.Namespace) -> int:
    """Summarise a recording (text or ``--json``); ``--open`` runs the native viewer on it
    until its window closes, ``--web`` serves it to a browser until Ctrl-C. Both listen on
    127.0.0.1 unless ``--bind`` says otherwise."""
    from fleet.recording import RecordingError
    from fleet.recording.viewer import check_bind, serve_web

    if args.open and args.web:
        raise UsageError("--open and --web exclude each other: --open shows a window here, "
                         "--web serves a browser; pass one")
    bind = getattr(args, "bind", None) or "127.0.0.1"
    if (args.open or args.web) and args.json:
        raise UsageError("--json prints the review for scripts; use it without --open or "
                         "--web")
    try:
        check_bind(bind)
    except RecordingError as error:
        raise UsageError(str(error)) from None
    # A missing or unreadable file is a RecordingError: exit 3, one line.
    review = read_run(args.recording)
    if args.json:
        print_json(json.loads(review.to_json()))
        return ExitCode.OK
    print(format_review(review), flush=True)
    try:
        if args.web:
            return serve_web(review.path, bind=bind)
        if args.open:
            code = open_viewer(review.path, bind=bind)
            return ExitCode.OK if code == 0 else ExitCode.INTERNAL
    except RecordingError as error:
        raise UsageError(str(error)) from None
    return ExitCode.OK


# --- fleet demo --------------------------------------------------------------------------

def cmd_demo(args: argparse.Namespace) -> int:
    started = time.monotonic()
    config = load_fleet(DEMO_FLEET)
    out = Path(args.out)
    config = with_free_ports(config)
    sims = simulated_fleet(config, _homes(config), _sim_options(args))
    console = TerminalConsole(quiet=args.json)
    console.line(f"demo: {len(config.vehicles)} simulated vehicles "
                 f"({', '.join(v.name for v in config.vehicles)}), time scale "
                 f"{args.time_scale:g}x")
    with sims:
        # The simulated vehicles stream as stock firmware does (nothing until asked, for
        # ArduCopter); the run asks for positions at one per simulated second.
        options = RunOptions(start=True, connect_timeout_s=10.0, survey_timeout_s=120.0,
                             lost_after_s=3.0, kind="demo",
                             position_rate_hz=min(50.0, max(5.0, args.time_scale)))
        summary = run_and_record(config, out / "demo-run", options, console, "demo")
    rrd_in_run = Path(summary["recording"])
    final = out / "demo.rrd"
    with contextlib.suppress(FileNotFoundError):
        final.unlink()
    rrd_in_run.replace(final)
    review = read_run(final)
    if args.json:
        data = review.to_json()
        print_json(json.loads(data) if isinstance(data, str) else data)
    else:
        print(format_review(review))
        print(f"\ndemo finished in {time.monotonic() - started:.1f} s; recording: {final} "
              f"(open it with: fleet review {final} --open)")
    return _run_exit_code(summary)


__all__ = ["cmd_agent", "cmd_demo", "cmd_keys", "cmd_plan", "cmd_review", "cmd_run",
           "cmd_sim"]
