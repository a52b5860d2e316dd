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
Exit status 1 when a floor fails.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Polygon, box

from missions.coverage import SwathSpacing, plan_survey
from missions.coverage.footprint import covered_fraction
from missions.coverage.geometry import length_outside_m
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
    return {"rows": rows, "naive_bounding_lines_u_shape": naive, "floors": floors(rows)}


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
