"""Recursive bisection: the whole team's division as a tree of two-coalition cuts.

At each node the region's members split into two coalitions by the order of their
starts along the cut direction (the lower ⌊n/2⌋ take the low side), and the two
coalitions bargain over the cut (:mod:`negotiation.division.bargain`), each valuing a
side by its balanced finish time (:mod:`negotiation.division.time_model`). Each side is
then divided among its coalition the same way, down to one vehicle per piece: 100
vehicles need 7 levels, 99 bargains of two parties.

:func:`oracle_divide` is the centralised optimiser over the same partition family and
time model: each cut found by root finding (Illinois regula falsi) on the two sides'
finish-time difference, with every member's estimate known to it.

    >>> from shapely.geometry import box
    >>> def flat(speed_m_s):  # a toy estimate: area / (speed × 20 m swath)
    ...     return lambda piece: PieceSeconds(piece.area_m2 / (speed_m_s * 20.0))
    >>> team = [DivisionAgentSpec("a", (0, 50), flat(10.0), 1e6),
    ...         DivisionAgentSpec("b", (400, 50), flat(5.0), 1e6)]
    >>> d = divide_area(box(0, 0, 400, 100), team)
    >>> d.outcome.value, round(d.pieces["a"].area / 40000, 2), round(d.pieces["b"].area / 40000, 2)
    ('agreed', 0.67, 0.33)
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from negotiation.division.bargain import (
    CutBargainer,
    CutResult,
    CutSettings,
    Side,
    illinois_steps,
    run_cut_bargain,
)
from negotiation.division.pieces import CutFamily, Piece, Region, as_region, ranked_directions
from negotiation.division.time_model import (
    PieceEstimate,
    PieceSeconds,
    SideProfile,
    SideSeconds,
    balanced_seconds,
    balanced_seconds_at,
)
from negotiation.errors import NegotiationInputError
from negotiation.events import (
    NegotiationEnded,
    NegotiationStarted,
    Observer,
    Outcome,
    StepSummary,
)
from negotiation.messages import Accept, Offer

__all__ = ["CutRecord", "Division", "DivisionAgentSpec", "PieceSeconds", "PieceSettled",
           "TreeNode", "divide_area", "oracle_divide"]


@dataclass(frozen=True)
class DivisionAgentSpec:
    """One vehicle in a division: its start (local metres), its private time estimate,
    its endurance (a hard cap, seconds) and its private discount factor in (0, 1].
    ``profile``, when given, is the same estimate for a whole side of a cut at once
    (:data:`~negotiation.division.time_model.SideProfile`): the bargains then value sides
    from it, at :data:`PROFILE_POINTS` cuts per side, instead of a polygon per offer."""

    name: str
    position_m: tuple[float, float]
    estimate: PieceEstimate
    endurance_s: float
    discount_factor: float = 0.95
    profile: SideProfile | None = None

    def __post_init__(self) -> None:
        if not self.name:
            raise NegotiationInputError("every agent needs a non-empty name")
        position = tuple(float(p) for p in self.position_m)
        if len(position) != 2 or not all(math.isfinite(p) for p in position):
            raise NegotiationInputError(
                f"agent {self.name!r}: position_m={self.position_m} must be two finite metres")
        object.__setattr__(self, "position_m", position)
        if not (math.isfinite(self.endurance_s) and self.endurance_s > 0):
            raise NegotiationInputError(
                f"agent {self.name!r}: endurance_s={self.endurance_s} must be positive")
        if not 0.0 < self.discount_factor <= 1.0:
            raise NegotiationInputError(
                f"agent {self.name!r}: discount factor {self.discount_factor} is outside (0, 1]")


@dataclass(frozen=True)
class CutRecord:
    """One agreed cut: tree depth, the two coalitions, the line, their finish times."""

    depth: int
    low: tuple[str, ...]
    high: tuple[str, ...]
    direction_rad: float
    u: float
    line_m: tuple[tuple[float, float], tuple[float, float]]
    low_s: float
    high_s: float
    steps: int


@dataclass
class Division:
    """The division's result. ``pieces`` (local metres) tile the area exactly when the
    outcome is ``AGREED`` (or ``OK``: one vehicle); ``seconds`` is each vehicle's own
    estimate for its piece. ``failure`` says what failed otherwise."""

    outcome: Outcome
    pieces: dict[str, Region]
    seconds: dict[str, float]
    cuts: list[CutRecord] = field(default_factory=list)
    steps: int = 0
    messages: int = 0
    wire_bytes: int = 0
    evaluations: int = 0
    wall_time_s: float = 0.0
    failure: str | None = None

    @property
    def makespan_s(self) -> float:
        return max(self.seconds.values(), default=0.0)

    @property
    def tree(self) -> dict[frozenset[str], TreeNode]:
        """The tree's shape: each cut's direction and low coalition, keyed by the members
        of the node it divided. Handed to a later division (``tree``), it keeps the same
        nodes and coalitions, so only the cut positions move."""
        return {frozenset(c.low + c.high): TreeNode(c.direction_rad, c.low) for c in self.cuts}

    def tree_of(self, names: Collection[str]) -> dict[frozenset[str], TreeNode]:
        """:attr:`tree` with only ``names`` left in it (the vehicles that got a piece):
        each node without the others, a node left with one vehicle or one side gone.
        The uneven coalitions that leaves are kept as they are.

            >>> d = Division(Outcome.AGREED, {}, {}, cuts=[
            ...     CutRecord(0, ("a", "b"), ("c",), 0.0, 0.5, ((0, 0), (0, 1)), 1, 1, 3),
            ...     CutRecord(1, ("a",), ("b",), 1.0, 0.5, ((0, 0), (1, 0)), 1, 1, 3)])
            >>> [(sorted(node), kept.low) for node, kept in d.tree_of({"a", "c"}).items()]
            [(['a', 'c'], ('a',))]
        """
        out: dict[frozenset[str], TreeNode] = {}
        for node, kept in self.tree.items():
            members = frozenset(n for n in node if n in names)
            low = tuple(n for n in kept.low if n in names)
            if 0 < len(low) < len(members):
                out[members] = TreeNode(kept.direction_rad, low)
        return out


@dataclass(frozen=True)
class TreeNode:
    """One node of a division's tree: its cut direction and the low side's coalition."""

    direction_rad: float
    low: tuple[str, ...]


DIRECTION_ATTEMPTS = 4
"""Cut directions a node tries before its division fails."""

_SAME_DIRECTION_RAD = 1e-3
"""Directions closer than this (modulo a half turn) are one direction, tried once."""

CutFinder = Callable[..., CutResult]
"""``(family, low_at, high_at, low_delta, high_delta, negotiation_id, settings,
on_move)`` to the cut's :class:`CutResult`."""

