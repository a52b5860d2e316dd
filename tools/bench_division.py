"""Benchmark: the negotiated division against the references (issue 9).

A seeded suite of fields (convex, concave, holed, C/U/L shapes, stars, long strips;
0.1–5 km²; latitudes from 60° S to 65° N) and teams of 2 to 100 mixed vehicles
(multirotors and fixed wings: speeds 6–18 m/s, swaths 25–60 m, turn radii 0–40 m, a
wing's turnaround room outside its piece three turn radii; clustered and spread starts). Per case, every division is planned with the same
lawnmower pipeline and judged by the missions' own flight-time estimates:

* ours: ``fleet.planning.negotiate_ground`` (recursive cuts, each bargained between two
  coalitions), its makespan, ``balanced_bound_s`` T* = A / Σᵢ(areaᵢ / timeᵢ) of its
  pieces and ``ratio`` = makespan / T*;
* (a) Mission Planner's even split: one grid at the narrowest swath, its waypoints
  split evenly and in order;
* (b) capability-proportional strips (speed × swath × endurance), the former division;
* (c) the oracle: the centralised min-makespan optimiser over the same partition family
  and time model (each cut by root finding, the same calibration rounds);
* (d) a DARP-style grid division: grid cells assigned to the nearest start by a
  weighted distance whose weights are iterated until each vehicle's cell count matches
  its share of the team's rate.

Run: ``python tools/bench_division.py [--json] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

from fleet.config import FleetConfig, NegotiationConfig, SurveyConfig, VehicleConfig
from fleet.negotiation_inputs import Survey, load_survey, starts_from_config, swath_for
from fleet.planning import (
    PlanningError,
    balanced_bound_s,
    negotiate_ground,
    piece_time_estimate,
    plan_missions,
    plan_vehicle_mission,
)
from missions.coverage.pipeline import plan_survey
from missions.coverage.spacing import SwathSpacing
from missions.geodesy import GeoPoint, LocalFrame
from negotiation.division.pieces import Piece
from negotiation.division.recursive import oracle_divide
from negotiation.tasks.area import AreaSurveyTask

TEAM_SIZES = (2, 3, 5, 8, 16, 32, 64, 100)
SHAPES = ("convex", "concave", "holed", "C", "U", "L", "star", "strip")
WING_TURNAROUND_RADII = 3.0
"""A fixed wing's turnaround room outside its piece (``turnaround_m``), in turn radii:
the issue's explicit per-vehicle option; without it a wing turns inside its piece and
leaves its corners unflown (fleet coverage 0.96-0.99 on this suite)."""
DARP_AGENTS_MAX = 16
"""(d) is planned for teams up to this size (its staircase pieces are slow to plan)."""
LATITUDES = (-60.0, -33.9, -1.0, 12.5, 40.4, 52.0, 65.0)


@dataclass(frozen=True)
class Case:
    name: str
    shape: str
    area_km2: float
    latitude_deg: float
    agents: int
    clustered: bool
    seed: int


def suite(quick: bool) -> list[Case]:
    """48 cases (8 shapes × 6), or 8 small ones with ``quick``; team sizes cycle so that
    each appears on several shapes, larger teams on larger fields."""
    cases = []
    rng = np.random.default_rng(2026)
    for k in range(48):
        shape = SHAPES[k % len(SHAPES)]
        agents = TEAM_SIZES[(k // len(SHAPES) + k) % len(TEAM_SIZES)]
        low = 0.1 if agents <= 8 else 0.3 * agents / 16 + 0.4
        area = float(np.clip(rng.uniform(low, low * 3.0), 0.1, 5.0))
        lat = LATITUDES[k % len(LATITUDES)]
        cases.append(Case(f"{shape}-{k:02d}", shape, round(area, 3), lat, agents,
                          clustered=k % 3 == 0, seed=k))
    if quick:
        picked = [c for c in cases if c.agents <= 8][:7]
        return picked + [c for c in cases if c.agents == 16][:1]
    return cases


def field_m(shape: str, area_km2: float, rng: np.random.Generator) -> Polygon:
    """A field of ``shape`` scaled to ``area_km2``, centred on the origin (metres)."""
    if shape == "convex":
        points = rng.normal(size=(14, 2)) * [1.0, rng.uniform(0.5, 1.0)]
        poly = shapely.convex_hull(shapely.multipoints(points))
    elif shape == "concave":
        angles = np.sort(rng.uniform(0, 2 * math.pi, 11))
        radii = rng.uniform(0.65, 1.0, 11)
        poly = Polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    elif shape == "holed":
        poly = box(-1.4, -1, 1.4, 1).difference(Point(-0.5, 0.1).buffer(0.3, 8)).difference(
            box(0.4, -0.5, 0.8, 0.2))
    elif shape == "C":
        poly = box(-1, -1, 1, 1).difference(box(-0.4, -0.5, 1.1, 0.5))
    elif shape == "U":
        poly = box(-1, -1, 1, 1).difference(box(-0.5, -0.4, 0.5, 1.1))
    elif shape == "L":
        poly = box(0, 0, 2, 0.8).union(box(0, 0, 0.8, 2))
    elif shape == "star":
        angles = np.linspace(0, 2 * math.pi, 11)[:-1]
        radii = np.where(np.arange(10) % 2 == 0, 1.0, 0.5)
        poly = Polygon(np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]))
    else:  # a long strip, 10:1
        poly = box(-5, -0.5, 5, 0.5)
    poly = affinity.rotate(poly, float(rng.uniform(0, 180)), origin="centroid")
    poly = affinity.translate(poly, -poly.centroid.x, -poly.centroid.y)
    scale = math.sqrt(area_km2 * 1e6 / poly.area)
    return affinity.scale(shapely.make_valid(poly), scale, scale, origin=(0, 0))


def team(case: Case, field: Polygon, rng: np.random.Generator) -> list[dict]:
    """Mixed vehicles with starts clustered at one corner or spread along the field's rim."""
    minx, miny, maxx, maxy = field.bounds
    corner = np.array([minx - 30.0, miny - 30.0])
    rim = field.buffer(40.0).exterior
    vehicles = []
    for i in range(case.agents):
        wing = rng.uniform() < 0.3
        if case.clustered:
            start = corner + rng.normal(scale=15.0, size=2)
        else:  # spread along the field's rim, 40 m outside it
            along = (i + rng.uniform(-0.3, 0.3)) / case.agents % 1.0
            point = rim.interpolate(along, normalized=True)
            start = np.array([point.x, point.y])
        vehicles.append({
            "name": f"v{i:03d}",
            "speed": float(rng.uniform(14, 18) if wing else rng.uniform(6, 12)),
            "swath": float(rng.uniform(40, 60) if wing else rng.uniform(25, 45)),
            "radius": float(rng.uniform(20, 40)) if wing else 0.0,
            "start_m": (float(start[0]), float(start[1])),
        })
    return vehicles


