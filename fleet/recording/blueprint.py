"""The saved layout of a fleet-bridge recording in the Rerun viewer.

Left, most of the window: the map (area, holes, private no-fly zones, pieces, planned
paths, flown tracks, gaps; one colour per vehicle). Right, top: the legend that says which
colour is which vehicle and what each line style means, with planned-against-flown, the
run summary and the run's tables in tabs beside it. Right, middle: the negotiation,
telemetry, and upload/coverage plots in tabs. Right, bottom: the event log.

Views select entities by the paths of :mod:`fleet.recording.schema`, so the blueprint does
not depend on the vehicles; :func:`view_contents` lists what each view selects, and
:func:`shown_by` says whether an entity path is in one of them (the tests check every
logged entity against it).

>>> blueprint = build_blueprint()
>>> type(blueprint).__name__
'Blueprint'
>>> shown_by("/telemetry/altitude_m/quad", view_contents())
'Altitude (m)'
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import rerun.blueprint as rrb

import fleet.recording.schema as schema

# Tabs on the right, by name, for build_blueprint(info_tab=..., plots_tab=...).
INFO_TABS = ("Legend", "Plan vs flown", "Run summary", "Run tables")
PLOT_TABS = ("Negotiation", "Telemetry", "Upload & coverage")
# The map opens zoomed so that the area fills this much of the map view's width, in a
# window this wide (points; tools/screenshot_review.sh's size).
AREA_FILLS = 0.8
WINDOW_WIDTH_PT = 1600.0
# Extra room around the negotiation on the time timeline, so its first and last steps
# are not drawn on the plot's edges.
_NEGOTIATION_PAD_S = 0.05

_TELEMETRY_TITLES = {
    schema.ALTITUDE_M: "Altitude (m)",
    schema.GROUND_SPEED_M_S: "Speed (m/s)",
    schema.BATTERY_PERCENT: "Battery (%)",
    schema.CURRENT_ITEM: "Mission item",
}
# Every view: (class, name, origin, contents). One table, read by the builder and by
# shown_by, so the test of "every entity is in some view" checks the real layout.
_VIEWS: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ("Map", "Survey map", schema.MAP, ("$origin/**",)),
    ("TextDocument", "Legend", schema.RUN_LEGEND, ("$origin",)),
    ("TextDocument", "Plan vs flown", schema.PLAN_VS_FLOWN, ("$origin",)),
    ("TextDocument", "Run summary", schema.RUN_SUMMARY, ("$origin",)),
    ("Dataframe", "Run tables", "/", (schema.RUN_INFO, schema.RUN_RECORDER, "/missions/**",
                                      "/upload/result/**", schema.NEG_AGREEMENT)),
    ("TimeSeries", "Shares: claimed (thick), predicted (thin), agreed (dots)",
     schema.NEGOTIATION, ("$origin/claimed_share/**", "$origin/predicted_share/**",
                          "$origin/agreed_share/**")),
    ("TimeSeries", "G/dim(T) white, overlap red, uncovered yellow", schema.NEGOTIATION,
     (schema.NEG_G_OVER_DIM_T, schema.NEG_OVERLAP, schema.NEG_UNCOVERED)),
    ("TextLog", "Negotiation messages", schema.NEG_MESSAGES, ("$origin",)),
    *(("TimeSeries", _TELEMETRY_TITLES[quantity], f"{schema.TELEMETRY}/{quantity}",
       ("$origin/**",)) for quantity in schema.TELEMETRY_QUANTITIES),
    ("TimeSeries", "Upload progress (fraction of items)", schema.UPLOAD,
     ("$origin/progress_fraction/**",)),
    ("TimeSeries", "Area covered by flown tracks", schema.COVERAGE, ("$origin/**",)),
    ("TextLog", "Events", schema.EVENTS, ("$origin",)),
)


def view_contents() -> list[tuple[str, str, list[str]]]:
    """(class, name, entity-path patterns with ``$origin`` filled in) of every view."""
    return [(cls, name, [pattern.replace("$origin", origin.rstrip("/") or "")
                         for pattern in contents])
            for cls, name, origin, contents in _VIEWS]


def shown_by(entity_path: str, views: list[tuple[str, str, list[str]]]) -> str | None:
    """The name of the first view whose contents select ``entity_path``, else None.

    Patterns as Rerun's entity filters: ``/a/**`` is ``/a`` and everything below it.
    """
    for _cls, name, patterns in views:
        for pattern in patterns:
            if pattern.endswith("/**"):
                root = pattern[:-3]
                if entity_path == root or entity_path.startswith(root + "/") or root == "":
                    return name
            elif entity_path == pattern:
                return name
    return None


def map_zoom(rings_latlon: Sequence[Sequence[Sequence[float]] | np.ndarray],
             width_px: float) -> float | None:
    """The web-map zoom level at which the rings' extent fills about ``width_px`` points
    (a zoom-0 tile of 256 points spans the equator's 40 075 km).

    >>> round(map_zoom([[(40.45, -3.751), (40.456, -3.740)]], 600.0), 1)
    16.2
    """
    points = np.asarray([p for ring in rings_latlon for p in ring], dtype=np.float64)
    if len(points) < 2:
        return None
    lat0 = math.radians(float(points[:, 0].mean()))
    height_m = (points[:, 0].max() - points[:, 0].min()) * 111_320.0
    width_m = (points[:, 1].max() - points[:, 1].min()) * 111_320.0 * math.cos(lat0)
    extent_m = max(width_m, height_m, 1.0)
    metres_per_point_at_zoom_0 = 40_075_016.7 * math.cos(lat0) / 256.0
    return float(np.clip(math.log2(metres_per_point_at_zoom_0 * width_px / extent_m), 1, 19))


def _view(name: str, time_ranges: rrb.VisibleTimeRange | None = None,
          zoom: float | None = None) -> rrb.View:
    cls, _name, origin, contents = next(view for view in _VIEWS if view[1] == name)
    if cls == "Map":
        return rrb.MapView(origin=origin, name=name, background=rrb.MapProvider.OpenStreetMap,
                           zoom=zoom)
    if cls == "TextDocument":
        return rrb.TextDocumentView(origin=origin, contents=list(contents), name=name)
    if cls == "Dataframe":
        return rrb.DataframeView(origin=origin, contents=list(contents), name=name)
    if cls == "TextLog":
        # One time column (the run's), no entity-path column: the view's name says it.
        return rrb.TextLogView(
            origin=origin, contents=list(contents), name=name,
            # The viewer draws the time column a few characters wide and cuts it; every
            # line starts with its run time instead (the recorder writes it).
            columns=rrb.TextLogColumns(
                timeline_columns=[rrb.components.TimelineColumn(schema.TIMELINE_TIME,
                                                                visible=False),
                                  rrb.components.TimelineColumn(schema.TIMELINE_STEP,
                                                                visible=False)],
                text_log_columns=[
                    rrb.components.TextLogColumn("LogLevel"),
                    rrb.components.TextLogColumn("Body"),
                    rrb.components.TextLogColumn("EntityPath", visible=False)]))
    # Series are named in the legend document; a plot legend would sit over the data.
    return rrb.TimeSeriesView(origin=origin, contents=list(contents), name=name,
                              plot_legend=rrb.PlotLegend(visible=False),
                              time_ranges=time_ranges)


def _negotiation_tab(negotiation_time_s: tuple[float, float] | None) -> rrb.Container:
    ranges = None
    if negotiation_time_s is not None:
        # On `time` the negotiation takes a moment of the run: show that moment.
        start, end = negotiation_time_s
        ranges = rrb.VisibleTimeRange(
            schema.TIMELINE_TIME,
            start=rrb.TimeRangeBoundary.absolute(seconds=max(0.0, start - _NEGOTIATION_PAD_S)),
            end=rrb.TimeRangeBoundary.absolute(seconds=end + _NEGOTIATION_PAD_S))
    return rrb.Vertical(
        _view("Shares: claimed (thick), predicted (thin), agreed (dots)", ranges),
        _view("G/dim(T) white, overlap red, uncovered yellow", ranges),
        _view("Negotiation messages"),
        row_shares=[3, 2, 2],
        name="Negotiation",
    )


def build_blueprint(active_timeline: str = schema.TIMELINE_TIME, *,
                    negotiation_time_s: tuple[float, float] | None = None,
                    area_rings_latlon: Sequence[Sequence[Sequence[float]] | np.ndarray] = (),
                    info_tab: str = "Legend", plots_tab: str | None = None,
                    focus: str = "map") -> rrb.Blueprint:
    """The blueprint saved into every recording.

    ``active_timeline`` is the one the time panel opens on (recordings open on ``time``,
    which holds everything, the negotiation too); ``negotiation_time_s`` (first, last
    step's run time) zooms the negotiation plots on it on the ``time`` timeline;
    ``area_rings_latlon``
    zooms the map on the area; ``info_tab`` and ``plots_tab`` choose the open tabs (plots:
    negotiation for a plan, else telemetry); ``focus="plots"`` gives the plots half the
    window instead of the map most of it.
    """
    if focus not in ("map", "plots"):
        raise ValueError(f"build_blueprint: focus={focus!r} must be 'map' or 'plots'")
    if active_timeline not in (schema.TIMELINE_TIME, schema.TIMELINE_STEP):
        raise ValueError(f"build_blueprint: active_timeline={active_timeline!r} must be "
                         f"{schema.TIMELINE_TIME!r} or {schema.TIMELINE_STEP!r}")
    if info_tab not in INFO_TABS:
        raise ValueError(f"build_blueprint: info_tab={info_tab!r} must be one of "
                         f"{', '.join(INFO_TABS)}")
    if plots_tab is None:
        plots_tab = "Negotiation" if active_timeline == schema.TIMELINE_STEP else "Telemetry"
    if plots_tab not in PLOT_TABS:
        raise ValueError(f"build_blueprint: plots_tab={plots_tab!r} must be one of "
                         f"{', '.join(PLOT_TABS)}")
    telemetry = rrb.Grid(*(_view(_TELEMETRY_TITLES[q]) for q in schema.TELEMETRY_QUANTITIES),
                         grid_columns=2, name="Telemetry")
    upload = rrb.Vertical(_view("Upload progress (fraction of items)"),
                          _view("Area covered by flown tracks"), name="Upload & coverage")
    plots = (_negotiation_tab(negotiation_time_s), telemetry, upload)
    map_share, side_share = (3, 2) if focus == "map" else (1, 1)
    return rrb.Blueprint(
        rrb.Horizontal(
            _view("Survey map", zoom=map_zoom(
                area_rings_latlon, AREA_FILLS * WINDOW_WIDTH_PT * map_share
                / (map_share + side_share))),
            rrb.Vertical(
                rrb.Tabs(*(_view(name) for name in INFO_TABS),
                         active_tab=INFO_TABS.index(info_tab)),
                rrb.Tabs(*plots, active_tab=PLOT_TABS.index(plots_tab)),
                _view("Events"),
                # Room for the legend's two tables and for ten event lines.
                row_shares=[6, 18, 7] if focus == "plots" else
                [13, 8, 9] if plots_tab != "Negotiation" else [12, 15, 4],
            ),
            column_shares=[map_share, side_share],
        ),
        # The blueprint tree and the selection panel take a third of the window and say
        # nothing a reader needs: closed (the viewer's menu opens them).
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        # Collapsed to its play bar (the map gets the height), and following: a recording
        # opens at its end, with everything flown drawn.
        rrb.TimePanel(timeline=active_timeline, state="collapsed", play_state="following"),
    )

