"""Benchmark: flight against plan (issue 8 §5).

A seeded set of fields (a rectangle, an L, a field with a pond) is divided among a mixed
team (ArduCopter quad, PX4 quad, ArduPlane wing) with the project's own planner
(``fleet.planning``); each piece's mission is uploaded and verified over MAVLink
(``mavlink_io.GroundStation``) to simulated vehicles that fly like their autopilots
(``mavlink_io.sim.kinematics``), flown at a high time scale and measured. Per vehicle:

* ``planned_coverage``: the planned path buffered by half the swath, clipped to the
  vehicle's own piece, over the piece's area; ``flown_coverage``: the same for the
  flown track;
* ``cross_track_p50_m`` / ``_p95_m``: the distance from each track sample of the survey
  phase (first to last waypoint item) to the planned path; ``pass_cross_track_p95_m``:
  the same along the passes only, while a pass's end waypoint is the current item, to
  that pass's line (:func:`pass_cross_track_m`, issue 8's SITL floor);
* ``predicted_s``: the mission's own estimate; ``flown_s``: from arming to the end
  (landed and disarmed, or settled in the loiter over home for an ArduPlane RTL);
  ``time_ratio`` = flown / predicted;
* ``ended``: ``landed``, ``loiter_home`` or ``timeout`` (not done within 3x the
  prediction).

With ``--sitl-arduplane PATH`` (a stock ArduPlane SITL binary the user built; nothing
here builds it) the first field's wing mission is also flown on the real autopilot, and
with ``--sitl-arducopter PATH`` the first field's ArduPilot copter's: one SITL process at
a time (``--sitl-instance``, ``--sitl-speedup``), started and stopped here, with the
stock defaults ``sim_vehicle.py`` loads (``models/plane.parm``,
``default_params/copter.parm``), the same upload and start through
``mavlink_io.GroundStation``, GLOBAL_POSITION_INT asked at 10 Hz and timed by the
autopilot's clock; its row (``wing@sitl``, ``copter@sitl``) is measured as the
simulator's is and printed beside it.

Run: ``python tools/bench_flight.py [--json] [--seed N] [--fields 3] [--time-scale 60]
[--sitl-arduplane PATH] [--sitl-arducopter PATH] [--sitl-defaults-dir DIR]
[--sitl-track CSV]``.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry.base import BaseGeometry

from fleet.config import load_fleet
from fleet.convert import to_wire_items
from fleet.coverage import footprint
from fleet.negotiation_inputs import load_survey, starts_from_config, swath_for
from fleet.planning import (
    negotiate_ground,
    plan_missions,
)
from fleet.simulation import SimOptions, simulated_fleet, with_free_ports
from fleet.vehicle_calls import start_survey
from mavlink_io.gcs import GroundStation
from mavlink_io.sim import SimVehicle
from mavlink_io.sim.geo import offset_m
from mavlink_io.sim.kinematics import FixedWingFlight
from mavlink_io.sim.vehicle_types import Behaviour, SimState, TrackPoint
from mavlink_io.streams import StreamConfig
from missions.coverage.cell_paths import LegKind
from missions.geodesy import LocalFrame
from missions.items import MissionItem
from missions.mission import SurveyMission

LAT0, LON0 = 40.45, -3.75
TEAM = [  # name, autopilot, speed m/s, swath m, min turn radius m (0: multirotor), extra keys
    ("copter", "ardupilot", 10.0, 40.0, 0.0, {}),
    ("px4quad", "px4", 8.0, 35.0, 0.0, {}),
    # A wing is given what its user would give it (README: fleet-file keys): room outside
    # its piece to run in, run out and turn (a run-in of L1 = 89 m plus a turn of 2R), and
    # side overlap for the cross-track error of L1 guidance.
    ("wing", "ardupilot", 22.0, 60.0, 50.0, {"turnaround_m": 250.0}),
]


def _lonlat(x: float, y: float) -> list[float]:
    m_lat = 111_132.0
    m_lon = 111_320.0 * math.cos(math.radians(LAT0))
    return [LON0 + x / m_lon, LAT0 + y / m_lat]


Ring = list[tuple[float, float]]


def _geojson(outer: Ring, holes: list[Ring]) -> str:
    rings = [[_lonlat(*p) for p in [*ring, ring[0]]] for ring in [outer, *holes]]
    return json.dumps({"type": "Polygon", "coordinates": rings})


def seeded_fields(seed: int, count: int) -> list[tuple[str, Ring, list[Ring]]]:
    """``count`` fields in local metres: (kind, outer ring, holes), sizes from the seed."""
    rng = random.Random(seed)
    fields: list[tuple[str, Ring, list[Ring]]] = []
    for i in range(count):
        kind = ("rectangle", "l_shape", "pond")[i % 3]
        w, h = rng.uniform(700, 1000), rng.uniform(500, 750)
        if kind == "rectangle":
            fields.append((kind, [(0, 0), (w, 0), (w, h), (0, h)], []))
        elif kind == "l_shape":
            cx, cy = w * rng.uniform(0.45, 0.6), h * rng.uniform(0.45, 0.6)
            fields.append((kind, [(0, 0), (w, 0), (w, cy), (cx, cy), (cx, h), (0, h)], []))
        else:
            px, py, r = w * rng.uniform(0.35, 0.65), h * rng.uniform(0.35, 0.65), rng.uniform(60, 110)
            pond = [(px + r * math.cos(a), py + r * math.sin(a))
                    for a in np.linspace(0, 2 * math.pi, 24, endpoint=False)]
            fields.append((kind, [(0, 0), (w, 0), (w, h), (0, h)], [pond]))
    return fields


def write_fleet(folder: Path, outer: Ring, holes: list[Ring], seed: int) -> Path:
    (folder / "field.geojson").write_text(_geojson(outer, holes))
    xs, ys = [p[0] for p in outer], [p[1] for p in outer]
    starts = [(min(xs) - 40, min(ys) - 40), (max(xs) + 40, min(ys) - 40),
              (min(xs) - 60, max(ys) + 60)]
    lines = ["[survey]", 'area = "field.geojson"', "altitude_m = 60", "",
             "[negotiation]", f"seed = {seed}", ""]
    for i, (name, autopilot, speed, swath, turn, extra) in enumerate(TEAM):
        lon, lat = _lonlat(*starts[i])
        lines += ["[[vehicles]]", f'name = "{name}"', 'connection = "udpout:127.0.0.1:1"',
                  f"system_id = {i + 1}", f'autopilot = "{autopilot}"',
                  f"cruise_speed_m_s = {speed}", f"swath_m = {swath}", "endurance_s = 3600",
                  f"min_turn_radius_m = {turn}", f"start = [{lat}, {lon}]",
                  *(f"{key} = {value}" for key, value in extra.items()), ""]
    path = folder / "flight.toml"
    path.write_text("\n".join(lines))
    return path


def _piece_fraction(path_m: Sequence[tuple[float, float]], swath_m: float,
                    piece: BaseGeometry) -> float:
    if len(path_m) < 2 or piece.area <= 0:
        return 0.0
    return footprint(path_m, swath_m).intersection(piece).area / piece.area


def fly_field(kind: str, outer: Ring, holes: list[Ring], seed: int, time_scale: float,
              folder: Path, sitl: Sequence[SitlVehicle] = ()) -> list[dict[str, Any]]:
    config = with_free_ports(load_fleet(write_fleet(folder, outer, holes, seed)))
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    plan = plan_missions(config, survey, negotiate_ground(config, survey, starts), starts)
    homes = {n: (p.latitude_deg, p.longitude_deg) for n, p in starts.items()}
    options = SimOptions(time_scale=time_scale, position_rate_hz=2.0)
    rows: list[dict[str, Any]] = []
    with simulated_fleet(config, homes, options) as sims:
        by_name = {v.name: s for v, s in zip(config.vehicles, sims.vehicles, strict=True)}
        names = [n for n in plan.vehicles if plan.vehicles[n].mission.items]
        connections = list(dict.fromkeys(config.vehicle(n).connection for n in names))
        with GroundStation(connections, heartbeat_period_s=0.5) as gcs:
            vehicles = {n: gcs.wait_for_vehicle(config.vehicle(n).system_id, 15.0) for n in names}
            for v in vehicles.values():
                v.wait_ready(30.0)  # a 3D fix and home, as a real autopilot needs
            wire = {vehicles[n].system_id: to_wire_items(plan.vehicles[n].mission.items)
                    for n in names}
            reports = gcs.upload_missions(wire, verify=True, attempts=2)
            failed = [n for n in names if not getattr(reports[vehicles[n].system_id],
                                                      "verified", False)]
            if failed:
                raise SystemExit("bench_flight: upload not verified: " + "; ".join(f"{n}: {reports[vehicles[n].system_id]}" for n in failed))
            for n in names:
                start_survey(vehicles[n], 30.0)
            predicted = {n: plan.vehicles[n].mission.estimates.flight_time_s for n in names}
            ended = _wait_until_done(names, by_name, predicted)
        for n in names:
            vp = plan.vehicles[n]
            swath = swath_for(config, config.vehicle(n))
            track = by_name[n].track()
            track_m = [survey.frame.to_local(p.latitude_deg, p.longitude_deg) for p in track
                       if p.relative_altitude_m > 0.5]
            first, last = _survey_seqs(by_name[n], vp.mission.items)
            in_survey = [p for p in track if first <= p.mission_seq <= last
                         and p.relative_altitude_m > 0.5]
            survey_m = np.array([survey.frame.to_local(p.latitude_deg, p.longitude_deg)
                                 for p in in_survey], dtype=float).reshape(-1, 2)
            user_index = {by_name[n].autopilot.vehicle_seq(i): i
                          for i in range(len(vp.mission.items))}
            survey_items = [user_index.get(p.mission_seq, -1) for p in in_survey]
            how = ended[n]
            flown_s = _flown_s(how, track, by_name[n], last, survey.frame.point_to_local(starts[n]),
                               survey.frame)
            airframe = ("fixed_wing" if config.vehicle(n).min_turn_radius_m > 0
                        else "multirotor") + f"/{config.vehicle(n).autopilot}"
            rows.append(_row(kind, n, airframe, vp.mission, survey.frame, track_m, survey_m,
                             survey_items, swath, vp.sub_area_m, flown_s, how))
    for one in sitl:
        wanted = (lambda v: v.min_turn_radius_m > 0) if one.model == "plane" else \
            (lambda v: v.min_turn_radius_m == 0 and v.autopilot == "ardupilot")
        name = next((n for n in names if wanted(config.vehicle(n))), None)
        if name is not None:
            vp = plan.vehicles[name]
            rows.append(fly_on_sitl(one, kind, name, vp.mission,
                                    (starts[name].latitude_deg, starts[name].longitude_deg),
                                    survey.frame, swath_for(config, config.vehicle(name)),
                                    vp.sub_area_m, folder))
    return rows


@dataclass(frozen=True)
class SitlVehicle:
    """A stock ArduPilot SITL binary (built by the user), its ``--model`` (``plane`` or
    ``quad``), its defaults file, the instance (ports 5760 + 10 · instance) and the
    simulation speed-up."""

    binary: Path
    model: str
    defaults: Path
    instance: int = 30
    speedup: float = 4.0
    track_csv: Path | None = None

    @property
    def airframe(self) -> str:
        return "fixed_wing/arduplane-sitl" if self.model == "plane" else \
            "multirotor/arducopter-sitl"


@dataclass
class _SitlTrack:
    """GLOBAL_POSITION_INT samples: autopilot time s, lat, lon, relative alt m, armed,
    the user index of the current mission item."""

    samples: list[tuple[float, float, float, float, bool, int]] = field(default_factory=list)


def fly_on_sitl(sitl: SitlVehicle, kind: str, name: str, mission: SurveyMission,
                home: tuple[float, float], frame: LocalFrame, swath_m: float,
                piece: BaseGeometry, folder: Path) -> dict[str, Any]:
    """Fly ``items`` on a real ArduPilot SITL started here (one process, stopped
    afterwards) through the project's GroundStation, record GLOBAL_POSITION_INT at
    10 Hz (autopilot time), and measure it as the simulator's row is measured."""
    port = 5760 + 10 * sitl.instance
    with socket.socket() as probe:
        if probe.connect_ex(("127.0.0.1", port)) == 0:
            raise SystemExit(f"bench_flight: port {port} is in use; pick another --sitl-instance")
    log = folder / "sitl.out"
    with open(log, "w") as out:
        proc = subprocess.Popen(
            [str(sitl.binary), "--model", sitl.model, "-w", "-I", str(sitl.instance),
             "--speedup", f"{sitl.speedup:g}", "--home", f"{home[0]},{home[1]},600,0",
             "--defaults", str(sitl.defaults)],
            cwd=folder, stdout=out, stderr=subprocess.STDOUT)
        try:
            return _fly_sitl_mission(proc, log, port, sitl, kind, name, mission, frame,
                                     swath_m, piece)
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(10)


