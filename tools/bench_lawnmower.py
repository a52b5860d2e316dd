"""Benchmark the lawnmower pipeline against Fields2Cover's figures (issue 3 §4).

Run:  python tools/bench_lawnmower.py           (a table and the floors)
      python tools/bench_lawnmower.py --json    (one JSON object with a list ``rows``)

Reference figures (Fields2Cover 2.1, 10 m swath, no headland, Dubins turns, radius 5 m):
rectangle 200 × 120 m: 12 passes, 11 turns, 2400 m of swath, 2572.8 m of path;
L-shape: 12 passes, 1800 m of swath, 1972.8 m; U-shape without decomposition: 1449.5 m
of the path outside the field. Ours is planned twice per shape: as a fixed-wing
(minimum turn radius 5 m, the reference's turn model; its path is compared) and as a
multicopter (radius 0, stops at corners, boundary spurs for full coverage). The
waypoint-leg floors (outside, in holes, coverage) are checked on both missions.

Also shown: QGroundControl's plain "bounding lines, keep the two farthest crossings"
planner on the U-shape, at 0° (passes along the base, crossing the notch) and 90°.

Flight model (issue 8): a fixed wing (22 m/s, R = V²/(g·tan 45°) = 49.4 m, 60 m swath
with 10 % side overlap, 150 m of turn room) and an ArduCopter (10 m/s, 35 m swath) on
the demo field and on a 1500 × 900 m field with a pond digitised every ~4 m: passes,
shortest leg, spurs, planned coverage, and the predicted time under the new flight
model (``missions/flight_model.py``, the plan a real autopilot flies) beside the old
estimate (the reference-model plan timed as before: Dubins chains through every
transit corner for the wing, length / v + v / a per corner over 10° for the copter).
Exit status 1 when a floor fails.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Polygon, box

from missions.coverage import SwathSpacing, plan_survey
from missions.coverage.footprint import covered_fraction
from missions.coverage.geometry import length_outside_m, polygons_of
from missions.coverage.pipeline import plan_cells
from missions.coverage.route import Route, flown_length_m, pass_poses
from missions.coverage.turns import DubinsTurns, turn_model_for
from missions.files import read_area
from missions.flight_model import FixedWingModel, MultirotorModel, turn_radius_for
from missions.geodesy import LocalFrame
from missions.mission import SurveyMission

FIXED_WING_RADIUS_M = 5.0
TIMING_RUNS = 3


def shapes() -> list[dict]:
    """The benchmark shapes with their swath and the reference figures."""
    hole_a = box(150.0, 250.0, 400.0, 450.0)
    hole_b = affinity.rotate(box(600.0, 550.0, 800.0, 750.0), 30.0, origin="center")
    field_1km2 = box(0.0, 0.0, 1000.0, 1000.0).difference(hole_a).difference(hole_b)
    return [
        {
            "shape": "rectangle 200x120",
            "area": box(0.0, 0.0, 200.0, 120.0),
            "swath_m": 10.0,
            "reference": {"passes": 12, "turns": 11, "swath_m": 2400.0, "path_m": 2572.8},
        },
        {
            "shape": "L-shape",
            "area": Polygon([(0, 0), (200, 0), (200, 60), (100, 60), (100, 120), (0, 120)]),
            "swath_m": 10.0,
            "reference": {"passes": 12, "swath_m": 1800.0, "path_m": 1972.8},
        },
        {
            "shape": "U-shape",
            "area": Polygon(
                [(0, 0), (200, 0), (200, 120), (140, 120), (140, 40), (60, 40), (60, 120), (0, 120)]
            ),
            "swath_m": 10.0,
            "reference": {"outside_m": 1449.5},
        },
        {
            "shape": "1 km2, two holes",
            "area": field_1km2,
            "swath_m": 5.0,
            "reference": {},
        },
    ]


def timed_plan(area, swath_m: float, radius_m: float) -> tuple[SurveyMission, float]:
    """The plan and its median planning time over :data:`TIMING_RUNS` runs."""
    times, survey = [], None
    for _ in range(TIMING_RUNS):
        started = time.perf_counter()
        survey = plan_survey(
            area,
            SwathSpacing(swath_m),
            start_m=(0.0, 0.0),
            altitude_m=40.0,
            speed_m_s=12.0,
            min_turn_radius_m=radius_m,
        )
        times.append(time.perf_counter() - started)
    assert survey is not None
    return survey, statistics.median(times)


def max_sampled_distance_m(points_m: np.ndarray, area) -> float:
    """Largest distance from the area of points every 0.25 m along the waypoint legs.

    An overlay-free cross-check of ``outside_m``/``in_holes_m`` (a point in a hole is
    away from the area too): point-to-polygon distance needs no noding.
    """
    chunks = [points_m[:1]]
    for a, b in zip(points_m[:-1], points_m[1:], strict=True):
        count = max(1, math.ceil(math.dist(a, b) / 0.25))
        chunks.append(a + (b - a) * (np.arange(1, count + 1) / count)[:, None])
    samples = np.vstack(chunks)
    return float(np.max(shapely.distance(area, shapely.points(samples))))


def naive_bounding_lines(area: Polygon, swath_m: float, angle_deg: float) -> dict:
    """QGroundControl's method: lines across the bounding box, first to last crossing."""
    rotated = affinity.rotate(area, -angle_deg, origin=(0, 0))
    minx, miny, maxx, maxy = rotated.bounds
    ys = np.arange(miny + 0.5 * swath_m, maxy, swath_m)
    passes = []
    for index, y in enumerate(ys):
        crossing = rotated.intersection(LineString([(minx - 1, y), (maxx + 1, y)]))
        if crossing.is_empty:
            continue
        xs = shapely.get_coordinates(crossing)[:, 0]
        a, b = (xs.min(), xs.max()) if index % 2 == 0 else (xs.max(), xs.min())
        passes.append([(a, y), (b, y)])
    path_rotated = np.array([point for segment in passes for point in segment])
    path = np.asarray(affinity.rotate(LineString(path_rotated), angle_deg, origin=(0, 0)).coords)
    line = LineString(path)
    return {
        "angle_deg": angle_deg,
        "passes": len(passes),
        "path_m": line.length,
        "outside_m": length_outside_m(line, area),
        # Legs alternate: pass, connection, pass, ...
        "covered_fraction": covered_fraction(
            [path], area, swath_m, [np.arange(len(path) - 1) % 2 == 0]
        ),
    }