PieceSettled = Callable[[str, Region], None]
"""``(vehicle name, its piece)``, called as soon as the piece's last cut is agreed,
while the bargains go on below the tree's other nodes: the caller may start work on it
(the ground station plans its mission meanwhile). Every piece of a division that
succeeds is told once; a division that fails afterwards keeps none of them."""


PROFILE_POINTS = 49
"""Cuts at which a coalition times its side from its members' profiles; between them its
time is interpolated (a bargain tries dozens of cuts per side)."""

VALIDITY_EVERY = 3
"""On a concave region, every third profile cut is checked on the polygons (see
:func:`_profiled_side_seconds`)."""

_EDGE_U = 1e-3
"""The profile's first cut off the side's empty end (an empty side takes no time, the
smallest one its members' transits)."""

_CHANGED_HANDS = 0.02
"""A cut whose low side differs by more than this share of the region from the lines'
(a part beyond a concave bend handed to the other side) is timed on its polygons."""


def _side_seconds(family: CutFamily, members: Sequence[DivisionAgentSpec],
                  side: Side, factor: float) -> Callable[[float], float]:
    """The coalition's balanced finish time for its side as a function of the cut."""
    if all(m.profile is not None for m in members):
        return _profiled_side_seconds(family, members, side, factor)
    endurances = [m.endurance_s for m in members]

    def at(u: float) -> float:
        low, high, valid = family.split(u)
        geometry = low if side is Side.LOW else high
        if geometry.is_empty:
            return 0.0
        if not valid:
            return math.inf  # a side in parts is never acceptable
        piece = Piece(geometry)
        return factor * balanced_seconds([m.estimate(piece) for m in members], endurances)

    return at