def _fly_sitl_mission(proc: subprocess.Popen, log: Path, port: int, sitl: SitlVehicle,
                      kind: str, name: str, mission: SurveyMission, frame: LocalFrame,
                      swath_m: float, piece: BaseGeometry) -> dict[str, Any]:
    items, predicted_s = mission.items, mission.estimates.flight_time_s
    deadline = time.monotonic() + 60.0
    while "Waiting for connection" not in log.read_text(errors="replace"):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"bench_flight: the SITL did not start (see {log.read_text()[-300:]!r})")
        time.sleep(0.1)
    streams = StreamConfig(rates_hz={"GLOBAL_POSITION_INT": 10.0})
    track = _SitlTrack()
    with GroundStation([f"tcp:127.0.0.1:{port}"], heartbeat_period_s=0.5,
                       stream_config=streams) as gcs:
        vehicle = gcs.wait_for_vehicle(None, 60.0)
        telemetry = vehicle.telemetry

        def record(msg: Any) -> None:
            progress = telemetry.mission_progress
            track.samples.append((msg.time_boot_ms / 1000.0, msg.lat / 1e7, msg.lon / 1e7,
                                  msg.relative_alt / 1000.0, bool(telemetry.armed),
                                  progress.current_index if progress else -1))

        vehicle.subscribe("GLOBAL_POSITION_INT", handler=record)
        vehicle.wait_ready(180.0)  # EKF and GPS settle in a minute of SITL time
        report = vehicle.mission.upload(to_wire_items(items), attempts=3)
        if not getattr(report, "verified", False):
            raise SystemExit(f"bench_flight: SITL upload not verified: {report}")
        start_survey(vehicle, 120.0)
        ended = "timeout"
        limit_s = 3.0 * predicted_s + 300.0
        armed_at: float | None = None
        while True:
            time.sleep(0.2)
            if proc.poll() is not None:
                raise SystemExit("bench_flight: the SITL process ended during the flight")
            samples = list(track.samples)
            if not samples:
                continue
            if armed_at is None:
                armed_at = next((s[0] for s in samples if s[4]), None)
                continue
            if not samples[-1][4]:
                ended = "landed"
                break
            if samples[-1][0] - armed_at > limit_s:
                break
    samples = [s for s in track.samples if armed_at is not None and s[0] >= armed_at]
    airborne = [s for s in samples if s[3] > 0.5]
    track_m = [frame.to_local(s[1], s[2]) for s in airborne]
    waypoints = [i for i, item in enumerate(items) if int(item.command) == 16]
    in_survey = [s for s in airborne if waypoints[0] <= s[5] <= waypoints[-1]]
    survey_m = np.array([frame.to_local(s[1], s[2]) for s in in_survey],
                        dtype=float).reshape(-1, 2)
    flown_s = (samples[-1][0] - samples[0][0]) if samples else 0.0
    if sitl.track_csv is not None:
        with open(sitl.track_csv, "w") as out:
            out.write("time_s,latitude_deg,longitude_deg,relative_altitude_m,armed,item\n")
            out.writelines(f"{t:.2f},{la:.7f},{lo:.7f},{alt:.2f},{int(arm)},{item}\n"
                           for t, la, lo, alt, arm, item in samples)
    return _row(kind, f"{name}@sitl", sitl.airframe, mission, frame, track_m,
                survey_m, [s[5] for s in in_survey], swath_m, piece, flown_s, ended)


