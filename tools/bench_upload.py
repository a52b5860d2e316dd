"""Mission upload benchmarks (issue 4, section 6), each printed beside its reference.

1. 500 items over UDP loopback: our client uploading to a MAVSDK autopilot
   (mission_raw_server), beside MAVSDK's own ground station (mission_raw) uploading the
   same items to our simulated vehicle and to a MAVSDK autopilot. Median of ``--runs``.
   Upload time = MISSION_COUNT out to the final MISSION_ACK in, on both sides.
2. 8 vehicles x 500 items at once, against 1 vehicle, verified uploads (read back and
   compared). Run on a link with ``--latency-ms`` each way (a telemetry link is never
   loopback-fast, and on loopback both sides are CPU-bound Python in one process, so the
   figure would measure the GIL), and also on loopback for reference.
3. 20 % loss in both directions: verified uploads over ``--loss-tries`` tries, median
   time, against the loss-free verified time.
4. A 57600-baud radio (the simulator's bandwidth cap, both ways): verified upload time
   against the time the bytes exchanged (counted on our link) need at 5760 bytes/s.

Usage::

    python tools/bench_upload.py            # a table
    python tools/bench_upload.py --json     # one JSON object (keys in the issue)
    python tools/bench_upload.py --quick    # fewer runs and items, for a smoke test
    python tools/bench_upload.py --sections 3   # only the 20 % loss figure
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from collections.abc import Callable
from contextlib import ExitStack

from mavlink_io.gcs import GroundStation
from mavlink_io.sim import RADIO_57600_BYTES_S, SimVehicle, SimVehicleConfig, TelemetryRates
from mavlink_io.types import MissionError, MissionItem

HOME = (47.397742, 8.545594, 488.0)


def survey_items(n: int) -> list[MissionItem]:
    """A takeoff and ``n - 1`` lawnmower waypoints next to HOME (10 m spacing)."""
    lat0, lon0 = round(HOME[0] * 1e7), round(HOME[1] * 1e7)
    items = [MissionItem(seq=0, command=22, altitude_m=30.0)]
    for i in range(1, n):
        row, col = divmod(i, 20)
        col = col if row % 2 == 0 else 19 - col
        items.append(MissionItem(seq=i, command=16, latitude_e7=lat0 + 900 * row,
                                 longitude_e7=lon0 + 900 * col, altitude_m=30.0))
    return items


def quiet_sim(system_id: int = 1, autopilot: str = "px4", **changes: object) -> SimVehicle:
    # Heartbeat only; the ground stations below are made with request_telemetry=False so
    # that they do not ask it to stream (the figures time the transfer alone).
    cfg = SimVehicleConfig(system_id=system_id, autopilot=autopilot, home=HOME,
                           telemetry=TelemetryRates.quiet(), **changes)
    return SimVehicle(cfg).start()


# --- MAVSDK (imported lazily: only this section needs it) ----------------------------------


def _mavsdk():
    import mavsdk

    mavsdk.log_subscribe(lambda level, _m, _f, _l: level < mavsdk.LogLevel.WARN)
    return mavsdk


def _mavsdk_items(items: list[MissionItem]):
    from mavsdk.plugins.mission_raw.mission_raw import MissionItem as RawItem

    return [RawItem(seq=it.seq, frame=it.frame, command=it.command, current=int(it.seq == 0),
                    autocontinue=int(it.autocontinue), param1=it.param1, param2=it.param2,
                    param3=it.param3, param4=it.param4, x=it.latitude_e7, y=it.longitude_e7,
                    z=it.altitude_m, mission_type=0) for it in items]


def mavsdk_gcs_uploads(url: str, items: list[MissionItem], runs: int) -> list[float]:
    """MAVSDK's ground station (mission_raw) uploading ``items`` to the vehicle at ``url``."""
    m = _mavsdk()
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw

    gcs = m.Mavsdk(m.Configuration.create_with_component_type(m.ComponentType.GROUND_STATION))
    try:
        gcs.add_any_connection(url)
        system = gcs.first_autopilot(10.0)
        if system is None:
            raise RuntimeError(f"MAVSDK found no autopilot at {url}")
        plugin = MissionRaw(system)
        raw = _mavsdk_items(items)
        times = []
        for _ in range(runs):
            t0 = time.perf_counter()
            plugin.upload_mission(raw)
            times.append(time.perf_counter() - t0)
        return times
    finally:
        gcs.destroy()


class MavsdkAutopilot:
    """A MAVSDK autopilot with its mission_raw_server, talking to ``url``."""

    def __init__(self, url: str, system_id: int = 1) -> None:
        m = _mavsdk()
        from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer

        self._cfg = m.Configuration.create_with_component_type(m.ComponentType.AUTOPILOT)
        self._cfg.system_id = system_id
        self.mavsdk = m.Mavsdk(self._cfg)
        self.mavsdk.add_any_connection(url)
        self.server = MissionRawServer(self.mavsdk.server_component())
        self.received = 0
        self.server.subscribe_incoming_mission(self._got)

    def _got(self, *_args: object) -> None:
        self.received += 1

    def close(self) -> None:
        self.mavsdk.destroy()
        self._cfg.destroy()