def _profiled_side_seconds(family: CutFamily, members: Sequence[DivisionAgentSpec],
                           side: Side, factor: float) -> Callable[[float], float]:
    """:func:`_side_seconds` from the members' profiles at :data:`PROFILE_POINTS` cuts,
    interpolated between them (infinite next to a cut that is)."""
    low = side is Side.LOW
    endurances = [m.endurance_s for m in members]
    grid = np.linspace(0.0, 1.0, PROFILE_POINTS)
    timed = np.clip(grid, _EDGE_U, 1.0 - _EDGE_U)
    if low:
        timed[-1] = 1.0
    else:
        timed[0] = 0.0
    lines = family.side_lines(low)
    offsets = family.side_offset_m(timed, low)
    profiles: list[SideSeconds] = [m.profile(lines, offsets) for m in members
                                   if m.profile is not None]  # (every member has one)
    total = np.array([p.total_s for p in profiles])
    fixed = np.array([p.fixed_s for p in profiles])
    partial = np.array([p.partial for p in profiles])
    if not family.convex:
        # The polygons cut at every VALIDITY_EVERY-th cut only: a cut between two it
        # finds in parts, or handed over, is too (the cut agreed is checked itself).
        checked = range(0, PROFILE_POINTS, VALIDITY_EVERY)
        for c in checked:
            u = float(timed[c])
            if not 0.0 < u < 1.0:
                continue
            near = range(max(c - VALIDITY_EVERY + 1, 0), min(c + VALIDITY_EVERY, PROFILE_POINTS))
            low_side, high_side, valid = family.split(u)
            if not valid:
                total[:, near] = math.inf  # a side in parts is never acceptable
                partial[:, near] = True
            elif abs(low_side.area / family.region.area
                     - family.low_fraction(u)) > _CHANGED_HANDS:
                for k in near:
                    low_side, high_side, valid = family.split(float(timed[k]))
                    piece = Piece(low_side if low else high_side)
                    for i, m in enumerate(members):
                        t = m.estimate(piece)
                        total[i, k], fixed[i, k] = t.total_s, t.fixed_s
                        partial[i, k] = t.partial or not valid
                        if not valid:
                            total[i, k] = math.inf
    seconds = factor * balanced_seconds_at(total, fixed, partial, np.array(endurances))
    # A larger side never takes less time than a smaller one it contains (its members
    # could fly the smaller one and more): without this, a side growing towards the
    # members' starts would look quicker (its transit shrinks) and a coalition would
    # claim everything. Cuts that are ruled out stay ruled out.
    ordered = seconds if low else seconds[::-1]
    finite = np.isfinite(ordered)
    floor = np.maximum.accumulate(np.where(finite, ordered, -np.inf))
    ordered = np.where(finite, floor, math.inf)
    seconds = ordered if low else ordered[::-1]

    def at(u: float) -> float:
        u = min(max(float(u), 0.0), 1.0)
        if (low and u <= 0.0) or (not low and u >= 1.0):
            return 0.0  # an empty side
        j = min(int(u * (PROFILE_POINTS - 1)), PROFILE_POINTS - 2)
        a, b = seconds[j], seconds[j + 1]
        if math.isinf(a) or math.isinf(b):
            return math.inf
        t = u * (PROFILE_POINTS - 1) - j
        return float(a + (b - a) * t)

    return at


def negotiated_cut(family: CutFamily, low_at: Callable[[float], float],
                   high_at: Callable[[float], float], low_delta: float, high_delta: float,
                   negotiation_id: int, settings: CutSettings,
                   on_move: Callable[[Offer | Accept], None] | None = None) -> CutResult:
    """The cut as the two coalitions bargain it (the low side starts)."""
    low = CutBargainer(1, family, Side.LOW, low_at, low_delta, settings, negotiation_id)
    high = CutBargainer(2, family, Side.HIGH, high_at, high_delta, settings, negotiation_id)
    return run_cut_bargain(low, high, on_move)


def oracle_cut(family: CutFamily, low_at: Callable[[float], float],
               high_at: Callable[[float], float], low_delta: float, high_delta: float,
               negotiation_id: int, settings: CutSettings,
               on_move: Callable[[Offer | Accept], None] | None = None) -> CutResult:
    """The cut a central planner with every estimate would choose: the root of
    ``low_at(u) − high_at(u)`` (increasing in ``u``), by Illinois regula falsi."""
    began = time.perf_counter()

    def gap(u: float) -> float:
        a, b = low_at(u), high_at(u)
        if math.isinf(a) and math.isinf(b):
            return math.nan
        return a - b

    g_lo, g_hi = gap(0.0), gap(1.0)
    evaluations = 2
    best_u, best = 0.5, math.inf
    for u, g in itertools.islice(illinois_steps(gap, g_lo, g_hi, margin=1e-3), 80):
        evaluations += 1
        makespan = max(low_at(u), high_at(u))
        if makespan < best:
            best_u, best = u, makespan
        if math.isnan(g) or abs(g) <= 1e-7 * max(abs(low_at(u)), 1.0):
            break
    outcome = Outcome.AGREED if math.isfinite(best) else Outcome.FAILED
    return CutResult(outcome, float(np.float32(best_u)), 0, 0, 0, evaluations,
                     time.perf_counter() - began)