def _row(kind: str, name: str, airframe: str, mission: SurveyMission, frame: LocalFrame,
         track_m: Sequence[tuple[float, float]], survey_m: np.ndarray,
         survey_items: Sequence[int], swath_m: float, piece: BaseGeometry, flown_s: float,
         ended: str) -> dict[str, Any]:
    """One vehicle's figures (the module docstring), the same for the simulator and SITL."""
    planned_m = np.asarray(mission.waypoints_m, dtype=float)
    predicted_s = mission.estimates.flight_time_s
    cross = cross_track_m(survey_m, planned_m)
    passes = pass_cross_track_m(survey_m, survey_items, pass_legs(mission, frame))

    def pct(values: np.ndarray, q: float) -> float | None:
        return round(float(np.percentile(values, q)), 2) if len(values) else None

    return {
        "field": kind, "vehicle": name, "airframe": airframe,
        "planned_coverage": round(_piece_fraction([tuple(p) for p in planned_m], swath_m,
                                                  piece), 4),
        "flown_coverage": round(_piece_fraction(track_m, swath_m, piece), 4),
        "cross_track_p50_m": pct(cross, 50), "cross_track_p95_m": pct(cross, 95),
        "pass_cross_track_p95_m": pct(passes, 95),
        "predicted_s": round(predicted_s, 1), "flown_s": round(flown_s, 1),
        "time_ratio": round(flown_s / predicted_s, 3) if predicted_s > 0 else None,
        "ended": ended,
    }


