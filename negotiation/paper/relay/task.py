"""The relay task itself: stations, radio range, buildings; links, gaps, the chain and G.

The task ``T`` is the radio link between two fixed stations ``A`` and ``B``; ``dim(T)`` is
their distance (SPEC §4). Every participant, stations included, claims one *disc*: the
signal-range circle (radius ``signal_range_m``, the same radio for everyone) around the
position it commits to, so a claim is ``x = (x_m, y_m)`` in local metres. Buildings
(obstacles) block vehicles and radio alike.

How the stations take part. The paper has five negotiators: the two stations and three
vehicles. A station is an ordinary agent whose private constraint
:class:`negotiation.paper.relay.negotiate.FixedSite` pins its claim to its mast (any other position
is infeasible), so its offers are always its own circle; it accepts once the chain
through the vehicles' circles links it to the other station. The task's two *terminals*
are the stations' positions; a terminal is reached only through a disc (the gap from a
terminal to a disc is the full distance to its centre), so without the stations' own
claims nothing is linked.

Links, gaps and the share. Two discs are *linked* when their overlap along the line of
centres (``2r − d``) is at least ``required_overlap_m`` and the segment between their
centres is free of obstacles: overlap between neighbours is *required*, and extra overlap
(link margin) is *rewarded*, the opposite of the area task. The *gap* of a hop is how much
shorter it would have to be to be linked (``max(0, d − (2r − required))``; a blocked hop
costs ``2·dim(T)`` more). The chain's gap is the smallest total gap over all paths from
terminal A to terminal B through the claimed discs (a min-plus closure over at most a
few nodes). An agent's share, compared with its target by the protocol, is the *bridged
fraction* ``1 − gap/dim(T)``: 1 for a linked chain. The relay is cooperative, so every
agent's share is the same number and the first configuration that links the stations
is accepted by all (that is why the paper's row needs only 9 steps where the area rows
need 28-65; ours needs about 11, because the core's first claims ignore the others, so
the vehicles' first round is spent claiming places that see both stations). Under time
pressure an unlinkable configuration is eventually accepted at
the best bridged fraction, so the negotiation ends either way.

``g_i`` (:class:`negotiation.paper.relay.negotiate.RelayValuation`):
``w_link (1 − gap/D) + w_margin Σ ρ(margin)/D − w_dist |x − pos_i|/D − w_obstacle [x in
a building] − C_i`` with ``ρ`` a saturating concave reward of the overlap beyond the
requirement with its two path neighbours (concave, so the vehicles spread the slack
evenly). A claim's *size* is fixed by the
radio: ``dim(T(x)) = 2r`` minus the part of its extent beyond the stations along ``A → B``
(the stations' outer halves lie outside ``T``); time pressure acts on the acceptance
target, not on the claim.

``G`` (:meth:`RelayTask.global_coverage`) is what the paper reports: the length of the
shortest linked path between the stations through the claimed centres (longer than
``dim(T)`` because of the buildings). It coincides with SPEC's ``Σ f − ½ Σ g(∩)`` with
``f = dim`` and ``g(∩)`` the 1-D overlap ``2r − d`` when only path neighbours overlap and
every relay lies within the stations' span (``Σ dims − Σ (2r − d_hop) = Σ d_hop``). For a
chain that is not linked, ``G`` is the path's length minus its gap (the bridged part).

    >>> task = RelayTask((0.0, 0.0), (500.0, 0.0), signal_range_m=150.0)
    >>> claims = np.array([[0.0, 0.0], [250.0, 0.0], [500.0, 0.0]])
    >>> task.global_coverage(claims), task.chain(claims).connected
    (500.0, True)
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from shapely import wkb
from shapely.geometry.base import BaseGeometry

from negotiation.errors import NegotiationInputError
from negotiation.paper.relay.obstacles import ObstacleField
from negotiation.task import Task, as_claims

# Route points offered to the search as first-generation candidates (public information).
_ROUTE_SAMPLES = 24


def as_point_m(value: Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    """``value`` as a finite ``(2,)`` array of metres, else a one-line error naming ``what``."""
    try:
        point = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise NegotiationInputError(f"{what} must be an (x, y) pair in metres") from None
    if point.size != 2 or not np.all(np.isfinite(point)):
        raise NegotiationInputError(
            f"{what} must be a finite (x, y) pair in metres, got {point.tolist()}"
        )
    return point


@dataclass(frozen=True)
class RelayLinks:
    """Per candidate claim, how it links into the chain given the others' claims.

    ``gap_m``: the smallest total gap from terminal A to terminal B using the candidate
    (or not); ``margins_m``: overlap beyond the requirement with its two neighbours on
    that path (0 where a neighbour is a terminal or the candidate is off the path), shape
    ``(n, 2)``; ``inside``: the candidate stands in a building.
    """

    gap_m: np.ndarray
    margins_m: np.ndarray
    inside: np.ndarray


@dataclass(frozen=True)
class RelayChain:
    """The best path between the stations through a set of claims (see module doc).

    ``positions_m`` runs terminal A, disc centres…, terminal B; ``members`` gives the
    claim row of each position (−1 for a terminal). Per hop: ``hop_lengths_m``,
    ``hop_overlaps_m`` (``2r − d``, NaN for a hop from or to a terminal) and
    ``hop_clear`` (no obstacle on it). ``gap_m`` is the missing link length (a blocked
    hop counts whole). ``coverage_m`` is ``G``.
    """

    positions_m: np.ndarray
    members: tuple[int, ...]
    hop_lengths_m: np.ndarray
    hop_overlaps_m: np.ndarray
    hop_clear: np.ndarray
    gap_m: float
    length_m: float

    @property
    def connected(self) -> bool:
        """Every hop linked: the stations can talk through the chain."""
        return self.gap_m <= 1e-9

    @property
    def coverage_m(self) -> float:
        """``G``: the path's length if linked, else its length minus its gap."""
        return max(0.0, self.length_m - self.gap_m)


