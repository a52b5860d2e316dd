"""Ready means ready: a vehicle is usable for a survey once it is heard, knows where it
is (a 3D GPS fix, a real position, a healthy estimator) and has a home to return to.

:func:`readiness_of` reads a :class:`~mavlink_io.telemetry.Telemetry` into a
:class:`Readiness`; ``Vehicle.readiness()`` and ``Vehicle.wait_ready(timeout_s)`` use it.
A (0, 0) position is never a position: autopilots send zeros before their first fix.

Example:
    >>> from mavlink_io.telemetry import Telemetry
    >>> r = readiness_of(Telemetry(), system_id=2, now_s=0.0)
    >>> r.ready, r.problems[0]
    (False, 'no heartbeat yet')
    >>> str(NoHeartbeatError(r, timeout_s=15))
    'vehicle 2: no heartbeat within 15 s; check the connection string and that the vehicle sends to this address'
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from mavlink_io.telemetry import Telemetry
from mavlink_io.types import MavlinkIoError

#: A heartbeat older than this means the vehicle is not heard now.
HEARTBEAT_STALE_S = 5.0


@dataclass(frozen=True)
class Readiness:
    """What a vehicle reports about being ready to fly a survey, and what is missing.

    ``estimator_healthy`` is None when the autopilot sends no estimator report (it is
    then not held against it); ``prearm_ok`` (SYS_STATUS's PREARM_CHECK bit) is reported
    but left to the arming step, which retries while pre-arm checks fail.
    """

    system_id: int
    heartbeat_seen: bool
    heartbeat_age_s: float | None
    position_received: bool
    position_is_null_island: bool
    gps_fix_type: int | None
    has_3d_fix: bool
    satellites_visible: int | None
    estimator_healthy: bool | None
    estimator_missing: tuple[str, ...]
    home_set: bool
    prearm_ok: bool | None
    estimator_message: str | None = None

    @property
    def problems(self) -> tuple[str, ...]:
        """What stands between this vehicle and a survey, one line each, most basic first."""
        out: list[str] = []
        if not self.heartbeat_seen:
            out.append("no heartbeat yet" if self.heartbeat_age_s is None
                       else f"no heartbeat for {self.heartbeat_age_s:.1f} s")
        if self.position_is_null_island:
            out.append("position reads (0, 0): the autopilot has no fix yet")
        elif not self.position_received:
            out.append("no position yet (no GLOBAL_POSITION_INT received)")
        if self.gps_fix_type is None:
            out.append("no GPS report yet (no GPS_RAW_INT received)")
        elif not self.has_3d_fix:
            out.append(f"no 3D GPS fix yet (GPS_RAW_INT fix_type {self.gps_fix_type})")
        if self.estimator_healthy is False:
            lacks = ", ".join(self.estimator_missing) or "unknown flags"
            out.append(f"estimator not healthy ({self.estimator_message}: {lacks})")
        if not self.home_set:
            out.append("home not set yet (no HOME_POSITION)")
        return tuple(out)

    @property
    def ready(self) -> bool:
        return not self.problems


def readiness_of(telemetry: Telemetry, system_id: int, now_s: float | None = None,
                 estimator_message: str | None = None) -> Readiness:
    """The :class:`Readiness` that ``telemetry`` shows now."""
    now = time.monotonic() if now_s is None else now_s
    t = telemetry
    age = None if t.last_heartbeat_s is None else max(0.0, now - t.last_heartbeat_s)
    gps = t.gps
    est = t.estimator
    health = t.system_health
    return Readiness(
        system_id=system_id,
        heartbeat_seen=age is not None and age <= HEARTBEAT_STALE_S,
        heartbeat_age_s=age,
        position_received=t.position is not None,
        position_is_null_island=t.null_position_s is not None,
        gps_fix_type=None if gps is None else gps.fix_type,
        has_3d_fix=gps is not None and gps.has_3d_fix,
        satellites_visible=None if gps is None else gps.satellites_visible,
        estimator_healthy=None if est is None else est.healthy,
        estimator_missing=() if est is None else est.missing,
        home_set=t.home is not None,
        prearm_ok=None if health is None else health.prearm_ok,
        estimator_message=est.source if est is not None else estimator_message,
    )


class VehicleNotReadyError(MavlinkIoError):
    """A vehicle that did not become ready in time; ``readiness`` says what was missing."""

    def __init__(self, readiness: Readiness, timeout_s: float, message: str | None = None
                 ) -> None:
        self.readiness = readiness
        self.timeout_s = timeout_s
        problems = readiness.problems
        first = problems[0] if problems else "not ready"
        more = f" (and {len(problems) - 1} more: {'; '.join(problems[1:])})" \
            if len(problems) > 1 else ""
        super().__init__(message or f"vehicle {readiness.system_id} not ready after "
                         f"{timeout_s:g} s: {first}{more}")


class NoHeartbeatError(VehicleNotReadyError):
    """Not heard from at all within the timeout."""

    def __init__(self, readiness: Readiness, timeout_s: float) -> None:
        super().__init__(readiness, timeout_s,
                         f"vehicle {readiness.system_id}: no heartbeat within {timeout_s:g} s; "
                         "check the connection string and that the vehicle sends to this "
                         "address")


class NoPositionError(VehicleNotReadyError):
    """Heard, but no real position (none, or only (0, 0)) within the timeout."""

    def __init__(self, readiness: Readiness, timeout_s: float) -> None:
        why = ("it reports (0, 0): the autopilot has no GPS fix yet"
               if readiness.position_is_null_island else
               "no GLOBAL_POSITION_INT arrived; the vehicle sends no position stream")
        super().__init__(readiness, timeout_s,
                         f"vehicle {readiness.system_id}: no position within {timeout_s:g} s "
                         f"({why})")


def not_ready_error(readiness: Readiness, timeout_s: float) -> VehicleNotReadyError:
    """The exact error for what is missing: no heartbeat, no position, or the first problem."""
    if not readiness.heartbeat_seen:
        return NoHeartbeatError(readiness, timeout_s)
    if not readiness.position_received:
        return NoPositionError(readiness, timeout_s)
    return VehicleNotReadyError(readiness, timeout_s)


__all__ = ["HEARTBEAT_STALE_S", "NoHeartbeatError", "NoPositionError", "Readiness",
           "VehicleNotReadyError", "not_ready_error", "readiness_of"]