def _wait_until_done(names: list[str], sims: dict[str, SimVehicle],
                     predicted: dict[str, float]) -> dict[str, str]:
    """How each flight ended: ``landed`` (disarmed on the ground), ``loiter_home`` (a
    fixed wing circling home in RTL, ArduPlane's end of a mission) or ``timeout``."""
    ended: dict[str, str] = {}
    while len(ended) < len(names):
        time.sleep(0.05)
        for n in names:
            s = sims[n].state
            track = sims[n].track()
            if n in ended or not track:
                continue
            flight = sims[n].model.params.flight
            if not s.armed:
                ended[n] = "landed"
            elif isinstance(flight, FixedWingFlight) and s.behaviour is Behaviour.RETURN:
                radius_m = flight.loiter_circle_radius_m(None, s.cruise_speed_m_s)
                north_m, east_m = _from_home_m(s.latitude_deg, s.longitude_deg, s)
                if math.hypot(north_m, east_m) < radius_m + 10.0:
                    ended[n] = "loiter_home"
            if n not in ended and s.sim_time_s - track[0].time_s > 3.0 * predicted[n] + 300.0:
                ended[n] = "timeout"
    return ended


def _from_home_m(lat_deg: float, lon_deg: float, state: SimState) -> tuple[float, float]:
    return offset_m(state.home_latitude_deg, state.home_longitude_deg, lat_deg, lon_deg)