def ours_to_mavsdk(items: list[MissionItem], runs: int) -> list[float]:
    with GroundStation("udpin:127.0.0.1:0", request_telemetry=False) as gcs:
        autopilot = MavsdkAutopilot(f"udpout://127.0.0.1:{gcs.links[0].local_port}")
        try:
            vehicle = gcs.wait_for_vehicle(1, timeout_s=10)
            return [vehicle.mission.upload(items, verify=False).upload_s for _ in range(runs)]
        finally:
            autopilot.close()


def mavsdk_to_mavsdk(items: list[MissionItem], runs: int) -> list[float]:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    autopilot = MavsdkAutopilot(f"udpin://127.0.0.1:{port}")
    try:
        return mavsdk_gcs_uploads(f"udpout://127.0.0.1:{port}", items, runs)
    finally:
        autopilot.close()


def mavsdk_to_sim(items: list[MissionItem], runs: int) -> list[float]:
    sim = quiet_sim()
    try:
        return mavsdk_gcs_uploads(f"udpout://127.0.0.1:{sim.udp_port}", items, runs)
    finally:
        sim.close()


# --- our client against the simulator -------------------------------------------------------


def verified_uploads(count: int, items: list[MissionItem], runs: int,
                     latency_s: float = 0.0) -> list[float]:
    """Wall time until ``count`` vehicles (one link each) all hold verified uploads."""
    times = []
    with ExitStack() as stack:
        sims = [quiet_sim(system_id=i + 1, autopilot=("px4", "ardupilot")[i % 2])
                for i in range(count)]
        for sim in sims:
            stack.callback(sim.close)
            if latency_s:
                sim.faults.set(latency_s=latency_s)
        gcs = stack.enter_context(GroundStation([s.connection_string for s in sims],
                                                       request_telemetry=False))
        gcs.wait_for_vehicles(count, timeout_s=10)
        plans = {s.system_id: items for s in sims}
        for _ in range(runs):
            t0 = time.perf_counter()
            results = gcs.upload_missions(plans)
            elapsed = time.perf_counter() - t0
            failed = [r for r in results.values() if isinstance(r, MissionError)]
            if failed:
                raise RuntimeError(f"{len(failed)} of {count} uploads failed: {failed[0]}")
            times.append(elapsed)
    return times


def lossy_uploads(items: list[MissionItem], tries: int, loss_rate: float) -> tuple[int, list[float]]:
    """``tries`` verified uploads at ``loss_rate`` both ways: (verified count, times of those)."""
    sim = quiet_sim(seed=20)
    verified, times = 0, []
    try:
        with GroundStation(sim.connection_string, request_telemetry=False) as gcs:
            vehicle = gcs.wait_for_vehicle(1, timeout_s=10)
            sim.faults.set(loss_rate=loss_rate)
            for _ in range(tries):
                t0 = time.perf_counter()
                try:
                    report = vehicle.mission.upload(items)
                except MissionError as exc:
                    print(f"  loss try failed: {exc}", file=sys.stderr)
                    continue
                if report.verified:
                    verified += 1
                    times.append(time.perf_counter() - t0)
    finally:
        sim.close()
    return verified, times


def radio_upload(items: list[MissionItem]) -> tuple[float, float, int]:
    """(verified upload time, time the bytes need at 57600 baud, bytes) over a radio cap."""
    sim = quiet_sim()
    try:
        with GroundStation(sim.connection_string, request_telemetry=False) as gcs:
            vehicle = gcs.wait_for_vehicle(1, timeout_s=10)
            sim.faults.set(bandwidth_bytes_s=RADIO_57600_BYTES_S)
            time.sleep(1.5)  # let frames queued before the cap drain
            link = gcs.links[0]
            before = link.stats
            t0 = time.perf_counter()
            vehicle.mission.upload(items)
            elapsed = time.perf_counter() - t0
            after = link.stats
    finally:
        sim.close()
    moved = (after.bytes_in - before.bytes_in) + (after.bytes_out - before.bytes_out)
    return elapsed, moved / RADIO_57600_BYTES_S, moved


# --- the report -----------------------------------------------------------------------------


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def run(args: argparse.Namespace, say: Callable[[str], None]) -> dict[str, object]:
    items = survey_items(args.items)
    out: dict[str, object] = {"items": args.items, "runs": args.runs}

    if 1 in args.sections:
        out |= _section_loopback(args, items, say)
    if 2 in args.sections:
        out |= _section_concurrency(args, items, say)
    if 3 in args.sections:
        out |= _section_loss(args, items, say)
    if 4 in args.sections:
        out |= _section_radio(args, say)
    return out


