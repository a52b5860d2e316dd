"""Input checks for the recorder: each bad value gives one :class:`RecordingError` line
naming the method, the argument and what to pass instead.

The checks are plain float comparisons, cheap enough for the telemetry path.

>>> latitude("log_telemetry", "latitude_deg", 48.1)
48.1
>>> try:
...     latitude("log_telemetry", "latitude_deg", 481000000)
... except RecordingError as error:
...     print(error)  # doctest: +ELLIPSIS
log_telemetry: latitude_deg=481000000 is outside [-90, 90]; pass degrees (not 1e7-scaled ...
"""

from __future__ import annotations

import enum
import json
import math
import numbers
from collections.abc import Mapping
from pathlib import PurePath

import numpy as np

from fleet.recording.errors import RecordingError

TEXT_LOG_LEVELS = ("TRACE", "DEBUG", "INFO", "WARN", "ERROR", "CRITICAL")
_MAX_NAME_CHARS = 64


def _show(value: object) -> str:
    """``repr`` of a value, with numpy scalars shown as plain numbers."""
    item = getattr(value, "item", None)
    if callable(item) and getattr(value, "shape", None) == ():
        value = item()
    return repr(value)


def finite(method: str, name: str, value: object) -> float:
    """``value`` as a float, which must be finite."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise RecordingError(f"{method}: {name}={_show(value)} is not a number") from None
    if not math.isfinite(number):
        raise RecordingError(f"{method}: {name}={_show(value)} must be finite")
    return number


def in_range(method: str, name: str, value: object, low: float, high: float,
             hint: str = "") -> float:
    number = finite(method, name, value)
    if not low <= number <= high:
        suffix = f"; {hint}" if hint else ""
        raise RecordingError(f"{method}: {name}={_show(value)} is outside "
                             f"[{low:g}, {high:g}]{suffix}")
    return number


def time_s(method: str, value: object) -> float:
    """A run time in seconds: finite and not negative."""
    number = finite(method, "t_s", value)
    if number < 0.0:
        raise RecordingError(f"{method}: t_s={_show(value)} is negative; pass seconds since the "
                             "run started")
    return number


def non_negative_int(method: str, name: str, value: object) -> int:
    """An integer >= 0 (numpy integers too; booleans and floats are refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise RecordingError(f"{method}: {name}={_show(value)} must be an integer >= 0")
    return int(value)


def fraction(method: str, name: str, value: object) -> float:
    # Shares and overlaps are fractions of dim(T); a little above 1 is legitimate for G
    # and claims that overlap, so the bound is generous but still catches percentages.
    return in_range(method, name, value, -1e-9, 2.0, "pass a fraction of dim(T), not percent")


def latitude(method: str, name: str, value: object) -> float:
    return in_range(method, name, value, -90.0, 90.0,
                    "pass degrees (not 1e7-scaled integers or radians)")


def longitude(method: str, name: str, value: object) -> float:
    return in_range(method, name, value, -180.0, 180.0,
                    "pass degrees (not 1e7-scaled integers or radians)")


def name(method: str, argument: str, value: object) -> str:
    """A vehicle or agent name: printable text, so it can be one entity-path part."""
    if not isinstance(value, str) or not value or not value.isprintable() \
            or len(value) > _MAX_NAME_CHARS:
        raise RecordingError(f"{method}: {argument}={_show(value)} must be a non-empty "
                             f"printable name of at most {_MAX_NAME_CHARS} characters")
    return value


def text(method: str, argument: str, value: object) -> str:
    if not isinstance(value, str):
        raise RecordingError(f"{method}: {argument}={_show(value)} must be a string")
    return value


def level(method: str, value: object) -> str:
    upper = str(value).upper()
    if upper == "WARNING":
        upper = "WARN"
    if upper not in TEXT_LOG_LEVELS:
        raise RecordingError(f"{method}: level={_show(value)} is not one of "
                             f"{', '.join(TEXT_LOG_LEVELS)}")
    return upper


def latlon_array(method: str, argument: str, points: object, columns: int = 2,
                 minimum_points: int = 1) -> np.ndarray:
    """``points`` as an (n, columns) float array of (latitude_deg, longitude_deg[, ...]) rows.

    Checked in one vectorised pass, so a 2000-waypoint mission costs microseconds.
    """
    what = "(latitude_deg, longitude_deg)" if columns == 2 else \
        "(latitude_deg, longitude_deg, altitude_m)"
    if isinstance(points, str | bytes):
        raise RecordingError(f"{method}: {argument} must be a sequence of {what} tuples")
    try:
        array = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise RecordingError(f"{method}: {argument} must be a sequence of {what} tuples "
                             "of numbers") from None
    if array.size == 0:
        array = array.reshape(0, columns)
    if array.ndim != 2 or array.shape[1] != columns:
        raise RecordingError(f"{method}: {argument} has shape {array.shape}; pass a sequence "
                             f"of {what} tuples")
    if len(array) < minimum_points:
        raise RecordingError(f"{method}: {argument} has {len(array)} points; it needs at "
                             f"least {minimum_points}")
    if not np.isfinite(array).all():
        row = int(np.argwhere(~np.isfinite(array))[0][0])
        raise RecordingError(f"{method}: {argument}[{row}]={array[row].tolist()} is not finite")
    for column, limit, label in ((0, 90.0, "latitude"), (1, 180.0, "longitude")):
        bad = np.abs(array[:, column]) > limit
        if bad.any():
            row = int(np.argmax(bad))
            raise RecordingError(
                f"{method}: {argument}[{row}] {label}={array[row, column]:g} is outside "
                f"[-{limit:g}, {limit:g}]; pass degrees (not 1e7-scaled integers or radians)")
    return array


def latlon_rings(method: str, argument: str, rings: object) -> list[np.ndarray]:
    """A sequence of closed rings (polygon exteriors or holes), each checked, >= 3 points."""
    if isinstance(rings, str | bytes) or not hasattr(rings, "__iter__"):
        raise RecordingError(f"{method}: {argument} must be a list of rings, each a list of "
                             "(latitude_deg, longitude_deg) tuples")
    return [latlon_array(method, f"{argument}[{index}]", ring, minimum_points=3)
            for index, ring in enumerate(rings)]


def share_map(method: str, argument: str, shares: object) -> dict[str, float]:
    """A mapping of agent name to a fraction of dim(T)."""
    if not isinstance(shares, Mapping):
        raise RecordingError(f"{method}: {argument} must be a dict of agent name to share, "
                             f"got {type(shares).__name__}")
    return {name(method, f"{argument} key", agent): fraction(method, f"{argument}[{agent!r}]",
                                                               value)
            for agent, value in shares.items()}


def _json_default(value: object) -> object:
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, set | frozenset | tuple):
        return sorted(value) if isinstance(value, set | frozenset) else list(value)
    raise TypeError(type(value).__name__)


def to_json(method: str, argument: str, value: object) -> str:
    """``value`` as canonical JSON (sorted keys); paths and enums become their text."""
    try:
        return json.dumps(value, sort_keys=True, default=_json_default, allow_nan=False)
    except (TypeError, ValueError) as error:
        raise RecordingError(f"{method}: {argument} holds a value JSON cannot store "
                             f"({error}); pass plain numbers, strings, lists and dicts") from None