DEMO_AREA = Path(__file__).resolve().parent.parent / "fleet" / "data" / "demo_area.geojson"
WING_SPEED_M_S = 22.0
WING_RADIUS_M = turn_radius_for(WING_SPEED_M_S, 45.0)
WING_TURN_ROOM_M = 150.0
COPTER_SPEED_M_S = 10.0
ALTITUDE_M = 50.0


def model_fields() -> list[tuple[str, Polygon]]:
    """The demo field (local metres) and a field with a pond digitised every ~4 m."""
    polygons = read_area(DEMO_AREA)
    frame = LocalFrame.for_polygons(list(polygons))
    demo = shapely.union_all([frame.polygon_to_local(p) for p in polygons])
    pond = shapely.Point(700.0, 450.0).buffer(120.0, quad_segs=48)
    return [("demo field", demo), ("1500x900 with pond", box(0, 0, 1500, 900).difference(pond))]


def legacy_time_s(route: Route, radius_m: float, speed_m_s: float,
                  acceleration_m_s2: float = 2.5) -> float:
    """The estimate before the flight model, as missions/coverage/estimates.py had it."""
    points = route.points_m
    if radius_m == 0.0:
        deltas = np.diff(points, axis=0)
        deltas = deltas[np.hypot(*deltas.T) > 1e-6]
        headings = np.arctan2(deltas[:, 1], deltas[:, 0])
        change = np.abs((np.diff(headings) + math.pi) % (2.0 * math.pi) - math.pi)
        corners = int(np.count_nonzero(change > math.radians(10.0)))
        return route.length_m / speed_m_s + corners * speed_m_s / acceleration_m_s2
    turns = DubinsTurns(radius_m)

    def chain(corners: np.ndarray, first: float | None, last: float | None) -> float:
        poses = []
        for index, point in enumerate(corners):
            if index == 0 and first is not None:
                heading = first
            elif index == len(corners) - 1:
                heading = last if last is not None else math.atan2(
                    *(point - corners[index - 1])[::-1])
            else:
                heading = math.atan2(*(corners[index + 1] - point)[::-1])
            poses.append((float(point[0]), float(point[1]), heading))
        return sum(turns.length_m(a, b) for a, b in zip(poses[:-1], poses[1:], strict=True))

    total, previous_index, previous_heading = 0.0, 0, None
    for (first, last), path in zip(route.cell_spans, route.cell_paths, strict=True):
        poses = pass_poses(path)
        total += chain(points[previous_index : first + 1], previous_heading, poses[0][0][2])
        total += flown_length_m(path, turns)
        previous_index, previous_heading = last, poses[-1][1][2]
    total += chain(points[previous_index:], previous_heading, None)
    return total / speed_m_s