def _section_loopback(args: argparse.Namespace, items: list[MissionItem],
                      say: Callable[[str], None]) -> dict[str, object]:
    out: dict[str, object] = {}
    say(f"1. {args.items} items over UDP loopback, median of {args.runs}")
    ours = ours_to_mavsdk(items, args.runs)
    theirs = mavsdk_to_sim(items, args.runs)
    theirs_ref = mavsdk_to_mavsdk(items, args.runs)
    out |= {"ours_500_s": _median(ours), "mavsdk_500_s": _median(theirs),
            "mavsdk_to_mavsdk_500_s": _median(theirs_ref)}
    say(f"   ours -> MAVSDK autopilot        {_median(ours):8.3f} s")
    say(f"   MAVSDK GCS -> our simulator     {_median(theirs):8.3f} s")
    say(f"   MAVSDK GCS -> MAVSDK autopilot  {_median(theirs_ref):8.3f} s   (floor: ours <= MAVSDK)")
    return out


def _section_concurrency(args: argparse.Namespace, items: list[MissionItem],
                         say: Callable[[str], None]) -> dict[str, object]:
    out: dict[str, object] = {}
    latency_s = args.latency_ms / 1000.0
    say(f"2. verified uploads, 1 vs 8 vehicles, {args.latency_ms:g} ms each way, "
        f"median of {args.concurrency_runs}")
    single = verified_uploads(1, items, args.concurrency_runs, latency_s)
    eight = verified_uploads(8, items, args.concurrency_runs, latency_s)
    single_lo = verified_uploads(1, items, args.concurrency_runs)
    eight_lo = verified_uploads(8, items, args.concurrency_runs)
    out |= {"single_vehicle_s": _median(single), "eight_vehicles_s": _median(eight),
            "link_latency_ms": args.latency_ms, "single_vehicle_loopback_s": _median(single_lo),
            "eight_vehicles_loopback_s": _median(eight_lo)}
    say(f"   1 vehicle {_median(single):7.3f} s   8 vehicles {_median(eight):7.3f} s   "
        f"ratio {_median(eight) / _median(single):5.2f}   (limit 1.5)")
    say(f"   loopback: 1 vehicle {_median(single_lo):7.3f} s   8 vehicles "
        f"{_median(eight_lo):7.3f} s   ratio {_median(eight_lo) / _median(single_lo):5.2f}")

    return out


def _section_loss(args: argparse.Namespace, items: list[MissionItem],
                  say: Callable[[str], None]) -> dict[str, object]:
    out: dict[str, object] = {}
    say(f"3. 20 % loss both ways, {args.loss_tries} verified uploads")
    clean = verified_uploads(1, items, args.concurrency_runs)
    ok, lossy = lossy_uploads(items, args.loss_tries, 0.2)
    out |= {"loss20_verified": ok, "loss20_tries": args.loss_tries,
            "loss20_median_s": _median(lossy), "loss_free_s": _median(clean)}
    say(f"   verified {ok}/{args.loss_tries}   median {_median(lossy):7.3f} s   loss-free "
        f"{_median(clean):7.3f} s   ratio {_median(lossy) / _median(clean):5.2f}   (limit 5)")

    return out


def _section_radio(args: argparse.Namespace, say: Callable[[str], None]) -> dict[str, object]:
    out: dict[str, object] = {}
    say("4. 57600-baud radio (simulator bandwidth cap, both ways), one verified upload")
    radio_s, bound_s, moved = radio_upload(survey_items(args.radio_items))
    out |= {"radio_s": radio_s, "radio_bytes_bound_s": bound_s, "radio_bytes": moved,
            "radio_items": args.radio_items}
    say(f"   {radio_s:7.2f} s for {moved} bytes that need {bound_s:7.2f} s at 5760 B/s   "
        f"ratio {radio_s / bound_s:5.2f}   (limit 1.3)")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true", help="print one JSON object only")
    p.add_argument("--runs", type=int, default=7, help="runs per figure in section 1")
    p.add_argument("--concurrency-runs", type=int, default=3)
    p.add_argument("--items", type=int, default=500)
    p.add_argument("--radio-items", type=int, default=500)
    p.add_argument("--loss-tries", type=int, default=20)
    p.add_argument("--latency-ms", type=float, default=2.0,
                   help="one-way link latency for the 1-vs-8 comparison")
    p.add_argument("--quick", action="store_true", help="3 runs, 100 items, 3 loss tries")
    p.add_argument("--sections", default="1,2,3,4",
                   help="which sections to run, e.g. '3' or '1,3' (default: all)")
    args = p.parse_args(argv)
    wanted = args.sections
    try:
        args.sections = {int(x) for x in wanted.split(",") if x.strip()}
    except ValueError:
        args.sections = set()
    if not args.sections or not args.sections <= {1, 2, 3, 4}:
        p.error(f"--sections takes numbers 1-4 separated by commas, got {wanted!r}")
    if args.quick:
        args.runs, args.concurrency_runs, args.items = 3, 1, 100
        args.radio_items, args.loss_tries = 50, 3
    if min(args.runs, args.concurrency_runs, args.items, args.radio_items, args.loss_tries) < 1:
        p.error("counts must be >= 1")
    say = (lambda _s: None) if args.json else print
    out = run(args, say)
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    threading.current_thread().name = "bench"
    sys.exit(main())
