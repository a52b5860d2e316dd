"""Benchmark: the negotiated fleet plan against the references (issue 5 §6).

A heterogeneous team of 4 (speeds 6–12 m/s, swaths 30–45 m, endurances 25–40 min, one
private no-fly zone) surveys a 1.02 km² L-shaped field. Printed side by side:

* the makespan (time until the last vehicle is done) of the negotiated plan, from the
  missions' own flight-time estimates and from simulated flights;
* (a) the oracle: the centralised min-makespan division over the same partition family
  and time model (``negotiation.division.recursive.oracle_divide``), planned with the
  same lawnmower pipeline;
* (b) Mission Planner's way: one survey grid of the whole field at the narrowest swath,
  its waypoints split evenly and in order among the vehicles;
* the covered fraction of the field by the simulated flown tracks, metres flown by a
  vehicle inside its own no-fly zone, and the time from the start of `fleet run` to all
  missions verified on 8 simulated vehicles;
* ``hundred_vehicles_verified_s``: `fleet sim` with 100 vehicles in its own process and
  `fleet run` against them, from the start of the run to every mission verified
  (connect, negotiate, plan, upload, read back), with that plan's makespan beside the
  oracle's (null, with ``hundred_vehicles.error``, when not every mission was verified).

Run: ``python tools/bench_fleet.py`` (``--json`` for one JSON object, ``--no-flight`` to
skip the simulated flights, ``--no-hundred`` to skip the 100 vehicles).
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import shapely
from shapely.geometry import LineString, Polygon

from fleet.config import FleetConfig, load_fleet
from fleet.coverage import covered_fraction, footprint
from fleet.errors import LinkFailure, UploadFailure
from fleet.negotiation_inputs import load_survey, starts_from_config, swath_for
from fleet.planning import (
    negotiate_ground,
    plan_missions,
)
from fleet.run import FleetRun, RunOptions
from fleet.run_recorder import RunRecorder
from fleet.simulation import SimOptions, simulated_fleet, with_free_ports
from fleet.vehicle_state import VehicleState
from missions.coverage.pipeline import plan_survey
from missions.coverage.spacing import SwathSpacing
from negotiation.division.recursive import oracle_divide

LAT0, LON0 = 40.40, -3.60
FIELD_M = [(0, 0), (1200, 0), (1200, 500), (700, 500), (700, 1100), (0, 1100)]
NOFLY_M = [(850, 150), (1050, 150), (1050, 350), (850, 350)]
TEAM = [  # name, speed m/s, swath m, endurance s, start (m), no-fly zone
    ("slow", 6.0, 30.0, 2400.0, (-30.0, -30.0), False),
    ("quad", 9.0, 35.0, 1800.0, (1230.0, -30.0), False),
    ("hexa", 10.0, 45.0, 2000.0, (-30.0, 1130.0), True),
    ("fast", 12.0, 40.0, 1500.0, (730.0, 1130.0), False),
]


def _lonlat(x: float, y: float) -> list[float]:
    m_lat = 111_132.0
    m_lon = 111_320.0 * math.cos(math.radians(LAT0))
    return [LON0 + x / m_lon, LAT0 + y / m_lat]


def _polygon(points: list[tuple[float, float]]) -> str:
    ring = [_lonlat(*p) for p in [*points, points[0]]]
    return json.dumps({"type": "Polygon", "coordinates": [ring]})


def write_bench_fleet(folder: Path, vehicles: int = 4,
                      connections: list[str] | None = None) -> Path:
    (folder / "field.geojson").write_text(_polygon(FIELD_M))
    (folder / "nofly.geojson").write_text(_polygon(NOFLY_M))
    lines = ["[survey]", 'area = "field.geojson"', "altitude_m = 50", "",
             "[negotiation]", "seed = 1", ""]
    team = [TEAM[i % len(TEAM)] for i in range(vehicles)]
    rim = Polygon(FIELD_M).buffer(30.0).exterior
    for i, (name, speed, swath, endurance, start, nofly) in enumerate(team):
        if vehicles > len(TEAM):
            # A large team waits spread along the field's rim, 30 m outside it.
            point = rim.interpolate((i + 0.5) / vehicles, normalized=True)
            start = (point.x, point.y)
        lon, lat = _lonlat(*start)
        lines += ["[[vehicles]]", f'name = "{name}{i if vehicles > 4 else ""}"',
                  f'connection = "{connections[i] if connections else "udpout:127.0.0.1:1"}"',
                  f"system_id = {i + 1}",
                  f"cruise_speed_m_s = {speed}", f"swath_m = {swath}",
                  f"endurance_s = {endurance}", f"start = [{lat}, {lon}]"]
        if nofly and i < len(TEAM):
            lines.append('no_fly_zones = ["nofly.geojson"]')
        lines.append("")
    path = folder / "bench.toml"
    path.write_text("\n".join(lines))
    return path


def oracle_makespan_s(config: FleetConfig, survey, starts) -> float:
    """(a): the oracle, the centralised min-makespan division over the same partition
    family (recursive straight cuts) and time model, each cut by root finding."""
    agreement = negotiate_ground(config, survey, starts, divider=oracle_divide)
    plan = plan_missions(config, survey, agreement, starts)
    return plan.makespan_s()


def even_split_makespan_s(config: FleetConfig, survey, starts) -> float:
    """(b): one grid at the narrowest swath, its waypoints split evenly in order."""
    swath = min(swath_for(config, v) for v in config.vehicles)
    first = config.vehicles[0]
    grid = plan_survey(survey.area_m, SwathSpacing(swath),
                       survey.frame.point_to_local(starts[first.name]), None,
                       altitude_m=50.0, speed_m_s=first.cruise_speed_m_s)
    points = [tuple(p) for p in grid.waypoints_m[1:-1]]  # without the start/return legs
    n = len(config.vehicles)
    chunk = math.ceil(len(points) / n)
    times = []
    for k, v in enumerate(config.vehicles):
        part = points[k * chunk:(k + 1) * chunk + 1]
        if len(part) < 2:
            continue
        home = survey.frame.point_to_local(starts[v.name])
        path = LineString([home, *part, home])
        times.append(path.length / v.cruise_speed_m_s)
    return max(times)


def simulated_flight(config: FleetConfig, time_scale: float) -> dict:
    """Fly the negotiated plan against simulated vehicles; makespan in simulated seconds."""
    config = with_free_ports(config)
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    homes = {n: (p.latitude_deg, p.longitude_deg) for n, p in starts.items()}
    options = SimOptions(time_scale=time_scale, position_rate_hz=min(50.0, 2 * time_scale))
    with simulated_fleet(config, homes, options) as sims:
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=True, connect_timeout_s=15,
                                          survey_timeout_s=600))
        result = run.run()
        flight_s = [s.state.flight_time_s for s in sims.vehicles]
        tracks = {v.name: [survey.frame.to_local(p.latitude_deg, p.longitude_deg)
                           for p in s.track()]
                  for v, s in zip(config.vehicles, sims.vehicles, strict=True)}
    prints = [footprint([(float(x), float(y)) for x, y in t], swath_for(config, config.vehicle(n)))
              for n, t in tracks.items() if len(t) > 1]
    nofly_m = 0.0
    for name, zones in survey.no_fly_m.items():
        if len(tracks[name]) > 1:
            line = LineString(tracks[name])
            nofly_m += sum(line.intersection(z).length for z in zones)
    return {"makespan_s": max(flight_s), "covered_sim_tracks": covered_fraction(survey.area_m, prints),
            "covered_gcs_tracks": result.covered_fraction or 0.0, "nofly_flown_m": nofly_m,
            "all_verified": result.all_verified}


def eight_vehicles_verified_s(folder: Path) -> float:
    config = load_fleet(write_bench_fleet(folder, vehicles=8))
    config = with_free_ports(config)
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    homes = {n: (p.latitude_deg, p.longitude_deg) for n, p in starts.items()}
    with simulated_fleet(config, homes, SimOptions()):
        t0 = time.perf_counter()
        result = FleetRun(config, RunRecorder(None),
                          options=RunOptions(start=False, connect_timeout_s=15)).run()
        elapsed = time.perf_counter() - t0
    if not result.all_verified:
        raise SystemExit("bench_fleet: not every mission on the 8 vehicles was verified")
    return elapsed


def hundred_vehicles_verified(folder: Path) -> dict:
    """`fleet sim` with 100 vehicles (its own process, as a user runs it) and `fleet run`
    against them: the time from the start of the run to every mission verified
    (connect, negotiate, plan, upload, read back), and the plan's makespan against the
    oracle's for the same fleet."""
    folder.mkdir(parents=True, exist_ok=True)
    config = _distinct_free_ports(load_fleet(write_bench_fleet(folder, vehicles=HUNDRED)))
    path = write_bench_fleet(folder, vehicles=HUNDRED,
                             connections=[v.connection for v in config.vehicles])
    config = load_fleet(path)
    log = folder / "sim.log"
    with log.open("w") as sink:  # a pipe left unread would stall the simulator when full
        sim = subprocess.Popen(
            [sys.executable, "-c", "import sys; from fleet.cli import main; sys.exit(main())",
             "sim", str(path), "--duration", "600"],
            stdout=subprocess.DEVNULL, stderr=sink, text=True)
    try:
        while "simulated vehicles running" not in log.read_text():  # every link served
            if sim.poll() is not None:
                raise SystemExit(f"bench_fleet: fleet sim exited {sim.returncode}: "
                                 f"{log.read_text().strip()[-300:]}")
            time.sleep(0.1)
        t0 = time.perf_counter()
        run = FleetRun(config, RunRecorder(None),
                       options=RunOptions(start=False, connect_timeout_s=60))
        try:
            result = run.run()
        except (LinkFailure, UploadFailure) as exc:
            failed = [r for r in run.runs.values() if r.state is not VehicleState.VERIFIED]
            return {"seconds": None, "error": f"{exc} ({len(failed)} of {HUNDRED} not "
                    f"verified after {time.perf_counter() - t0:.0f} s)"}
        elapsed = time.perf_counter() - t0
    finally:
        sim.terminate()
        sim.wait(timeout=30)
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    assert result.plan is not None
    if not result.all_verified:
        verified = sum(r.state is VehicleState.VERIFIED for r in run.runs.values())
        return {"seconds": None, "error": f"{verified} of {HUNDRED} missions verified"}
    return {"seconds": elapsed, "makespan_s": result.plan.makespan_s(),
            "oracle_makespan_s": oracle_makespan_s(config, survey, starts),
            "missions": len(result.plan.vehicles),
            "negotiation_s": result.plan.agreement.wall_time_s}


