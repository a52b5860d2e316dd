"""Turn models: how a vehicle gets from the end of one pass to the start of the next.

Two interchangeable models share the :class:`TurnModel` interface (in the spirit of
Fields2Cover's path planners, ``f2c::pp::DubinsCurves`` being the reference):

* :class:`PointTurns`: a multicopter stops and turns on the spot, so a connection is the
  straight segment between the two poses (radius 0).
* :class:`DubinsTurns`: a fixed-wing vehicle flies the shortest curve with a bounded
  curvature (Dubins 1957): arcs of the minimum turn radius and straight segments, one of
  the six words LSL, RSR, LSR, RSL, RLR, LRL.

A pose is ``(x_m, y_m, heading_rad)`` with the heading measured counter-clockwise from
the +x (east) axis.

Example (a U-turn between two passes 10 m apart with a 5 m radius is a half circle):
    >>> import math
    >>> turn = DubinsTurns(min_turn_radius_m=5.0)
    >>> round(turn.length_m((200.0, 5.0, 0.0), (200.0, 15.0, math.pi)), 3)
    15.708
    >>> PointTurns().length_m((0.0, 0.0, 0.0), (3.0, 4.0, 1.0))
    5.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from missions.coverage.errors import PlanningInputError

Pose = tuple[float, float, float]
"""``(x_m, y_m, heading_rad)``, heading counter-clockwise from +x."""

_TWO_PI = 2.0 * math.pi


def _mod2pi(angle_rad: float) -> float:
    return angle_rad - _TWO_PI * math.floor(angle_rad / _TWO_PI)


class TurnModel(Protocol):
    """How the vehicle connects two poses; the path planner stage of the pipeline."""

    @property
    def min_turn_radius_m(self) -> float: ...

    def length_m(self, start: Pose, end: Pose) -> float:
        """Length of the connection from ``start`` to ``end``."""
        ...

    def sample(self, start: Pose, end: Pose, step_m: float) -> np.ndarray:
        """Points ``(n, 2)`` along the connection, both ends included."""
        ...

    def lengths_m(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """:meth:`length_m` for ``(n, 3)`` arrays of poses."""
        ...


@dataclass(frozen=True)
class PointTurns:
    """Turn on the spot (multicopter): the connection is the straight segment."""

    @property
    def min_turn_radius_m(self) -> float:
        return 0.0

    def length_m(self, start: Pose, end: Pose) -> float:
        return math.hypot(end[0] - start[0], end[1] - start[1])

    def sample(self, start: Pose, end: Pose, step_m: float) -> np.ndarray:
        return np.array([[start[0], start[1]], [end[0], end[1]]], dtype=float)

    def lengths_m(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        starts, ends = np.asarray(starts, dtype=float), np.asarray(ends, dtype=float)
        return np.hypot(ends[:, 0] - starts[:, 0], ends[:, 1] - starts[:, 1])


@dataclass(frozen=True)
class DubinsWord:
    """One Dubins path: the letters (L, S, R) and each segment's length in metres."""

    letters: str
    segment_lengths_m: tuple[float, float, float]

    @property
    def length_m(self) -> float:
        return sum(self.segment_lengths_m)


def _words(alpha: float, beta: float, d: float) -> list[tuple[str, float, float, float]]:
    """The feasible words for normalised inputs (Shkel & Lumelsky 2001), lengths in radii."""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    words: list[tuple[str, float, float, float]] = []

    p_sq = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
    if p_sq >= 0.0:
        angle = math.atan2(cb - ca, d + sa - sb)
        words.append(("LSL", _mod2pi(angle - alpha), math.sqrt(p_sq), _mod2pi(beta - angle)))
    p_sq = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
    if p_sq >= 0.0:
        angle = math.atan2(ca - cb, d - sa + sb)
        words.append(("RSR", _mod2pi(alpha - angle), math.sqrt(p_sq), _mod2pi(angle - beta)))
    p_sq = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
    if p_sq >= 0.0:
        p = math.sqrt(p_sq)
        angle = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        words.append(("LSR", _mod2pi(angle - alpha), p, _mod2pi(angle - beta)))
    p_sq = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
    if p_sq >= 0.0:
        p = math.sqrt(p_sq)
        angle = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        words.append(("RSL", _mod2pi(alpha - angle), p, _mod2pi(beta - angle)))
    cos_p = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
    if abs(cos_p) <= 1.0:
        p = _mod2pi(_TWO_PI - math.acos(cos_p))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        words.append(("RLR", t, p, _mod2pi(alpha - beta - t + p)))
    cos_p = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
    if abs(cos_p) <= 1.0:
        p = _mod2pi(_TWO_PI - math.acos(cos_p))
        t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        words.append(("LRL", t, p, _mod2pi(beta - alpha - t + p)))
    return words


def shortest_dubins_word(start: Pose, end: Pose, radius_m: float) -> DubinsWord:
    """The shortest Dubins path from ``start`` to ``end`` with turn radius ``radius_m``."""
    dx, dy = end[0] - start[0], end[1] - start[1]
    d = math.hypot(dx, dy) / radius_m
    theta = math.atan2(dy, dx) if d > 0.0 else 0.0
    alpha, beta = _mod2pi(start[2] - theta), _mod2pi(end[2] - theta)
    best = min(_words(alpha, beta, d), key=lambda word: word[1] + word[2] + word[3])
    letters, t, p, q = best
    return DubinsWord(letters, (t * radius_m, p * radius_m, q * radius_m))