def flight_model_rows() -> list[dict]:
    """Per field and airframe: the new plan and model beside the old estimate."""
    rows = []
    wing_model = FixedWingModel(speed_m_s=WING_SPEED_M_S, turn_radius_m=WING_RADIUS_M)
    copter_model = MultirotorModel.ardupilot(COPTER_SPEED_M_S)
    for field_name, area in model_fields():
        start = tuple(float(c) for c in np.asarray(polygons_of(area)[0].exterior.coords)[0])
        for airframe, model, spacing, radius, room in (
            ("fixed wing", wing_model, SwathSpacing(60.0, overlap=0.1), WING_RADIUS_M,
             WING_TURN_ROOM_M),
            ("copter", copter_model, SwathSpacing(35.0), 0.0, 0.0),
        ):
            started = time.perf_counter()
            mission = plan_survey(area, spacing, start, altitude_m=ALTITUDE_M,
                                  speed_m_s=model.speed_m_s, min_turn_radius_m=radius,
                                  turnaround_m=room, flight_model=model)
            plan_s = time.perf_counter() - started
            width = spacing.resolve(ALTITUDE_M).swath_width_m
            old_route = plan_cells(area, width, start, turn_model_for(radius),
                                   spurs=radius == 0.0, turnaround_m=room)
            old = plan_survey(area, spacing, start, altitude_m=ALTITUDE_M,
                              speed_m_s=model.speed_m_s, min_turn_radius_m=radius,
                              turnaround_m=room, simplify_m=0.0).estimates
            e = mission.estimates
            rows.append({
                "field": field_name,
                "airframe": airframe,
                "passes": e.passes,
                "passes_old": old.passes,
                "shortest_leg_m": round(e.shortest_leg_m, 2),
                "shortest_leg_m_old": round(old.shortest_leg_m, 2),
                "spurs": e.spur_count,
                "spurs_old": old.spur_count,
                "predicted_s": round(e.flight_time_s, 1),
                "predicted_s_old": round(legacy_time_s(old_route, radius, model.speed_m_s), 1),
                "planned_coverage": round(e.covered_fraction, 5),
                "planned_coverage_old": round(old.covered_fraction, 5),
                "outside_m": round(e.outside_m, 3),
                "turn_room_used_m": round(e.turnaround_outside_m, 1),
                "in_holes_m": round(e.in_holes_m, 3),
                "plan_time_s": round(plan_s, 3),
            })
    return rows


def run() -> dict:
    rows = []
    for spec in shapes():
        area, swath_m, reference = spec["area"], spec["swath_m"], spec["reference"]
        fixed_wing, time_fixed_wing = timed_plan(area, swath_m, FIXED_WING_RADIUS_M)
        copter, time_copter = timed_plan(area, swath_m, 0.0)
        fw, mc = fixed_wing.estimates, copter.estimates
        rows.append(
            {
                "shape": spec["shape"],
                "swath_width_m": swath_m,
                "cells": len(fixed_wing.cells_m),
                "passes": fw.passes,
                "passes_reference": reference.get("passes"),
                "turns": fw.turns,
                "swath_length_m": round(fw.swath_length_m, 1),
                "path_m": round(fw.flown_survey_length_m, 1),
                "path_m_reference": reference.get("path_m"),
                "path_m_multicopter": round(mc.survey_path_length_m, 1),
                "mission_path_m_multicopter": round(mc.path_length_m, 1),
                "outside_m": round(max(fw.outside_m, mc.outside_m), 6),
                "outside_m_reference": reference.get("outside_m"),
                "in_holes_m": round(max(fw.in_holes_m, mc.in_holes_m), 6),
                "max_sampled_distance_outside_m": max(
                    max_sampled_distance_m(fixed_wing.waypoints_m, area),
                    max_sampled_distance_m(copter.waypoints_m, area),
                ),
                "covered_fraction": round(mc.covered_fraction, 6),
                "covered_fraction_fixed_wing": round(fw.covered_fraction, 6),
                "turn_arcs_outside_m_fixed_wing": round(fw.turn_outside_m, 1),
                "flight_time_s_multicopter": round(mc.flight_time_s, 1),
                "flight_time_s_fixed_wing": round(fw.flight_time_s, 1),
                "plan_time_s": round(max(time_fixed_wing, time_copter), 4),
            }
        )
    u_shape = next(spec for spec in shapes() if spec["shape"] == "U-shape")
    naive = [
        naive_bounding_lines(u_shape["area"], u_shape["swath_m"], angle) for angle in (0.0, 90.0)
    ]
    models = flight_model_rows()
    return {"rows": rows, "naive_bounding_lines_u_shape": naive, "flight_model": models,
            "floors": floors(rows) + flight_model_floors(models)}


def flight_model_floors(rows: list[dict]) -> list[dict]:
    """The flight-model plans never fly over a hole nor outside without permission."""
    results = []
    for row in rows:
        name = f"{row['field']} ({row['airframe']})"
        results.append(_floor(name, "0 m of waypoint path in holes", row["in_holes_m"] <= 1e-6))
        results.append(_floor(name, "0 m outside but the allowed turn room",
                              row["outside_m"] <= 1e-6))
    return results