HUNDRED = 100


def _distinct_free_ports(config: FleetConfig) -> FleetConfig:
    """Every vehicle on its own free loopback UDP port, all held open while they are
    chosen (closed one by one, a hundred picks can name the same port twice)."""
    sockets = []
    try:
        for _ in config.vehicles:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            sockets.append(s)
        ports = [s.getsockname()[1] for s in sockets]
    finally:
        for s in sockets:
            s.close()
    return replace(config, vehicles=tuple(
        replace(v, connection=f"udpout:127.0.0.1:{port}")
        for v, port in zip(config.vehicles, ports, strict=True)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--no-flight", action="store_true", help="skip the simulated flights")
    parser.add_argument("--time-scale", type=float, default=40.0)
    parser.add_argument("--no-hundred", action="store_true",
                        help="skip the 100 simulated vehicles (fleet sim + fleet run)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        config = load_fleet(write_bench_fleet(folder))
        survey = load_survey(config)
        starts = starts_from_config(config, survey)
        t0 = time.perf_counter()
        agreement = negotiate_ground(config, survey, starts)
        plan = plan_missions(config, survey, agreement, starts)
        plan_s = time.perf_counter() - t0
        negotiated = plan.makespan_s()
        central = oracle_makespan_s(config, survey, starts)
        even = even_split_makespan_s(config, survey, starts)
        flight = None if args.no_flight else simulated_flight(config, args.time_scale)
        eight = eight_vehicles_verified_s(folder)
        hundred = None if args.no_hundred else hundred_vehicles_verified(folder / "hundred")
    union = shapely.union_all([vp.sub_area_m for vp in plan.vehicles.values()])
    result = {
        "makespan_negotiated_s": round(negotiated, 1),
        "makespan_negotiated_flown_s": None if flight is None else round(flight["makespan_s"], 1),
        "makespan_oracle_s": round(central, 1),
        "makespan_even_split_s": round(even, 1),
        "covered_fraction": None if flight is None else round(flight["covered_sim_tracks"], 5),
        "covered_fraction_gcs_tracks": None if flight is None
        else round(flight["covered_gcs_tracks"], 5),
        "nofly_flown_m": None if flight is None else round(flight["nofly_flown_m"], 3),
        "eight_vehicles_verified_s": round(eight, 3),
        "hundred_vehicles_verified_s": None if hundred is None or hundred["seconds"] is None
        else round(hundred["seconds"], 2),
        "hundred_vehicles": hundred,
        "plan_time_s": round(plan_s, 3),
        "partition_area_error": abs(union.area - survey.area_m.area) / survey.area_m.area,
        "shares": {n: round(s, 4) for n, s in agreement.repaired_shares.items()},
        "capability_shares": {n: round(s, 4) for n, s in agreement.capability_shares.items()},
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    ratio_a = negotiated / central
    ratio_b = negotiated / even
    print(f"team of 4 on {survey.area_m.area / 1e6:.2f} km² (L-shaped, one private no-fly zone)")
    print(f"{'plan':<34}{'makespan':>12}{'vs negotiated':>16}")
    print(f"{'negotiated (mission estimates)':<34}{negotiated:>11.0f}s{1.0:>15.3f}x")
    if flight is not None:
        print(f"{'negotiated (simulated flights)':<34}{flight['makespan_s']:>11.0f}s"
              f"{flight['makespan_s'] / negotiated:>15.3f}x")
    print(f"{'(a) oracle (central, same family)':<34}{central:>11.0f}s{central / negotiated:>15.3f}x")
    print(f"{'(b) Mission Planner even split':<34}{even:>11.0f}s{even / negotiated:>15.3f}x")
    print(f"negotiated / (a) = {ratio_a:.3f} (floor ≤ 1.03); negotiated / (b) = {ratio_b:.3f} "
          "(floor < 1)")
    if flight is not None:
        print(f"covered by flown tracks: {flight['covered_sim_tracks']:.4%} (simulator's tracks), "
              f"{flight['covered_gcs_tracks']:.4%} (ground station's telemetry); floor 99.5 %")
        print(f"flown inside own no-fly zone: {flight['nofly_flown_m']:.1f} m (floor 0)")
    print(f"`fleet run` to all missions verified, 8 simulated vehicles: {eight:.2f} s")
    if hundred is not None:
        print("`fleet sim` + `fleet run`, 100 simulated vehicles: "
              + (f"all verified in {hundred['seconds']:.2f} s (floor < 30 s), makespan "
                 f"{hundred['makespan_s']:.0f} s against the oracle's "
                 f"{hundred['oracle_makespan_s']:.0f} s" if hundred["seconds"] is not None
                 else f"not verified: {hundred['error']}"))
    print(f"shares {result['shares']}  capability {result['capability_shares']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
