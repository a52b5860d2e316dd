"""The ground negotiation and the mission planning of a large fleet, in a process of
their own.

Why a process: during ``fleet run`` the station's link threads (one per vehicle) parse
every vehicle's telemetry while the negotiation and the planner run. In one process
they take turns on one interpreter lock, so a hundred vehicles' telemetry doubled the
time to agree (about 11 s alone, 20 s inside the run, on 2 cores). The worker has its own
lock; it is started when the run starts, so its imports are done while the vehicles
connect.

The worker computes the same thing :func:`fleet.planning.negotiate_ground` and
:func:`fleet.planning.plan_missions` compute in the run's own thread (same inputs, same
seed, same result): the agreement, each vehicle's mission and the kept division's
negotiation events, which the run then passes to its recording as if they had been
observed in process.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import subprocess
import sys
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import BinaryIO

from fleet.config import FleetConfig
from fleet.negotiation_inputs import load_survey
from fleet.planning import PlanningError, agreement_missions, negotiate_ground
from missions.geo_types import GeoPoint
from missions.mission import SurveyMission
from negotiation.area_negotiation import AreaAgreement
from negotiation.events import NegotiationEvent

__all__ = ["PlannedFleet", "PlanningWorker", "PlanningWorkerError"]


WORKER_EXIT_WAIT_S = 2.0
"""How long a planning process whose pipe closed is given to end, for its exit status."""


class PlanningWorkerError(PlanningError):
    """The planning process ended before it answered (a failure of the plan itself is
    the worker's :class:`fleet.planning.PlanningError`, raised again as it was)."""


@dataclass(frozen=True)
class PlannedFleet:
    """What the worker sends back: the agreement, every vehicle's mission (by name) and
    the kept division's negotiation events, in the order they were observed."""

    agreement: AreaAgreement
    missions: dict[str, SurveyMission]
    events: tuple[NegotiationEvent, ...]


def negotiate_and_plan(config: FleetConfig, starts: Mapping[str, GeoPoint],
                       names: Sequence[str]) -> PlannedFleet:
    """What the worker computes for one request (in any process): the agreement and
    its missions; the run makes its plan of them (fences, geodetic paths, the
    endurance check) with :func:`fleet.planning.plan_missions`."""
    survey = load_survey(config)
    events: list[NegotiationEvent] = []
    agreement = negotiate_ground(config, survey, starts, names=names, observer=events.append)
    return PlannedFleet(agreement, agreement_missions(config, survey, agreement, starts),
                        tuple(events))


class PlanningWorker:
    """One planning process (``python -m fleet.planning_worker``), started at once so
    its imports overlap the connection; requests and answers are pickles on its stdin
    and stdout (a child of this process, on a pipe only the two of them hold).

    Whatever the worker raises (a :class:`fleet.planning.PlanningError`, or a bug: its
    traceback in the worker is a note on it) is raised again by :meth:`negotiate_and_plan`;
    a worker that dies is a :class:`PlanningWorkerError`.
    """

    def __init__(self) -> None:
        # Its own interpreter, not a fork: the station's link threads run by now, and a
        # forked child would inherit whatever locks they held. The same import path as
        # this process, so it plans with the same code.
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        self._process = subprocess.Popen(
            [sys.executable, "-m", "fleet.planning_worker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, env=env)

    @property
    def pid(self) -> int:
        """The planning process's id."""
        return self._process.pid

    def negotiate_and_plan(self, config: FleetConfig, starts: Mapping[str, GeoPoint],
                           names: Sequence[str]) -> PlannedFleet:
        stdin, stdout = self._process.stdin, self._process.stdout
        assert stdin is not None and stdout is not None
        try:
            pickle.dump((config, dict(starts), tuple(names)), stdin)
            stdin.flush()
            ok, answer = pickle.load(stdout)
        except (OSError, EOFError, pickle.UnpicklingError) as exc:
            # Its pipe closes as it dies, a moment before its exit status is there to
            # read (a loaded machine gave "EOFError" for a SIGKILL): wait for it briefly.
            try:
                code: int | None = self._process.wait(timeout=WORKER_EXIT_WAIT_S)
            except subprocess.TimeoutExpired:
                code = None
            why = f"exit {code}" if code is not None else type(exc).__name__
            raise PlanningWorkerError(
                f"the planning process ended before it answered ({why}); its error, if "
                "any, is above; `fleet plan FLEET.toml` plans the same in one process"
            ) from None
        if not ok:
            raise answer
        assert isinstance(answer, PlannedFleet)
        return answer

    def close(self) -> None:
        if self._process.stdin is not None:
            with contextlib.suppress(OSError):  # a worker that died: its pipe is broken
                self._process.stdin.close()  # end of requests: the worker returns
        try:
            self._process.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            self._process.kill()  # still planning a request no one waits for
            self._process.wait()
        if self._process.stdout is not None:
            self._process.stdout.close()

    def __enter__(self) -> PlanningWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(requests: BinaryIO, answers: BinaryIO) -> None:
    """Answer requests until their stream ends: ``(True, PlannedFleet)``, or
    ``(False, exception)`` for a request that raised."""
    while True:
        try:
            config, starts, names = pickle.load(requests)
        except EOFError:
            return
        try:
            answer: tuple[bool, object] = (True, negotiate_and_plan(config, starts, names))
        except Exception as exc:  # noqa: BLE001  (sent back and raised there)
            if not isinstance(exc, PlanningError):  # a bug: where it happened, too
                exc.add_note("in the planning process:\n" + traceback.format_exc())
            answer = (False, exc)
        pickle.dump(answer, answers)
        answers.flush()


if __name__ == "__main__":
    # The module's own name, not __main__: what it pickles must unpickle in the run.
    from fleet.planning_worker import serve as serve_requests

    answers = sys.stdout.buffer
    sys.stdout = sys.stderr  # nothing printed may land in the answers' stream
    try:
        serve_requests(sys.stdin.buffer, answers)
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: the run reports it
        sys.exit(130)