def _flown_s(how: str, track: list[TrackPoint], sim: SimVehicle, last_survey_seq: int,
             home_m: tuple[float, float], frame: LocalFrame) -> float:
    """Simulated seconds from arming to the end, from the recorded track (so the
    figure does not depend on how often this script looked)."""
    start_s = track[0].time_s
    if how == "loiter_home":
        flight = sim.model.params.flight
        assert isinstance(flight, FixedWingFlight)
        radius_m = flight.loiter_circle_radius_m(None, sim.state.cruise_speed_m_s)
        for p in track:
            x, y = frame.to_local(p.latitude_deg, p.longitude_deg)
            if (p.mission_seq > last_survey_seq
                    and math.hypot(x - home_m[0], y - home_m[1]) < radius_m + 10.0):
                return p.time_s - start_s
    return track[-1].time_s - start_s


def _survey_seqs(sim: SimVehicle, items: Sequence[MissionItem]) -> tuple[int, int]:
    """Vehicle-side seqs of the survey phase: the first to the last NAV_WAYPOINT (after
    the takeoff, before the return or landing; ArduPilot's home slot shifts them)."""
    waypoints = [i for i, item in enumerate(items) if int(item.command) == 16]
    return sim.autopilot.vehicle_seq(waypoints[0]), sim.autopilot.vehicle_seq(waypoints[-1])


