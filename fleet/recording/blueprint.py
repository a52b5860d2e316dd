"""The saved layout of a fleet-bridge recording in the Rerun viewer.

Left: the map (area, no-fly zones, sub-areas, mission waypoints and flown tracks, one
colour per vehicle). Right, in tabs: the negotiation timeline, telemetry, upload progress
and coverage; below them the event log. Views select entities by the paths of
:mod:`fleet.recording.schema`, so the blueprint does not depend on the vehicles.

>>> blueprint = build_blueprint()
>>> type(blueprint).__name__
'Blueprint'
"""

from __future__ import annotations

import rerun.blueprint as rrb

from . import schema


def _negotiation_tab() -> rrb.Container:
    return rrb.Vertical(
        rrb.TimeSeriesView(
            origin=schema.NEGOTIATION, name="Shares: claimed (thick) and predicted (thin)",
            contents=["$origin/claimed_share/**", "$origin/predicted_share/**"],
        ),
        rrb.TimeSeriesView(
            origin=schema.NEGOTIATION, name="G / dim(T), overlap and uncovered fractions",
            contents=[schema.NEG_G_OVER_DIM_T, schema.NEG_OVERLAP, schema.NEG_UNCOVERED],
        ),
        rrb.TextLogView(origin=schema.NEG_MESSAGES, name="Negotiation messages"),
        row_shares=[3, 2, 2],
        name="Negotiation",
    )


def _telemetry_tab() -> rrb.Container:
    titles = {
        schema.ALTITUDE_M: "Relative altitude (m)",
        schema.GROUND_SPEED_M_S: "Ground speed (m/s)",
        schema.BATTERY_PERCENT: "Battery (%)",
        schema.CURRENT_ITEM: "Current mission item",
    }
    return rrb.Grid(
        *(rrb.TimeSeriesView(origin=f"{schema.TELEMETRY}/{quantity}", name=titles[quantity])
          for quantity in schema.TELEMETRY_QUANTITIES),
        grid_columns=2,
        name="Telemetry",
    )


def _upload_tab() -> rrb.Container:
    return rrb.Vertical(
        rrb.TimeSeriesView(origin=schema.UPLOAD, name="Upload progress (fraction of items)",
                           contents="$origin/progress_fraction/**"),
        rrb.TimeSeriesView(origin=schema.COVERAGE, name="Area covered by flown tracks"),
        name="Upload & coverage",
    )


def build_blueprint(active_timeline: str = schema.TIMELINE_TIME) -> rrb.Blueprint:
    """The blueprint saved into every recording; ``active_timeline`` is the one the time
    panel opens on (``time`` for flights, ``negotiation_step`` for a plan)."""
    if active_timeline not in (schema.TIMELINE_TIME, schema.TIMELINE_STEP):
        raise ValueError(f"build_blueprint: active_timeline={active_timeline!r} must be "
                         f"{schema.TIMELINE_TIME!r} or {schema.TIMELINE_STEP!r}")
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.MapView(origin=schema.MAP, name="Survey map",
                        background=rrb.MapProvider.OpenStreetMap),
            rrb.Vertical(
                rrb.Tabs(_negotiation_tab(), _telemetry_tab(), _upload_tab(),
                         active_tab=0 if active_timeline == schema.TIMELINE_STEP else 1),
                rrb.TextLogView(origin=schema.EVENTS, name="Events"),
                row_shares=[3, 1],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=active_timeline),
        collapse_panels=False,
    )
