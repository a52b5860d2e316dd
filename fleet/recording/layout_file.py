"""``python -m fleet.recording.layout_file RUN.rrd OUT.rbl``: the layout of a recording
with other tabs open, as a blueprint file the viewer loads beside the recording
(``rerun RUN.rrd OUT.rbl``); tools/screenshot_review.sh takes its pictures with it.
"""

from __future__ import annotations

import argparse
import sys

import fleet.recording.schema as schema
from fleet.recording.blueprint import INFO_TABS, PLOT_TABS, build_blueprint
from fleet.recording.errors import RecordingError
from fleet.recording.review import read_run


def main(argv: list[str] | None = None) -> int:
    """Write the blueprint file; 0, or 2 with a one-line error for a bad recording."""
    parser = argparse.ArgumentParser(prog="python -m fleet.recording.layout_file",
                                     description=main.__doc__)
    parser.add_argument("recording", metavar="RUN.rrd")
    parser.add_argument("out", metavar="OUT.rbl")
    parser.add_argument("--info-tab", default="Legend", choices=INFO_TABS)
    parser.add_argument("--plots-tab", default=None, choices=PLOT_TABS)
    parser.add_argument("--focus", default="map", choices=("map", "plots"))
    args = parser.parse_args(argv)
    try:
        review = read_run(args.recording)
    except RecordingError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    flew = bool(review.flights) or bool(review.uploads)
    spans = review.negotiation.time_span_s
    blueprint = build_blueprint(
        negotiation_time_s=spans, area_rings_latlon=review.area_rings_latlon,
        info_tab=args.info_tab, focus=args.focus,
        plots_tab=args.plots_tab or ("Telemetry" if flew or spans is None else "Negotiation"))
    blueprint.save(schema.APPLICATION_ID, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
