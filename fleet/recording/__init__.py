"""The Rerun recording of a run and the reading side of ``fleet review``.

- :class:`Recorder` writes one .rrd per run (atomically: ``.rrd.part`` renamed on close;
  sent at least once a second, so a killed run's ``.rrd.part`` still reads), with a saved
  blueprint (map with its legend, planned against flown, negotiation, telemetry, uploads,
  events) and, on close, the plan-against-flown comparison (:mod:`.plan_vs_flown`).
- :func:`read_run` reads an .rrd (or a killed run's .rrd.part) back with Rerun's own
  reader into a :class:`RunReview`; :func:`format_review` renders it for people,
  ``RunReview.to_json()`` for scripts.
- :func:`open_viewer` runs the native viewer on a file, :func:`serve_web` serves it to a
  browser until Ctrl-C; both on 127.0.0.1 unless told otherwise.

Entity paths and timelines are named in :mod:`fleet.recording.schema`.
"""

from fleet.recording.blueprint import build_blueprint
from fleet.recording.errors import RecordingError
from fleet.recording.plan_vs_flown import Gap, PlanVsFlown, VehicleComparison
from fleet.recording.recorder import Recorder
from fleet.recording.review import (
    AgreementReview,
    EventReview,
    FlightReview,
    MissionReview,
    NegotiationReview,
    RoundReview,
    RunReview,
    UploadReview,
    read_run,
)
from fleet.recording.review_text import format_review
from fleet.recording.viewer import open_viewer, serve_web, viewer_command

__all__ = [
    "AgreementReview",
    "EventReview",
    "FlightReview",
    "Gap",
    "MissionReview",
    "NegotiationReview",
    "PlanVsFlown",
    "Recorder",
    "RecordingError",
    "RoundReview",
    "RunReview",
    "UploadReview",
    "VehicleComparison",
    "build_blueprint",
    "format_review",
    "open_viewer",
    "read_run",
    "serve_web",
    "viewer_command",
]