def dubins_lengths_m(starts: np.ndarray, ends: np.ndarray, radius_m: float) -> np.ndarray:
    """Shortest Dubins lengths for many pose pairs at once: ``(n, 3)`` arrays in, ``(n,)`` out.

    The same six words as :func:`shortest_dubins_word`, vectorised (the sweep-angle and
    route searches score thousands of turns).
    """
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    ends = np.asarray(ends, dtype=float).reshape(-1, 3)
    dx, dy = ends[:, 0] - starts[:, 0], ends[:, 1] - starts[:, 1]
    d = np.hypot(dx, dy) / radius_m
    theta = np.where(d > 0.0, np.arctan2(dy, dx), 0.0)
    alpha = np.mod(starts[:, 2] - theta, _TWO_PI)
    beta = np.mod(ends[:, 2] - theta, _TWO_PI)
    sa, sb, ca, cb = np.sin(alpha), np.sin(beta), np.cos(alpha), np.cos(beta)
    cab = np.cos(alpha - beta)
    best = np.full(len(d), np.inf)
    with np.errstate(invalid="ignore"):
        p_sq = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)
        angle = np.arctan2(cb - ca, d + sa - sb)
        total = np.mod(angle - alpha, _TWO_PI) + np.sqrt(p_sq) + np.mod(beta - angle, _TWO_PI)
        best = np.where(p_sq >= 0.0, np.minimum(best, total), best)
        p_sq = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)
        angle = np.arctan2(ca - cb, d - sa + sb)
        total = np.mod(alpha - angle, _TWO_PI) + np.sqrt(p_sq) + np.mod(angle - beta, _TWO_PI)
        best = np.where(p_sq >= 0.0, np.minimum(best, total), best)
        p_sq = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)
        p = np.sqrt(p_sq)
        angle = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, p)
        total = np.mod(angle - alpha, _TWO_PI) + p + np.mod(angle - beta, _TWO_PI)
        best = np.where(p_sq >= 0.0, np.minimum(best, total), best)
        p_sq = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)
        p = np.sqrt(p_sq)
        angle = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, p)
        total = np.mod(alpha - angle, _TWO_PI) + p + np.mod(beta - angle, _TWO_PI)
        best = np.where(p_sq >= 0.0, np.minimum(best, total), best)
        cos_p = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0
        p = np.mod(_TWO_PI - np.arccos(cos_p), _TWO_PI)
        t = np.mod(alpha - np.arctan2(ca - cb, d - sa + sb) + p / 2.0, _TWO_PI)
        total = t + p + np.mod(alpha - beta - t + p, _TWO_PI)
        best = np.where(np.abs(cos_p) <= 1.0, np.minimum(best, total), best)
        cos_p = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0
        p = np.mod(_TWO_PI - np.arccos(cos_p), _TWO_PI)
        t = np.mod(-alpha - np.arctan2(ca - cb, d + sa - sb) + p / 2.0, _TWO_PI)
        total = t + p + np.mod(beta - alpha - t + p, _TWO_PI)
        best = np.where(np.abs(cos_p) <= 1.0, np.minimum(best, total), best)
    return best * radius_m


def _advance(pose: Pose, letter: str, length_m: float, radius_m: float) -> Pose:
    x, y, heading = pose
    if letter == "S":
        return (x + length_m * math.cos(heading), y + length_m * math.sin(heading), heading)
    turn = length_m / radius_m if letter == "L" else -length_m / radius_m
    sign = 1.0 if letter == "L" else -1.0
    # Centre of the turning circle is one radius to the left (L) or right (R).
    cx = x - sign * radius_m * math.sin(heading)
    cy = y + sign * radius_m * math.cos(heading)
    new_heading = heading + turn
    return (
        cx + sign * radius_m * math.sin(new_heading),
        cy - sign * radius_m * math.cos(new_heading),
        new_heading,
    )


def sample_dubins(start: Pose, word: DubinsWord, radius_m: float, step_m: float) -> np.ndarray:
    """Points ``(n, 2)`` along ``word`` flown from ``start``, every ``step_m`` or closer."""
    points = [(start[0], start[1])]
    pose = start
    for letter, length_m in zip(word.letters, word.segment_lengths_m, strict=True):
        if length_m <= 0.0:
            continue
        count = 1 if letter == "S" else max(1, math.ceil(length_m / step_m))
        for index in range(1, count + 1):
            x, y, _ = _advance(pose, letter, length_m * index / count, radius_m)
            points.append((x, y))
        pose = _advance(pose, letter, length_m, radius_m)
    return np.array(points, dtype=float)


@dataclass(frozen=True)
class DubinsTurns:
    """Shortest bounded-curvature connections (fixed-wing), Fields2Cover's reference model."""

    min_turn_radius_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.min_turn_radius_m) and self.min_turn_radius_m > 0.0):
            raise PlanningInputError(
                f"minimum turn radius {self.min_turn_radius_m} m must be a positive number; "
                "use PointTurns for a vehicle that turns on the spot"
            )

    def word(self, start: Pose, end: Pose) -> DubinsWord:
        return shortest_dubins_word(start, end, self.min_turn_radius_m)

    def length_m(self, start: Pose, end: Pose) -> float:
        return self.word(start, end).length_m

    def sample(self, start: Pose, end: Pose, step_m: float) -> np.ndarray:
        return sample_dubins(start, self.word(start, end), self.min_turn_radius_m, step_m)

    def lengths_m(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        return dubins_lengths_m(starts, ends, self.min_turn_radius_m)


def turn_model_for(min_turn_radius_m: float) -> TurnModel:
    """:class:`PointTurns` for radius 0, else :class:`DubinsTurns`."""
    if min_turn_radius_m == 0.0:
        return PointTurns()
    return DubinsTurns(min_turn_radius_m)