def _latlon(frame: LocalFrame, point_m: tuple[float, float]) -> tuple[float, float]:
    p = frame.point_to_geodetic(*point_m)
    return (p.latitude_deg, p.longitude_deg)


def write_case(folder: Path, case: Case) -> FleetConfig:
    rng = np.random.default_rng(case.seed)
    field = field_m(case.shape, case.area_km2, rng)
    frame = LocalFrame(GeoPoint(case.latitude_deg, 10.0 + case.seed))
    def lonlat(x: float, y: float) -> list[float]:
        p = frame.point_to_geodetic(x, y)
        return [p.longitude_deg, p.latitude_deg]

    ring = [lonlat(x, y) for x, y in np.asarray(field.exterior.coords)]
    holes = [[lonlat(x, y) for x, y in np.asarray(h.coords)] for h in field.interiors]
    area_file = folder / f"{case.name}.geojson"
    area_file.write_text(json.dumps({"type": "Polygon", "coordinates": [ring, *holes]}))
    vehicles = tuple(
        VehicleConfig(name=v["name"], connection="udpout:127.0.0.1:1",
                      cruise_speed_m_s=v["speed"], endurance_s=36000.0, swath_m=v["swath"],
                      min_turn_radius_m=v["radius"],
                      turnaround_m=WING_TURNAROUND_RADII * v["radius"],
                      start_deg=_latlon(frame, v["start_m"]))
        for v in team(case, field, rng))
    return FleetConfig(path=folder / f"{case.name}.toml",
                       survey=SurveyConfig(area=area_file, altitude_m=40.0),
                       vehicles=vehicles, negotiation=NegotiationConfig(seed=case.seed))