def _coalitions(family: CutFamily, members: Sequence[DivisionAgentSpec], k: int,
                kept: TreeNode | None) -> tuple[list[DivisionAgentSpec], list[DivisionAgentSpec]]:
    """The low side's ``k`` members and the high side's, for a node cut by ``family``:
    those kept from an earlier division's tree when it had this direction, else by the
    order of their starts along the cut direction (each side's piece is the one nearer
    its members' starts)."""
    if kept is not None and kept.direction_rad == family.direction_rad:
        low = [m for m in members if m.name in kept.low]
        return low, [m for m in members if m.name not in kept.low]
    ordered = sorted(members, key=lambda m: (float(np.dot(m.position_m, family.d)), m.name))
    return ordered[:k], ordered[k:]


def _node_directions(node: Region, fraction: float, kept: float | None) -> Iterator[float]:
    """The directions a node tries, in order, none twice: the one ``kept`` from an
    earlier division first (the same tree), else the best of :func:`ranked_directions`;
    then the direction across it; then the ranked ones (computed only if needed after a
    kept one: on a concave region ranking checks cuts on polygons)."""
    tried: list[float] = []

    def across(first: float) -> float:
        # The most different cut when the first left a side nothing (a private zone on
        # that side); the ranked ones lean the same way (0°, 15°, 165°, 30° on an L
        # whose second axis gave the zone's owner a real piece).
        return first + math.pi / 2.0 if first < math.pi / 2.0 else first - math.pi / 2.0

    def candidates() -> Iterator[float]:
        if kept is not None:
            yield kept
            yield across(kept)
            yield from ranked_directions(node, (fraction, fraction))
            return
        ranked = ranked_directions(node, (fraction, fraction))
        if ranked:
            yield ranked[0]
            yield across(ranked[0])
            yield from ranked[1:]

    for direction in candidates():
        # Two edges along the same line give the same direction twice (to 1e-12 rad).
        if all(abs(math.remainder(direction - t, math.pi)) > _SAME_DIRECTION_RAD
               for t in tried):
            tried.append(direction)
            yield direction


