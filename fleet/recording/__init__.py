"""The Rerun recording of a run and the reading side of ``fleet review``.

- :class:`Recorder` writes one .rrd per run (atomically: ``.rrd.part`` renamed on close),
  with a saved blueprint (map, negotiation timeline, upload progress, telemetry, events).
- :func:`read_run` reads an .rrd back with Rerun's own reader into a :class:`RunReview`;
  :func:`format_review` renders it for people, ``RunReview.to_json()`` for scripts.
- :func:`open_viewer` starts the Rerun viewer (native or ``web=True``) on a file.

Entity paths and timelines are named in :mod:`fleet.recording.schema`.
"""

from .blueprint import build_blueprint
from .errors import RecordingError
from .recorder import Recorder
from .review import (
    AgreementReview,
    EventReview,
    FlightReview,
    MissionReview,
    NegotiationReview,
    RunReview,
    UploadReview,
    read_run,
)
from .review_text import format_review
from .viewer import open_viewer, viewer_command

__all__ = [
    "AgreementReview",
    "EventReview",
    "FlightReview",
    "MissionReview",
    "NegotiationReview",
    "Recorder",
    "RecordingError",
    "RunReview",
    "UploadReview",
    "build_blueprint",
    "format_review",
    "open_viewer",
    "read_run",
    "viewer_command",
]
