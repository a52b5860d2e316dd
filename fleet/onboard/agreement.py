"""The ground station's side of the end: agreed claims -> the same AreaAgreement as ground mode.

On the ground, :func:`negotiation.area_negotiation.negotiate_area` repairs the agreed claims
into an exact partition knowing every vehicle's forbidden zones. On board nobody knows
them all, so the repair is split (:func:`merge_final_claims`): the ground computes the
repair without any zones (the cuts midway between neighbours); each agent computes the
same repair with its own zones only and reports its own part; a part that differs
moves the cut(s) it shares with its neighbours, and only ever shrinks the agent that
asked (the repair never hands anyone part of a zone it forbids). Two neighbours both
moving their shared cut means both forbid what lies between: no partition exists, as
in ground mode (:class:`negotiation.errors.PartitionError`). A neighbour whose part
grew by such a move checks the grown part against its own zones once more
(:func:`parts_to_check`; the ground sends it a ``Part``): if a zone of its lies there
too, the two neighbours' zones leave nobody to survey what is between them, and the
ground repair would have failed as well. Otherwise the merge equals the ground repair.

    >>> claims = np.array([[0.0, 0.48], [0.5, 1.0]])
    >>> merge_final_claims(claims, [None, None]).tolist()
    [[0.0, 0.49], [0.49, 1.0]]
    >>> merge_final_claims(claims, [None, (0.495, 1.0)]).tolist()  # agent 1 forbids 0.49..0.495
    [[0.0, 0.495], [0.495, 1.0]]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from negotiation.area_negotiation import AreaAgentSpec, AreaAgreement, assemble_agreement
from negotiation.errors import PartitionError
from negotiation.partition import repair_intervals
from negotiation.tasks.area import AreaSurveyTask

_EMPTY = 1e-12  # as negotiation.partition: a claim shorter than this is empty


def merge_final_claims(
    claims: np.ndarray, finals: Sequence[tuple[float, ...] | None]
) -> np.ndarray:
    """The exact partition from agreed ``claims`` (``(R, 2)``) and each agent's own repaired
    part ``finals[i]`` (see the module docstring): ``None`` when its report is missing
    (its cuts stay midway), ``()`` when it reported that no part of the agreement is
    feasible for it (a PartitionError, as the ground repair would raise)."""
    claims = np.sort(np.clip(np.asarray(claims, dtype=float).reshape(-1, 2), 0.0, 1.0), axis=1)
    base = repair_intervals(claims)
    active = [i for i in range(len(claims)) if claims[i, 1] - claims[i, 0] > _EMPTY]
    active.sort(key=lambda i: (claims[i, 0] + claims[i, 1], i))
    cuts = [float(base[active[0], 0])] + [float(base[i, 1]) for i in active]
    proposals: dict[int, list[tuple[int, float]]] = {}
    for position, agent in enumerate(active):
        final = finals[agent]
        if final is None:
            continue
        if len(final) == 0:
            raise PartitionError(
                f"agent #{agent}'s agreed claim includes its own private constraint; the "
                "agreement is infeasible for it (was it reached?)")
        if len(final) != 2:
            raise PartitionError(f"agent #{agent} reported a final part with {len(final)} "
                                 "numbers; an area part is an interval of two")
        low, high = float(final[0]), float(final[1])
        if not cuts[position] <= low <= high <= cuts[position + 1]:
            raise PartitionError(
                f"agent #{agent}'s final part [{low:.6g}, {high:.6g}] is not inside its "
                f"repaired part [{cuts[position]:.6g}, {cuts[position + 1]:.6g}]; a repair "
                "may only shrink the agent that asks")
        if low != cuts[position]:
            proposals.setdefault(position, []).append((agent, low))
        if high != cuts[position + 1]:
            proposals.setdefault(position + 1, []).append((agent, high))
    for position, moves in proposals.items():
        if len(moves) > 1:
            (a, _), (b, _) = moves[:2]
            raise PartitionError(
                f"agents #{a} and #{b} both forbid the part around fraction "
                f"{cuts[position]:.6g} between them; nobody may survey it, split the area or "
                "lift a zone")
        cuts[position] = moves[0][1]
    result = np.zeros_like(claims)
    for position, agent in enumerate(active):
        result[agent] = (cuts[position], cuts[position + 1])
    for i in range(len(claims)):
        if i not in active:
            result[i] = (cuts[0], cuts[0])
    return result


def parts_to_check(merged: np.ndarray, finals: Sequence[tuple[float, ...] | None]) -> list[int]:
    """Indices of agents whose merged part is not inside the part they checked themselves.

    >>> parts_to_check(np.array([[0.0, 0.495], [0.495, 1.0]]), [(0.0, 0.49), (0.495, 1.0)])
    [0]
    """
    out = []
    for i, (low, high) in enumerate(np.asarray(merged, dtype=float)):
        if high - low <= _EMPTY:
            continue  # an empty part: nothing to fly, nothing to forbid
        final = finals[i]
        if final is None or len(final) != 2 or not (final[0] <= low and high <= final[1]):
            out.append(i)
    return out


def repaired_parts(
    remaining: Sequence[str],
    claims: Mapping[str, Sequence[float]],
    finals: Mapping[str, tuple[float, ...] | None],
) -> dict[str, np.ndarray]:
    """Each remaining participant's part of the exact partition (see the module doc)."""
    remaining = [n for n in remaining if n in claims]
    if len(remaining) == 1:
        return {remaining[0]: np.array([0.0, 1.0])}
    if not remaining:
        return {}
    matrix = np.vstack([np.asarray(claims[n], dtype=float) for n in remaining])
    fixed = merge_final_claims(matrix, [finals.get(n) for n in remaining])
    return {n: fixed[k] for k, n in enumerate(remaining)}


def area_agreement(
    task: AreaSurveyTask,
    specs: Sequence[AreaAgentSpec],
    discount_factors: Sequence[float],
    **ending: object,
) -> AreaAgreement:
    """An :class:`AreaAgreement` built exactly as :func:`negotiate_area` builds it
    (:func:`negotiation.area_negotiation.assemble_agreement`), from the claims the agents
    reported and their parts from :func:`repaired_parts`."""
    return assemble_agreement(task, specs, discount_factors, **ending)  # type: ignore[arg-type]