def _divide(area: Region, agents: Sequence[DivisionAgentSpec], settings: CutSettings,
            finder: CutFinder, observer: Observer | None = None,
            coalition_factors: Mapping[frozenset[str], float] | None = None,
            tree: Mapping[frozenset[str], TreeNode] | None = None,
            on_piece: PieceSettled | None = None) -> Division:
    if not agents:
        raise NegotiationInputError("a division needs at least one vehicle")
    names = [a.name for a in agents]
    if len(set(names)) != len(names):
        raise NegotiationInputError(f"agent names {names} repeat; names must be unique")
    began = time.perf_counter()
    coalition_factors = coalition_factors or {}
    region = as_region(area)
    if region.is_empty:
        raise NegotiationInputError("the area to divide has no surface")
    division = Division(Outcome.AGREED if len(agents) > 1 else Outcome.OK, {}, {})
    ids = {a.name: k + 1 for k, a in enumerate(agents)}
    total = region.area
    node_share = {a.name: 1.0 / len(agents) for a in agents}

    def emit(event: object) -> None:
        if observer is not None:
            observer(event)  # type: ignore[arg-type]

    emit(NegotiationStarted(1, tuple(ids.values()), "area-cuts", total))
    stack: list[tuple[Region, list[DivisionAgentSpec], int]] = [(region, list(agents), 0)]
    while stack:
        node, members, depth = stack.pop()
        if len(members) == 1 or node.is_empty:
            for m in members:
                if not node.is_empty:
                    division.pieces[m.name] = node
                    division.seconds[m.name] = m.estimate(Piece(node)).total_s
                    if on_piece is not None:
                        on_piece(m.name, node)
            continue
        best: tuple[tuple[bool, float], tuple] | None = None
        kept = (tree or {}).get(frozenset(m.name for m in members))
        # A kept node keeps its coalitions' sizes too (a tree pruned of idle vehicles
        # has uneven ones).
        k = len(kept.low) if kept is not None else len(members) // 2
        for attempt, direction in enumerate(_node_directions(
                node, k / len(members), None if kept is None else kept.direction_rad)):
            # Another direction when a bargain finds no cut both coalitions can fly (a
            # private zone, an endurance): at most DIRECTION_ATTEMPTS of them.
            family = CutFamily(node, direction)
            low_members, high_members = _coalitions(family, members, k, kept)
            low_names = tuple(m.name for m in low_members)
            high_names = tuple(m.name for m in high_members)
            low_at = _side_seconds(family, low_members, Side.LOW,
                                   coalition_factors.get(frozenset(low_names), 1.0))
            high_at = _side_seconds(family, high_members, Side.HIGH,
                                    coalition_factors.get(frozenset(high_names), 1.0))
            def on_move(move: Offer | Accept, low_members: Sequence[DivisionAgentSpec]
                        = low_members, high_members: Sequence[DivisionAgentSpec] = high_members,
                        family: CutFamily = family, node_m2: float = node.area) -> None:
                # One StepSummary per move: the mover's coalition as it claims.
                low_fraction = family.low_fraction(float(move.params[0]))
                group, fraction = ((low_members, low_fraction) if move.sender == 1
                                   else (high_members, 1.0 - low_fraction))
                for m in group:
                    node_share[m.name] = fraction * node_m2 / total / len(group)
                emit(StepSummary(division.steps + move.step, ids[group[0].name],
                                 "offer" if isinstance(move, Offer) else "accept",
                                 tuple((ids[n], s) for n, s in node_share.items()),
                                 total, 0.0, 0.0, total))

            result = finder(family, low_at, high_at,
                            min(m.discount_factor for m in low_members),
                            min(m.discount_factor for m in high_members),
                            len(division.cuts) + 1, settings, on_move)
            division.steps += result.steps
            division.messages += result.messages
            division.wire_bytes += result.wire_bytes
            division.evaluations += result.evaluations
            if result.outcome is Outcome.AGREED and result.u is not None:
                agreed_u = result.u
                stood_down = _stood_down(agreed_u, low_at, high_at,
                                         family.low_fraction(agreed_u))
                if stood_down is not None:
                    result, agreed_u = replace(result, u=stood_down), stood_down
                # An agreement that leaves a coalition nothing (its members' zones or
                # transits rule out every cut of this direction) makes the node try its
                # next direction; the best agreement is kept, pieces for all first. A
                # coalition stood down competes on its makespan: another direction may
                # give it a real piece (a wing whose zone left it only slivers across
                # the field had one along it: 807 s alone against 450 s shared).
                low_piece, high_piece, _ = family.split(agreed_u)
                idle = low_piece.is_empty or high_piece.is_empty
                score = (idle and stood_down is None,
                         max(low_at(agreed_u), high_at(agreed_u)))
                if best is None or score < best[0]:
                    best = (score, (direction, low_members, high_members, family, low_at,
                                    high_at, result, low_names, high_names))
                if not idle:
                    break
            if attempt + 1 >= DIRECTION_ATTEMPTS:
                break
        if best is not None:
            (direction, low_members, high_members, family, low_at, high_at, result,
             low_names, high_names) = best[1]
        if result.outcome is not Outcome.AGREED or result.u is None:
            division.outcome = result.outcome
            division.failure = (
                f"the cut between {_names(low_names)} and {_names(high_names)} (level "
                f"{depth + 1}) ended {result.outcome.value} after {result.steps} steps "
                f"in each of {DIRECTION_ATTEMPTS} directions")
            break
        _, _, valid = family.split(result.u)
        low, high = family.pieces(result.u)
        if not valid:
            division.outcome = Outcome.FAILED
            division.failure = (f"the agreed cut between {_names(low_names)} and "
                                f"{_names(high_names)} leaves a side in parts")
            break
        division.cuts.append(CutRecord(depth, low_names, high_names, direction, result.u,
                                       family.line_m(result.u), low_at(result.u),
                                       high_at(result.u), result.steps))
        stack.append((high, high_members, depth + 1))
        stack.append((low, low_members, depth + 1))
        for group, side_area in ((low_members, low.area), (high_members, high.area)):
            for m in group:
                node_share[m.name] = side_area / total / len(group)
    if division.failure is None:
        for m in agents:
            needed = division.seconds.get(m.name, 0.0)
            if needed > m.endurance_s:
                division.outcome = Outcome.FAILED
                division.failure = (f"vehicle {m.name!r} needs {needed:.0f} s for its piece, "
                                    f"more than its endurance of {m.endurance_s:.0f} s")
                break
    if division.failure is not None:
        division.pieces, division.seconds = {}, {}
    division.wall_time_s = time.perf_counter() - began
    emit(NegotiationEnded(1, division.outcome, division.steps,
                          tuple((ids[n], p.area / total) for n, p in division.pieces.items()),
                          sum(p.area for p in division.pieces.values()),
                          division.wall_time_s))
    return division