def _times(config: FleetConfig, survey: Survey, starts: dict, pieces: dict) -> dict[str, float]:
    return {n: plan_vehicle_mission(config, survey, config.vehicle(n), p,
                                    starts[n]).estimates.flight_time_s
            for n, p in pieces.items() if p.area > 0}


def _try(function, *args) -> float | None:
    try:
        return round(function(*args), 1)
    except (PlanningError, ValueError):
        return None


def even_split_s(config: FleetConfig, survey: Survey, starts: dict) -> float:
    """(a): one grid at the narrowest swath, its waypoints split evenly in order."""
    swath = min(swath_for(config, v) for v in config.vehicles)
    first = config.vehicles[0]
    grid = plan_survey(survey.area_m, SwathSpacing(swath),
                       survey.frame.point_to_local(starts[first.name]), None,
                       altitude_m=40.0, speed_m_s=first.cruise_speed_m_s)
    points = [tuple(p) for p in grid.waypoints_m[1:-1]]
    chunk = math.ceil(len(points) / len(config.vehicles))
    times = []
    for k, v in enumerate(config.vehicles):
        part = points[k * chunk:(k + 1) * chunk + 1]
        if len(part) >= 2:
            home = survey.frame.point_to_local(starts[v.name])
            path = np.array([home, *part, home])
            seconds = LineString(path).length / v.cruise_speed_m_s
            if v.min_turn_radius_m == 0:
                # A multirotor brakes at each sharp corner, as the missions estimate has it.
                seconds += _corners(path) * v.cruise_speed_m_s / 2.5
            times.append(seconds)
    return max(times)


def _corners(path: np.ndarray) -> int:
    legs = np.diff(path, axis=0)
    legs = legs[np.hypot(*legs.T) > 0.01]
    headings = np.arctan2(legs[:, 1], legs[:, 0])
    turn = np.abs((np.diff(headings) + math.pi) % (2 * math.pi) - math.pi)
    return int(np.count_nonzero(turn > math.radians(10.0)))


def capability_split_s(config: FleetConfig, survey: Survey, starts: dict) -> float:
    """(b): strips ∝ speed × swath × endurance along the area's long axis, in start order."""
    task = AreaSurveyTask(survey.area_m)
    angle = task.profile.angle_rad
    axis = np.array([math.cos(angle), math.sin(angle)])
    order = sorted(config.vehicles,
                   key=lambda v: float(np.dot(survey.frame.point_to_local(starts[v.name]), axis)))
    caps = np.array([v.cruise_speed_m_s * swath_for(config, v) * v.endurance_s for v in order])
    cuts = np.concatenate([[0.0], np.cumsum(caps / caps.sum())])
    cuts[-1] = 1.0
    strips = task.partition_geometries(np.column_stack([cuts[:-1], cuts[1:]]))
    return max(_times(config, survey, starts,
                      {v.name: s for v, s in zip(order, strips, strict=True)}).values())