def cross_track_m(points_m: np.ndarray, path_m: np.ndarray) -> np.ndarray:
    """Each point's distance to the polyline ``path_m`` (vectorised over its legs)."""
    if len(points_m) == 0 or len(path_m) < 2:
        return np.empty(0)
    a, b = path_m[:-1], path_m[1:]
    ab = b - a
    length_sq = np.maximum((ab ** 2).sum(axis=1), 1e-12)
    rel = points_m[:, None, :] - a[None, :, :]
    t = np.clip((rel * ab[None, :, :]).sum(axis=2) / length_sq[None, :], 0.0, 1.0)
    foot = a[None, :, :] + t[..., None] * ab[None, :, :]
    return np.sqrt(((points_m[:, None, :] - foot) ** 2).sum(axis=2)).min(axis=1)


def pass_legs(mission: SurveyMission, frame: LocalFrame) -> dict[int, np.ndarray]:
    """The pass legs by mission item: the user index of each PASS leg's end waypoint ->
    the leg's two ends (local m). While that item is current the vehicle flies the pass."""
    legs = {}
    ends = {i + 1 for i, kind in enumerate(mission.leg_kinds) if kind == LegKind.PASS}
    for index, item in enumerate(mission.items):
        if int(item.command) != 16:
            continue
        x, y = frame.to_local(item.latitude_e7 / 1e7, item.longitude_e7 / 1e7)
        for end in ends:
            if math.dist((x, y), mission.waypoints_m[end]) < 0.5:
                legs[index] = np.asarray(mission.waypoints_m[end - 1: end + 1], dtype=float)
                break
    return legs