class RelayTask(Task):
    """The public relay task: stations, radio range, required overlap, buildings.

    ``clearance_m`` inflates the buildings for every test (vehicles keep off the walls,
    links keep off the corners).
    """

    kind = "relay"
    param_count = 2

    def __init__(
        self,
        station_a_m: Sequence[float],
        station_b_m: Sequence[float],
        signal_range_m: float,
        obstacles: Sequence[BaseGeometry] = (),
        required_overlap_m: float | None = None,
        clearance_m: float = 2.0,
    ) -> None:
        self.station_a_m = as_point_m(station_a_m, "station A")
        self.station_b_m = as_point_m(station_b_m, "station B")
        distance = float(np.hypot(*(self.station_b_m - self.station_a_m)))
        if not distance > 0.0:
            raise NegotiationInputError(
                "the two relay stations are at the same place; a relay needs two distinct "
                "stations"
            )
        signal_range_m = float(signal_range_m)
        if not (np.isfinite(signal_range_m) and signal_range_m > 0.0):
            raise NegotiationInputError(
                f"signal range {signal_range_m} m must be a positive distance, e.g. 150"
            )
        if required_overlap_m is None:
            required_overlap_m = 0.2 * signal_range_m
        required_overlap_m = float(required_overlap_m)
        if not (np.isfinite(required_overlap_m) and 0.0 <= required_overlap_m < 2 * signal_range_m):
            raise NegotiationInputError(
                f"required overlap {required_overlap_m} m must be in [0, 2 × range = "
                f"{2 * signal_range_m} m)"
            )
        self.signal_range_m = signal_range_m
        self.required_overlap_m = required_overlap_m
        self.field = ObstacleField(obstacles, clearance_m)
        for name, station in (("A", self.station_a_m), ("B", self.station_b_m)):
            if self.field.inside(station[None, :])[0]:
                raise NegotiationInputError(
                    f"station {name} at {station.tolist()} stands inside a building (or within "
                    f"{clearance_m} m of one); move it into the open"
                )
        self._distance_m = distance
        self._hop_m = 2.0 * signal_range_m - required_overlap_m
        self._blocked_m = 2.0 * distance
        self._axis = (self.station_b_m - self.station_a_m) / distance
        self.route_m = self.field.route(self.station_a_m, self.station_b_m)
        self._corners = self.field.corners(max(1.0, 0.5 * clearance_m))
        # Room to go round every building on either side, and a range beyond.
        everything = np.vstack([self.route_m, self._terminals_of(), self._corners])
        self._lower = everything.min(axis=0) - signal_range_m
        self._upper = everything.max(axis=0) + signal_range_m
        self._route_points = self._sample_route(_ROUTE_SAMPLES)
        self._terminals = self._terminals_of()
        self._closure_cache: tuple[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
        self._corners = self.canonical(self._corners) if len(self._corners) else self._corners

    def _terminals_of(self) -> np.ndarray:
        return np.vstack([self.station_a_m, self.station_b_m])

    def _sample_route(self, count: int) -> np.ndarray:
        hops = np.hypot(*np.diff(self.route_m, axis=0).T)
        along = np.concatenate([[0.0], np.cumsum(hops)])
        wanted = np.linspace(0.0, along[-1], count + 2)[1:-1]
        x = np.interp(wanted, along, self.route_m[:, 0])
        y = np.interp(wanted, along, self.route_m[:, 1])
        return np.column_stack([x, y])

    # --- parameter space ----------------------------------------------------------------
    def param_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._lower, self._upper

    def canonical(self, claims: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(as_claims(claims, 2), self._lower), self._upper)

    def whole_claim(self) -> np.ndarray:
        """The middle of the obstacle-free route between the stations."""
        return self._route_points[len(self._route_points) // 2].copy()

    @property
    def dim_total(self) -> float:
        """Distance between the stations in metres."""
        return self._distance_m

    @property
    def distance_scale_m(self) -> float:
        return self._distance_m

    # --- measures -----------------------------------------------------------------------
    def outside(self, claims: np.ndarray) -> np.ndarray:
        """Part of the disc's extent along ``A → B`` beyond the stations (metres)."""
        s = (as_claims(claims, 2) - self.station_a_m) @ self._axis
        r = self.signal_range_m
        beyond = np.maximum(r - s, 0.0) + np.maximum(s + r - self._distance_m, 0.0)
        return np.minimum(beyond, 2.0 * r)

    def dims(self, claims: np.ndarray) -> np.ndarray:
        """The stretch of the link a disc spans: ``2r`` less its part beyond the stations."""
        return 2.0 * self.signal_range_m - self.outside(claims)

    def overlaps(self, claims: np.ndarray, others: np.ndarray) -> np.ndarray:
        """1-D overlap ``2r − d`` of every pair of discs (0 when apart)."""
        c = as_claims(claims, 2)
        o = as_claims(others, 2) if len(others) else np.empty((0, 2))
        d = np.hypot(c[:, None, 0] - o[None, :, 0], c[:, None, 1] - o[None, :, 1])
        return np.clip(2.0 * self.signal_range_m - d, 0.0, 2.0 * self.signal_range_m)

    def start_distances_m(self, claims: np.ndarray, position_m: Sequence[float]) -> np.ndarray:
        """Straight-line distance from the agent to the position it claims."""
        c = as_claims(claims, 2)
        p = np.asarray(position_m, dtype=float)[:2]
        return np.hypot(c[:, 0] - p[0], c[:, 1] - p[1])

    def uncovered(self, claims: np.ndarray) -> float:
        """The chain's gap in metres (0 when the stations are linked)."""
        return self.chain(claims).gap_m

    def global_coverage(self, claims: np.ndarray) -> float:
        """``G``: length of the shortest linked path between the stations (see module doc)."""
        return self.chain(claims).coverage_m

    # --- links (the valuation's hot path) ---------------------------------------------
    def _pair_gaps(self, p: np.ndarray, q: np.ndarray, p_disc: np.ndarray, q_disc: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gap, distance and obstacle-freedom of every hop ``p[i] → q[j]``, shape (|p|, |q|)."""
        dx = p[:, None, 0] - q[None, :, 0]
        dy = p[:, None, 1] - q[None, :, 1]
        d = np.sqrt(dx * dx + dy * dy)
        both = p_disc[:, None] & q_disc[None, :]
        gap = np.where(both, np.maximum(d - self._hop_m, 0.0), d)
        clear = ~self.field.blocked_pairs(p, q)
        gap = np.where(clear, gap, gap + self._blocked_m)
        return gap, d, clear

    def _others_closure(self, others: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nodes (terminals, then the others' discs), which are discs, all-pairs min gaps.

        A search scores every generation against the same others, so the last answer is
        kept (a pure cache: keyed on the others' exact bytes).
        """
        key = others.tobytes()
        cached = self._closure_cache
        if cached is not None and cached[0] == key:
            return cached[1]
        nodes = np.vstack([self._terminals, others]) if len(others) else self._terminals
        is_disc = np.arange(len(nodes)) >= 2
        gap, _, _ = self._pair_gaps(nodes, nodes, is_disc, is_disc)
        np.fill_diagonal(gap, 0.0)
        for k in range(len(nodes)):  # Floyd–Warshall, a few nodes
            gap = np.minimum(gap, gap[:, k : k + 1] + gap[k : k + 1, :])
        self._closure_cache = (key, (nodes, is_disc, gap))
        return nodes, is_disc, gap

    def direct_gap_m(self, others: np.ndarray) -> float:
        """The chain's gap without any further claim: the worst any candidate can leave."""
        others = np.ascontiguousarray(as_claims(others, 2), dtype=float)
        return float(self._others_closure(others)[2][0, 1])

    def links(self, claims: np.ndarray, others: np.ndarray) -> RelayLinks:
        """How each (canonical) candidate claim links the stations given the others' claims.

        A shortest path visits the candidate at most once, so the best path through it is
        ``min_i (A→i) + gap(i, x) + min_j gap(x, j) + (j→B)`` over the others' closure:
        exact, and linear in the number of candidates.
        """
        c = as_claims(claims, 2)
        others = np.ascontiguousarray(as_claims(others, 2), dtype=float)
        nodes, is_disc, closure = self._others_closure(others)
        gap_c, d_c, clear_c = self._pair_gaps(c, nodes, np.ones(len(c), dtype=bool), is_disc)
        via_a = closure[0] + gap_c
        via_b = gap_c + closure[:, 1]
        ends = np.column_stack([via_a.argmin(axis=1), via_b.argmin(axis=1)])  # (n, 2)
        rows = np.arange(len(c))[:, None]
        through = via_a[rows[:, 0], ends[:, 0]] + via_b[rows[:, 0], ends[:, 1]]
        direct = closure[0, 1]
        # Margin beyond the required overlap with each path neighbour that is a disc with a
        # clear hop; none when the candidate is off the best path (it is redundant).
        usable = is_disc[ends] & clear_c[rows, ends] & (through <= direct)[:, None]
        margins = np.where(usable, np.maximum(self._hop_m - d_c[rows, ends], 0.0), 0.0)
        return RelayLinks(np.minimum(through, direct), margins, self.field.inside(c))

    def chain(self, claims: np.ndarray) -> RelayChain:
        """The best path through a full set of claims: least gap, then shortest."""
        c = as_claims(claims, 2)
        nodes = np.vstack([self._terminals, c])
        is_disc = np.arange(len(nodes)) >= 2
        gap, d, clear = self._pair_gaps(nodes, nodes, is_disc, is_disc)
        count = len(nodes)
        # Dijkstra on (gap, length) pairs: a linked path always beats a shorter broken one.
        best: list[tuple[float, float]] = [(np.inf, np.inf)] * count
        previous = [-1] * count
        best[0] = (0.0, 0.0)
        heap = [(0.0, 0.0, 0)]
        done = [False] * count
        while heap:
            g, length, node = heapq.heappop(heap)
            if done[node]:
                continue
            done[node] = True
            if node == 1:
                break
            for other in range(count):
                if other == node or done[other]:
                    continue
                candidate = (g + float(gap[node, other]), length + float(d[node, other]))
                if candidate < best[other]:
                    best[other], previous[other] = candidate, node
                    heapq.heappush(heap, (*candidate, other))
        path = [1]
        while path[-1] != 0:
            path.append(previous[path[-1]])
        path.reverse()
        hops = list(zip(path, path[1:], strict=False))
        overlaps = [
            2.0 * self.signal_range_m - d[i, j] if is_disc[i] and is_disc[j] else np.nan
            for i, j in hops
        ]
        return RelayChain(
            positions_m=nodes[path].copy(),
            members=tuple(int(i) - 2 if i >= 2 else -1 for i in path),
            hop_lengths_m=np.array([d[i, j] for i, j in hops]),
            hop_overlaps_m=np.array(overlaps),
            hop_clear=np.array([bool(clear[i, j]) for i, j in hops]),
            # Reported in metres of link: a blocked hop bridges nothing (its whole length
            # is gap); the search's extra penalty for it only ranked the paths.
            gap_m=float(sum(d[i, j] if not clear[i, j] else gap[i, j] for i, j in hops)),
            length_m=float(best[1][1]),
        )

    # --- search hooks -------------------------------------------------------------------
    def limit_dim(self, claims: np.ndarray, max_dim: float) -> np.ndarray:
        """Claims unchanged: a disc's size is its radio's range, not something to concede.

        Time pressure in the relay lowers what an agent accepts (the bridged fraction),
        never the reach it offers; returning the claims (rather than ``None``) keeps the
        search from penalising a size it cannot change.
        """
        return self.canonical(claims)

    def suggestions(
        self,
        others: np.ndarray,
        max_dim: float | None,
        position_m: Sequence[float] | None,
    ) -> np.ndarray:
        """Public places worth trying first: points along the obstacle-free route, the
        buildings' corners, midpoints of every pair of known discs and terminals (where a
        missing relay would go), from every known disc one hop toward every corner (how
        a chain bends round a building), and the agent's own position."""
        nodes = np.vstack([self._terminals, others]) if len(others) else self._terminals
        i, j = np.triu_indices(len(nodes), 1)
        parts = [self._route_points, 0.5 * (nodes[i] + nodes[j])]
        if len(self._corners):
            parts.append(self._corners)
            toward = self._corners[None, :, :] - nodes[:, None, :]
            length = np.hypot(toward[..., 0], toward[..., 1])
            reach = np.minimum(length, self._hop_m) / np.maximum(length, 1e-9)
            parts.append((nodes[:, None, :] + toward * reach[..., None]).reshape(-1, 2))
        if position_m is not None:
            parts.append(np.asarray(position_m, dtype=float)[None, :2])
        return self.canonical(np.vstack(parts))

    # --- identity -----------------------------------------------------------------------
    def public_description(self) -> bytes:
        numbers = np.concatenate([
            self.station_a_m, self.station_b_m,
            [self.signal_range_m, self.required_overlap_m, self.field.clearance_m],
        ])
        shapes = b"".join(wkb.dumps(p, hex=False) for p in self.field.inflated)
        return numbers.astype("<f8").tobytes() + shapes
