"""The text documents shown beside the map: the legend, and planned against flown.

The map cannot say which colour is which vehicle, or what a dashed line means; these
Markdown documents do, in the words of the drawing styles of :mod:`fleet.recording.recorder`.

>>> print(legend_markdown([("quad", (230, 159, 0))], {"quad": 1}, has_holes=False)
...       .splitlines()[2])
| quad | orange | 1 private no-fly zone (dashed, orange) |
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import fleet.recording.schema as schema
from fleet.recording.plan_vs_flown import PlanVsFlown


def legend_markdown(vehicles: Sequence[tuple[str, tuple[int, int, int]]],
                    no_fly_zones: Mapping[str, int], has_holes: bool,
                    shares: Mapping[str, float] | None = None) -> str:
    """The legend: one row per vehicle (its colour, its agreed share, its private zones)
    and what each line style on the map means."""
    lines = ["| vehicle | colour | notes |", "|---|---|---|"]
    for name, color in vehicles:
        notes = []
        if shares and name in shares:
            notes.append(f"agreed share {shares[name]:.3f}")
        zones = no_fly_zones.get(name, 0)
        if zones:
            plural = "zone" if zones == 1 else "zones"
            notes.append(f"{zones} private no-fly {plural} (dashed, {schema.color_name(color)})")
        lines.append(f"| {name} | {schema.color_name(color)} | {'; '.join(notes) or '-'} |")
    lines += ["", "| on the map | means |", "|---|---|",
              "| thick white line | the survey area's boundary |"]
    if has_holes:
        lines.append("| blue line | a hole in the area (pond, building): not surveyed |")
    lines += [
        "| wide faint band, vehicle's colour | its piece (sub-area) |",
        "| solid line with dots | its planned path and waypoints |",
        "| thin light line | the track it flew (translucent, over the plan) |",
        "| big dot | where it is at the selected time |",
        "| dashed line, vehicle's colour | that vehicle's own private no-fly zone (the "
        "others may fly over it) |",
        "| magenta outline | a gap: part of the area no track covered (Plan vs flown) |",
    ]
    return "\n".join(lines) + "\n"


def _num(value: float | None, digits: int = 1, scale: float = 1.0) -> str:
    return "-" if value is None else f"{value * scale:.{digits}f}"


def plan_vs_flown_markdown(result: PlanVsFlown) -> str:
    """Planned against flown as Markdown tables (written into the recording on close)."""
    lines = ["# Planned against flown", "",
             "| vehicle | cross-track median m | p95 m | predicted s | flown s | "
             "own piece covered |", "|---|---|---|---|---|---|"]
    for name, v in result.vehicles.items():
        flown = _num(v.flown_flight_time_s)
        if v.vehicle_clock_ratio is not None and v.flown_flight_time_vehicle_s is not None \
                and v.flown_flight_time_vehicle_s != v.flown_flight_time_s:
            flown = (f"{_num(v.flown_flight_time_vehicle_s, 0)} (vehicle clock, "
                     f"{v.vehicle_clock_ratio:.0f}x; {flown} recorded)")
        lines.append(f"| {name} | {_num(v.cross_track_median_m)} | {_num(v.cross_track_p95_m)} "
                     f"| {_num(v.predicted_flight_time_s, 0)} | {flown} | "
                     f"{_num(v.covered_fraction_of_piece, 1, 100.0)} % |")
    lines += ["", f"## Gaps: {len(result.gaps)}, {result.gaps_area_m2:.0f} m² in all", ""]
    if result.gaps:
        lines += ["| # | area m² | centre (lat, lon) |", "|---|---|---|"]
        for index, gap in enumerate(result.gaps[:20], start=1):
            lat, lon = gap.centroid_latlon
            lines.append(f"| {index} | {gap.area_m2:.0f} | {lat:.6f}, {lon:.6f} |")
        if len(result.gaps) > 20:
            lines.append(f"\n... and {len(result.gaps) - 20} smaller ones")
    else:
        lines.append("Every part of the area was covered by some track.")
    lines += ["", "Cross-track error: distance of the flown track, during the survey phase "
              "(first to last waypoint, at survey altitude), from the planned path. Covered: "
              "the flown track at survey altitude, widened by half the swath, inside the "
              "vehicle's own piece."]
    return "\n".join(lines) + "\n"