def floors(rows: list[dict]) -> list[dict]:
    """Each floor of issue 3 §4 with the figure it was judged on."""
    results = []
    for row in rows:
        name = row["shape"]
        if row["passes_reference"] is not None:
            results.append(
                _floor(name, "passes <= reference", row["passes"] <= row["passes_reference"])
            )
        if row["path_m_reference"] is not None:
            limit = 1.02 * row["path_m_reference"]
            results.append(_floor(name, "path within 2 % of reference", row["path_m"] <= limit))
        results.append(_floor(name, "0 m of waypoint path outside", row["outside_m"] <= 1e-6))
        results.append(_floor(name, "0 m of waypoint path in holes", row["in_holes_m"] <= 1e-6))
        results.append(
            _floor(
                name,
                "sampled path points within 1 µm of the area",
                row["max_sampled_distance_outside_m"] <= 1e-6,
            )
        )
        results.append(_floor(name, "covered fraction >= 99.9 %", row["covered_fraction"] >= 0.999))
        if name.startswith("1 km2"):
            results.append(_floor(name, "planned in < 0.5 s", row["plan_time_s"] < 0.5))
    return results


def _floor(shape: str, what: str, ok: bool) -> dict:
    return {"shape": shape, "floor": what, "ok": bool(ok)}


def _fmt(value, digits: int = 1) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def print_table(result: dict) -> None:
    header = (
        f"{'shape':18} {'cells':>5} {'passes':>6} {'ref':>4} {'swath m':>9} {'path m':>9} "
        f"{'ref m':>8} {'copter m':>9} {'out m':>6} {'holes m':>7} {'covered':>8} "
        f"{'cov FW':>7} {'plan s':>7}"
    )
    print(header)
    print("-" * len(header))
    for row in result["rows"]:
        print(
            f"{row['shape']:18} {row['cells']:>5} {row['passes']:>6} {_fmt(row['passes_reference']):>4} "
            f"{row['swath_length_m']:>9.1f} {row['path_m']:>9.1f} {_fmt(row['path_m_reference']):>8} "
            f"{row['path_m_multicopter']:>9.1f} {row['outside_m']:>6.3f} {row['in_holes_m']:>7.3f} "
            f"{100 * row['covered_fraction']:>7.3f}% {100 * row['covered_fraction_fixed_wing']:>6.2f}% "
            f"{row['plan_time_s']:>7.3f}"
        )
    print()
    print("path m: fixed-wing turn model (Dubins, r = 5 m), first pass to last, as the reference;")
    print("copter m: the same survey as a multicopter (radius 0); cov FW: fixed-wing footprint.")
    print()
    print("U-shape, plain bounding-lines planner (QGroundControl's method) vs ours:")
    ours = next(row for row in result["rows"] if row["shape"] == "U-shape")
    for naive in result["naive_bounding_lines_u_shape"]:
        print(
            f"  naive at {naive['angle_deg']:>4.0f}°: {naive['passes']} passes, outside "
            f"{naive['outside_m']:.1f} m, covered {100 * naive['covered_fraction']:.3f}%"
        )
    print(
        f"  ours           : {ours['passes']} passes, outside {ours['outside_m']:.3f} m, covered "
        f"{100 * ours['covered_fraction']:.3f}%  (Fields2Cover without decomposition: "
        f"{ours['outside_m_reference']} m outside)"
    )
    print()
    print("Flight model (new plan + new model | old estimate on the reference plan):")
    print(f"  {'field':20} {'airframe':10} {'passes':>9} {'short leg m':>13} {'spurs':>7} "
          f"{'predicted s':>15} {'coverage':>17}")
    for row in result["flight_model"]:
        print(f"  {row['field']:20} {row['airframe']:10} {row['passes']:>4}|{row['passes_old']:<4} "
              f"{row['shortest_leg_m']:>6.1f}|{row['shortest_leg_m_old']:<6.1f} "
              f"{row['spurs']:>3}|{row['spurs_old']:<3} "
              f"{row['predicted_s']:>7.0f}|{row['predicted_s_old']:<7.0f} "
              f"{100 * row['planned_coverage']:>7.3f}|{100 * row['planned_coverage_old']:<7.3f}")
    print()
    failed = [f for f in result["floors"] if not f["ok"]]
    print(f"floors: {len(result['floors']) - len(failed)}/{len(result['floors'])} met")
    for floor in failed:
        print(f"  FAILED {floor['shape']}: {floor['floor']}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    result = run()
    if args.json:
        print(json.dumps(result, indent=2, allow_nan=False, default=_json_default))
    else:
        print_table(result)
    return 0 if all(f["ok"] for f in result["floors"]) else 1


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    raise TypeError(f"not JSON serialisable: {value!r}")


if __name__ == "__main__":
    sys.exit(main())