def pass_cross_track_m(points_m: np.ndarray, items: Sequence[int],
                       legs: dict[int, np.ndarray]) -> np.ndarray:
    """Cross-track error along the passes (issue 8's SITL floor: p95 ≤ 10 m): for each
    point taken while a pass's end waypoint was the current item, its distance to that
    pass's line.

    >>> legs = {5: np.array([[0.0, 0.0], [100.0, 0.0]])}
    >>> pass_cross_track_m(np.array([[50.0, 3.0], [120.0, -4.0], [50.0, 90.0]]), [5, 5, 6], legs)
    array([3., 4.])
    """
    out = []
    for (x, y), item in zip(points_m, items, strict=True):
        leg = legs.get(int(item))
        if leg is None:
            continue
        (ax, ay), (bx, by) = leg
        length = max(math.hypot(bx - ax, by - ay), 1e-9)
        out.append(abs((x - ax) * (by - ay) - (y - ay) * (bx - ax)) / length)
    return np.array(out, dtype=float)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--fields", type=int, default=3, help="how many fields to fly")
    parser.add_argument("--time-scale", type=float, default=60.0)
    parser.add_argument("--sitl-arduplane", type=Path, metavar="PATH",
                        help="also fly the first field's wing on this stock ArduPlane SITL "
                             "binary (opt-in; nothing here builds it)")
    parser.add_argument("--sitl-defaults", type=Path, metavar="PARM",
                        help="its defaults file (default: Tools/autotest/models/plane.parm "
                             "of the ArduPilot tree the binary was built in)")
    parser.add_argument("--sitl-arducopter", type=Path, metavar="PATH",
                        help="also fly the first field's ArduPilot copter on this stock "
                             "ArduCopter SITL binary (opt-in; nothing here builds it)")
    parser.add_argument("--sitl-copter-defaults", type=Path, metavar="PARM",
                        help="its defaults file (default: Tools/autotest/default_params/"
                             "copter.parm of the ArduPilot tree the binary was built in)")
    parser.add_argument("--sitl-instance", type=int, default=30)
    parser.add_argument("--sitl-speedup", type=float, default=4.0)
    parser.add_argument("--sitl-track", type=Path, metavar="CSV",
                        help="write the SITL's GLOBAL_POSITION_INT track here")
    args = parser.parse_args(argv)
    if args.fields < 1 or not args.time_scale > 0:
        parser.error("--fields must be >= 1 and --time-scale > 0")
    sitl = _sitl_from_args(parser, args)
    rows: list[dict] = []
    t0 = time.perf_counter()
    for index, (kind, outer, holes) in enumerate(seeded_fields(args.seed, args.fields)):
        with tempfile.TemporaryDirectory() as tmp:
            rows.extend(fly_field(kind, outer, holes, args.seed, args.time_scale, Path(tmp),
                                  sitl if index == 0 else ()))
    wall_s = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"seed": args.seed, "time_scale": args.time_scale,
                          "wall_s": round(wall_s, 1), "vehicles": rows}))
        return 0
    cols = ["field", "vehicle", "airframe", "planned_coverage", "flown_coverage",
            "cross_track_p50_m", "cross_track_p95_m", "pass_cross_track_p95_m", "predicted_s",
            "flown_s", "time_ratio", "ended"]
    heads = ["field", "vehicle", "airframe", "planned", "flown", "xt p50", "xt p95",
             "pass95", "pred s", "flown s", "ratio", "ended"]
    widths = [10, 12, 26, 8, 8, 7, 7, 7, 8, 8, 6, 12]
    print("".join(f"{h:<{w}}" for h, w in zip(heads, widths, strict=True)))
    for r in rows:
        print("".join(f"{'-' if r[c] is None else r[c]!s:<{w}}"
                      for c, w in zip(cols, widths, strict=True)))
    print(f"seed {args.seed}, time scale {args.time_scale:g}, {wall_s:.0f} s wall")
    return 0


def _sitl_from_args(parser: argparse.ArgumentParser,
                    args: argparse.Namespace) -> list[SitlVehicle]:
    """The SITL vehicles asked for, each with the defaults sim_vehicle.py would load."""
    if not 0 <= args.sitl_instance <= 400 or not args.sitl_speedup > 0:
        parser.error("--sitl-instance must be 0..400 and --sitl-speedup > 0")
    asked = [(args.sitl_arduplane, "arduplane", "plane", args.sitl_defaults,
              ("models", "plane.parm")),
             (args.sitl_arducopter, "arducopter", "quad", args.sitl_copter_defaults,
              ("default_params", "copter.parm"))]
    vehicles = []
    for binary, program, model, defaults, relative in asked:
        if binary is None:
            continue
        if not binary.is_file():
            parser.error(f"--sitl-{program} {binary}: no such file; give a built {program} "
                         "SITL binary")
        # <tree>/build/sitl/bin/<program> -> <tree>/Tools/autotest/...
        defaults = defaults or binary.resolve().parents[3].joinpath("Tools", "autotest",
                                                                      *relative)
        if not defaults.is_file():
            parser.error(f"{program} defaults {defaults}: no such file; give the "
                         f"{relative[-1]} sim_vehicle.py would use")
        vehicles.append(SitlVehicle(binary, model, defaults, args.sitl_instance,
                                    args.sitl_speedup, args.sitl_track))
    return vehicles


if __name__ == "__main__":
    sys.exit(main())