STAND_DOWN_WITHIN = 0.02
"""A coalition with a sliver of an agreed cut's node (under :data:`STAND_DOWN_SHARE` of
its area) whose part saves less than this share of the cut's makespan (the other side
alone would finish within it) is stood down: it gets nothing."""

STAND_DOWN_SHARE = 0.05
"""The largest share of a node a stood-down side may have had: only slivers. A cut
agreed within the bargains' tolerance is not exactly balanced, and judged against it a
side with a real share looked as dispensable as one with a sliver (a wing was left
alone with its quad partner's 40 % of the field, 382 s against about 300 s; a strip's
coalition of 5 gave up its 30 %, and the makespan grew by 18 %)."""


def _stood_down(u: float, low_at: Callable[[float], float],
                high_at: Callable[[float], float], low_fraction: float) -> float | None:
    """The cut that gives the whole node to one side, when the other has a sliver
    (:data:`STAND_DOWN_SHARE`) that saves less than :data:`STAND_DOWN_WITHIN` of the
    agreed cut's makespan (else None).

    Both coalitions know every number this takes: each one's first claim was a bid for
    the whole node, and the agreed cut's bids are its makespan. Without it, a coalition
    whose transit alone is as long as the other side's whole node ends with a sliver
    (e.g. 28 m² flown in 393 s beside 328 s for the others; 3 m² on a 100-vehicle L).

        >>> wing = lambda u: 407.0 * u  # the low side, from its whole node's 407 s
        >>> quad = lambda u: 0.0 if u >= 1 else 393.0 + 300.0 * (1 - u)  # 393 s away
        >>> _stood_down(0.985, wing, quad, 0.985)  # 401 s against 407 s: quad stays down
        1.0
        >>> _stood_down(0.5, lambda u: 300.0 * u, lambda u: 300.0 * (1 - u), 0.5) is None
        True
    """
    if u <= 0.0 or u >= 1.0:
        return None  # one side has the whole node already
    split_s = max(low_at(u), high_at(u))
    if not math.isfinite(split_s) or split_s <= 0.0:
        return None
    ends = []
    if low_fraction < STAND_DOWN_SHARE:
        ends.append((high_at(0.0), 0.0))  # the low coalition stands down
    if 1.0 - low_fraction < STAND_DOWN_SHARE:
        ends.append((low_at(1.0), 1.0))
    if not ends:
        return None
    seconds, end = min(ends)
    return end if seconds <= (1.0 + STAND_DOWN_WITHIN) * split_s else None


def _names(names: Sequence[str]) -> str:
    shown = ", ".join(names[:3])
    return f"{{{shown}{', …' if len(names) > 3 else ''}}}"


def divide_area(area: Region, agents: Sequence[DivisionAgentSpec],
                settings: CutSettings | None = None, observer: Observer | None = None,
                coalition_factors: Mapping[frozenset[str], float] | None = None,
                tree: Mapping[frozenset[str], TreeNode] | None = None,
                on_piece: PieceSettled | None = None) -> Division:
    """The negotiated division of ``area`` (local metres) among ``agents``; ``observer``
    gets a ``StepSummary`` per agreed cut. ``coalition_factors`` ({member names: factor})
    scale a coalition's balanced finish time: what it learnt from an earlier division
    (its measured time over its estimate), private to the coalition. ``tree``
    (:attr:`Division.tree` of an earlier division) keeps that division's shape: each
    node tries its earlier direction first, with its earlier coalitions. ``on_piece``
    is told each piece as soon as its last cut is agreed (see :data:`PieceSettled`)."""
    return _divide(area, agents, settings or CutSettings(), negotiated_cut, observer,
                   coalition_factors, tree, on_piece)


def oracle_divide(area: Region, agents: Sequence[DivisionAgentSpec],
                  settings: CutSettings | None = None, observer: Observer | None = None,
                  coalition_factors: Mapping[frozenset[str], float] | None = None,
                  tree: Mapping[frozenset[str], TreeNode] | None = None,
                  on_piece: PieceSettled | None = None) -> Division:
    """The centralised min-makespan division over the same family and time model."""
    return _divide(area, agents, settings or CutSettings(), oracle_cut, observer,
                   coalition_factors, tree, on_piece)
