"""The exact repair: agreed claims (fraction intervals) → a partition of [0, 1].

Time pressure leaves the agreed claims slightly off a tiling: small gaps nobody claims
and small overlaps. A survey cannot leave gaps, so after agreement the claims are turned
into consecutive intervals ``[c_0 = 0, c_1], [c_1, c_2], …, [c_{R−1}, c_R = 1]``:

1. order the claims by midpoint (the order the negotiation settled on);
2. put each cut midway between neighbours (the middle of their gap or overlap), so
   every share moves by at most half of each adjacent gap/overlap — the agreement is
   kept up to the slack time pressure left;
3. push any cut that would hand an agent part of one of its private forbidden spans
   back to the span's edge (the neighbour, who did not forbid it, takes it).

Agents with an empty claim get an empty interval. Because the area task's fraction
coordinate maps to cut lines exactly, the resulting strips partition the polygon
exactly (:meth:`negotiation.tasks.area.AreaSurveyTask.partition_geometries`).

    >>> repair_intervals(np.array([[0.0, 0.48], [0.5, 1.0]])).tolist()
    [[0.0, 0.49], [0.49, 1.0]]
    >>> repair_intervals(np.array([[0.0, 0.6], [0.5, 1.0]]), [np.array([[0.52, 0.58]]), None])
    Traceback (most recent call last):
    ...
    negotiation.errors.PartitionError: agent #0's agreed claim [0, 0.6] itself includes its forbidden span [0.52, 0.58]; the agreement is infeasible for it (was it reached?)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from negotiation.errors import PartitionError

_EMPTY = 1e-12
# Claims crossed the wire as float32: an end cut flush against a span may sit ~1e-7
# inside it. That is rounding, and the cut is moved to the span's edge below.
_ROUNDING = 1e-6


def _fmt(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):.4g}" for v in values) + "]"


def repair_intervals(
    claims: np.ndarray,
    forbidden: Sequence[np.ndarray | None] | None = None,
) -> np.ndarray:
    """Exact partition of [0, 1] closest to ``claims`` (``(R, 2)``); see module docstring.

    ``forbidden[i]`` are agent ``i``'s forbidden fraction spans (``(s, 2)``) or ``None``.
    Raises :class:`PartitionError` when an agreed claim itself includes one of its own
    forbidden spans, or when two neighbours both forbid the part between them.
    """
    claims = np.sort(np.clip(np.asarray(claims, dtype=float).reshape(-1, 2), 0.0, 1.0), axis=1)
    count = claims.shape[0]
    spans = [
        np.empty((0, 2)) if (forbidden is None or forbidden[i] is None)
        else np.asarray(forbidden[i], dtype=float).reshape(-1, 2)
        for i in range(count)
    ]
    for i in range(count):
        for span in spans[i]:
            if min(claims[i, 1], span[1]) - max(claims[i, 0], span[0]) > _ROUNDING:
                raise PartitionError(
                    f"agent #{i}'s agreed claim {_fmt(claims[i])} itself includes its "
                    f"forbidden span {_fmt(span)}; the agreement is infeasible for it (was "
                    "it reached?)"
                )
    result = np.zeros_like(claims)
    active = [i for i in range(count) if claims[i, 1] - claims[i, 0] > _EMPTY]
    if not active:
        raise PartitionError("every agreed claim is empty; nothing to partition")
    active.sort(key=lambda i: (claims[i, 0] + claims[i, 1], i))
    ordered = claims[active]
    cuts = np.concatenate([[0.0], 0.5 * (ordered[:-1, 1] + ordered[1:, 0]), [1.0]])
    cuts = np.clip(np.maximum.accumulate(cuts), 0.0, 1.0)
    # Forbidden spans: move the offending cut to the span's edge, at most a few passes
    # (each move only ever shrinks the agent that forbids, toward its agreed claim).
    for _ in range(2 * len(active) + 2):
        moved = False
        for position, agent in enumerate(active):
            low, high = cuts[position], cuts[position + 1]
            for span in spans[agent]:
                if min(high, span[1]) - max(low, span[0]) <= 1e-12:
                    continue
                if span[1] <= claims[agent, 0] + _ROUNDING:
                    cuts[position] = max(low, span[1])
                else:
                    cuts[position + 1] = min(high, span[0])
                low, high = cuts[position], cuts[position + 1]
                moved = True
        if not moved:
            break
        cuts = np.clip(np.maximum.accumulate(cuts), 0.0, 1.0)
    for position, agent in enumerate(active):
        for span in spans[agent]:
            if min(cuts[position + 1], span[1]) - max(cuts[position], span[0]) > 1e-12:
                raise PartitionError(
                    f"agent #{agent} and its neighbour both forbid fractions {_fmt(span)}; "
                    "nobody may survey that part, split the area or lift a zone"
                )
        result[agent] = (cuts[position], cuts[position + 1])
    for i in range(count):
        if i not in active:
            result[i] = (cuts[0], cuts[0])
    return result