def darp_split_s(config: FleetConfig, survey: Survey, starts: dict,
                 rates: dict[str, float]) -> float:
    """(d): DARP-style: grid cells to the start with the least weighted distance, weights
    iterated until cell counts follow each vehicle's share of the team's rate."""
    cell = max(10.0, math.sqrt(survey.area_m.area / (16.0 * len(config.vehicles))))
    minx, miny, maxx, maxy = survey.area_m.bounds
    xs = np.arange(minx, maxx, cell)
    ys = np.arange(miny, maxy, cell)
    cells = [box(x, y, x + cell, y + cell) for x in xs for y in ys]
    cells = [c.intersection(survey.area_m) for c in cells]
    cells = [c for c in cells if c.area > 1.0]
    centres = np.array([[c.centroid.x, c.centroid.y] for c in cells])
    areas = np.array([c.area for c in cells])
    names = [v.name for v in config.vehicles]
    homes = np.array([survey.frame.point_to_local(starts[n]) for n in names])
    slowest = min(rates.values())
    target = np.array([rates.get(n, slowest) for n in names])  # idle ones: the slowest
    target = target / target.sum() * areas.sum()
    distance = np.hypot(centres[:, None, 0] - homes[None, :, 0],
                        centres[:, None, 1] - homes[None, :, 1])
    weights = np.ones(len(names))
    for _ in range(200):
        owner = np.argmin(distance * weights[None, :], axis=1)
        got = np.bincount(owner, weights=areas, minlength=len(names))
        weights *= (np.maximum(got, 1.0) / target) ** 0.3
    # Staircase outlines simplified within a tenth of a cell: the lawnmower planner's
    # visibility graph grows with every vertex.
    pieces = {n: shapely.union_all([cells[i] for i in np.flatnonzero(owner == k)]
                                   ).simplify(0.1 * cell)
              for k, n in enumerate(names) if np.any(owner == k)}
    return max(_times(config, survey, starts, pieces).values())


def _outside_m(survey: Survey, waypoints_m: np.ndarray, turnaround_m: float = 0.0) -> float:
    """Metres of the path outside the survey's outer limit: the area, and a wing's
    turnaround room around it (the legs from and back to a start outside the area are
    the unavoidable way in and out, not counted)."""
    area = survey.area_m.buffer(0.5 + turnaround_m, join_style="mitre", mitre_limit=2.0)
    points = [p for p in waypoints_m]
    inside = [i for i, p in enumerate(points) if area.covers(Point(p))]
    if len(inside) < 2:
        return 0.0
    path = LineString(points[inside[0]:inside[-1] + 1])
    return float(path.difference(area).length)


def run_case(folder: Path, case: Case) -> dict:
    config = write_case(folder, case)
    survey = load_survey(config)
    starts = starts_from_config(config, survey)
    row: dict = {"field": case.name, "agents": case.agents, "area_km2": case.area_km2,
                 "latitude_deg": case.latitude_deg, "clustered": case.clustered}
    began = time.perf_counter()
    try:
        agreement = negotiate_ground(config, survey, starts)
        plan = plan_missions(config, survey, agreement, starts)
    except PlanningError as exc:
        row.update(outcome="failed", failure=str(exc))
        return row
    agreed_s = time.perf_counter() - began
    times = {n: vp.mission.estimates.flight_time_s for n, vp in plan.vehicles.items()}
    areas = {n: vp.sub_area_m.area for n, vp in plan.vehicles.items()}
    makespan = max(times.values())
    bound = balanced_bound_s(areas, times)
    union = shapely.union_all([vp.sub_area_m for vp in plan.vehicles.values()])
    overlap = sum(areas.values()) - union.area
    covered = sum(vp.mission.estimates.covered_fraction * areas[n]
                  for n, vp in plan.vehicles.items()) / survey.area_m.area
    try:
        oracle = negotiate_ground(config, survey, starts, divider=oracle_divide)
        oracle_s: float | None = max(_times(config, survey, starts, oracle.sub_areas).values())
    except PlanningError:
        oracle_s = None
    rates = {n: areas[n] / times[n] for n in times}
    # The agents' private estimate (uncalibrated) against the planner's own time.
    errors = [abs(piece_time_estimate(config, config.vehicle(n),
                                      survey.frame.point_to_local(starts[n]),
                                      survey.no_fly_m[n])(Piece(vp.sub_area_m)).total_s
                  / times[n] - 1.0) for n, vp in plan.vehicles.items()]
    row.update(
        outcome=agreement.outcome.value,
        makespan_s=round(makespan, 1),
        balanced_bound_s=round(bound, 1),
        ratio=round(makespan / bound, 4),
        oracle_makespan_s=None if oracle_s is None else round(oracle_s, 1),
        even_split_makespan_s=_try(even_split_s, config, survey, starts),
        capability_split_makespan_s=_try(capability_split_s, config, survey, starts),
        darp_makespan_s=(_try(darp_split_s, config, survey, starts, rates)
                         if case.agents <= DARP_AGENTS_MAX else None),
        pieces_max=max(len(getattr(vp.sub_area_m, "geoms", [vp.sub_area_m]))
                       for vp in plan.vehicles.values()),
        # The smallest piece against the mean one: a sliver is a vehicle flying its whole
        # way out and back for next to nothing.
        smallest_piece_of_mean=round(min(areas.values()) * len(areas) / sum(areas.values()), 4),
        idle=len(config.vehicles) - len(plan.vehicles),
        covered_fraction=round(covered, 5),
        outside_m=round(sum(_outside_m(survey, vp.mission.waypoints_m,
                                       config.vehicle(n).turnaround_m)
                            for n, vp in plan.vehicles.items()), 2),
        negotiation_s=round(agreement.wall_time_s, 3),
        agreement_s=round(agreed_s, 3),
        partition_error=round(abs(union.area - survey.area_m.area) / survey.area_m.area
                              + overlap / survey.area_m.area, 9),
        steps=agreement.steps,
        estimate_error=round(max(errors), 4),
    )
    return row


def summary(rows: list[dict]) -> dict:
    agreed = [r for r in rows if r.get("outcome") == "agreed"]
    ratios = [r["ratio"] for r in agreed]
    oracle = [r["makespan_s"] / r["oracle_makespan_s"] for r in agreed
              if r.get("oracle_makespan_s")]
    return {
        "cases": rows,
        "worst_ratio": max(ratios, default=None),
        "median_ratio": statistics.median(ratios) if ratios else None,
        "worst_oracle_ratio": round(max(oracle), 4) if oracle else None,
        "agreed_fraction": len(agreed) / len(rows) if rows else 0.0,
        "estimate_error_max": max((r["estimate_error"] for r in agreed), default=None),
        "coverage_min": min((r["covered_fraction"] for r in agreed), default=None),
        "smallest_piece_of_mean_min": min((r["smallest_piece_of_mean"] for r in agreed),
                                          default=None),
        "hundred_agreement_s_max": max((r["agreement_s"] for r in agreed
                                        if r["agents"] == 100), default=None),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--quick", action="store_true", help="8 small cases, for development")
    args = parser.parse_args(argv)
    rows = []
    began = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for case in suite(args.quick):
            row = run_case(Path(tmp), case)
            rows.append(row)
            # With --json the one object comes at the end; the cases as they finish go
            # to stderr (a full run takes minutes).
            print(json.dumps(row), flush=True, file=sys.stderr if args.json else sys.stdout)
    result = summary(rows)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    print(f"{len(rows)} cases in {time.perf_counter() - began:.0f} s: agreed "
          f"{result['agreed_fraction']:.3f}, ratio worst {result['worst_ratio']} median "
          f"{result['median_ratio']}, worst makespan / oracle {result['worst_oracle_ratio']}")
    hundred = [r for r in rows if r["agents"] == 100 and "negotiation_s" in r]
    if hundred:
        print(f"100 agents (worst): bargains {max(r['negotiation_s'] for r in hundred):.2f} s, "
              f"agreement with its planned missions {max(r['agreement_s'] for r in hundred):.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
