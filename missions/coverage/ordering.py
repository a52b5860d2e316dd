"""Cell ordering (route stage): which cell next, and which way through it.

Each cell offers four *variants* (two pass patterns, each flown forwards or backwards),
so node ``4·c + v`` is cell ``c`` flown as variant ``v``. Given the cost from the start
to each node's entry, between one node's exit and another's entry, back from each
node's exit to the start, and inside each node, :func:`order_cells` finds the cheapest
tour that flies every cell once:

* up to :data:`EXACT_CELL_LIMIT` cells, exactly (dynamic programming over subsets,
  Held–Karp, vectorised over the nodes);
* beyond, nearest-neighbour construction, then 2-opt (reverse a stretch) and or-opt
  (move one cell) moves, alternating with a Viterbi pass that re-picks every cell's
  variant for the order found, until nothing helps.

Example (two cells on a line; start at the left):
    >>> import numpy as np
    >>> start = np.array([0., 9, 9, 9, 5, 9, 9, 9])
    >>> transit = np.full((8, 8), 9.0); transit[0, 4] = 1.0
    >>> end = np.full(8, 9.0); end[4] = 5.0
    >>> order_cells(start, transit, end, np.zeros(8))
    [0, 4]
"""

from __future__ import annotations

import numpy as np

EXACT_CELL_LIMIT = 10
VARIANTS = 4


def order_cells(
    start_cost: np.ndarray, transit_cost: np.ndarray, end_cost: np.ndarray, inner_cost: np.ndarray
) -> list[int]:
    """The visiting sequence of nodes (one per cell) with the least total cost."""
    cells = len(start_cost) // VARIANTS
    if cells == 0:
        return []
    if cells <= EXACT_CELL_LIMIT:
        return _held_karp(start_cost, transit_cost, end_cost, inner_cost, cells)
    return _two_opt(start_cost, transit_cost, end_cost, inner_cost, cells)


def _held_karp(start: np.ndarray, transit: np.ndarray, end: np.ndarray, inner: np.ndarray,
               cells: int) -> list[int]:
    nodes = cells * VARIANTS
    cell_of = np.arange(nodes) // VARIANTS
    bit_of = 1 << cell_of
    full = (1 << cells) - 1
    best = np.full((full + 1, nodes), np.inf)
    parent = np.full((full + 1, nodes), -1, dtype=np.int64)
    best[bit_of, np.arange(nodes)] = start + inner
    for mask in range(1, full + 1):
        row = best[mask]
        if not np.any(np.isfinite(row)):
            continue
        step = row[:, None] + transit
        previous = np.argmin(step, axis=0)
        value = step[previous, np.arange(nodes)] + inner
        free = (bit_of & mask) == 0
        targets = mask | bit_of[free]
        candidates = np.nonzero(free)[0]
        better = value[candidates] < best[targets, candidates]
        best[targets[better], candidates[better]] = value[candidates[better]]
        parent[targets[better], candidates[better]] = previous[candidates[better]]
    node = int(np.argmin(best[full] + end))
    mask = full
    order = [node]
    while True:
        previous = int(parent[mask, node])
        if previous < 0:
            break
        mask ^= int(bit_of[node])
        order.append(previous)
        node = previous
    return order[::-1]


def _viterbi(cell_order: list[int], start: np.ndarray, transit: np.ndarray, end: np.ndarray,
             inner: np.ndarray) -> tuple[float, list[int]]:
    """Best variants for a fixed cell order: (cost, nodes)."""
    first = [cell_order[0] * VARIANTS + v for v in range(VARIANTS)]
    value = start[first] + inner[first]
    back: list[np.ndarray] = []
    previous_nodes = np.array(first)
    for cell in cell_order[1:]:
        current = np.arange(cell * VARIANTS, cell * VARIANTS + VARIANTS)
        step = value[:, None] + transit[np.ix_(previous_nodes, current)]
        choice = np.argmin(step, axis=0)
        value = step[choice, np.arange(VARIANTS)] + inner[current]
        back.append(choice)
        previous_nodes = current
    value = value + end[previous_nodes]
    pick = int(np.argmin(value))
    total = float(value[pick])
    chosen = [pick]
    for choice in reversed(back):
        chosen.append(int(choice[chosen[-1]]))
    chosen.reverse()
    return total, [cell * VARIANTS + v for cell, v in zip(cell_order, chosen, strict=True)]


def _two_opt(start: np.ndarray, transit: np.ndarray, end: np.ndarray, inner: np.ndarray,
             cells: int) -> list[int]:
    # Nearest neighbour: from the start, always the cheapest next (entry + inside) node.
    unvisited = set(range(cells))
    sequence: list[int] = []
    cost_from = start
    while unvisited:
        candidates = [c * VARIANTS + v for c in sorted(unvisited) for v in range(VARIANTS)]
        node = min(candidates, key=lambda n: (cost_from[n] + inner[n], n))
        sequence.append(node)
        unvisited.discard(node // VARIANTS)
        cost_from = transit[node]
    for _ in range(20):
        sequence = _reverse_segments(sequence, start, transit, end, inner)
        sequence = _move_cells(sequence, start, transit, end, inner)
        _, revised = _viterbi([node // VARIANTS for node in sequence], start, transit, end, inner)
        if revised == sequence:
            break
        sequence = revised
    return sequence


def _reverse_segments(sequence: list[int], start: np.ndarray, transit: np.ndarray,
                      end: np.ndarray, inner: np.ndarray) -> list[int]:
    """2-opt: reverse stretches of the tour while that shortens it.

    Reversing a stretch flies each of its cells the other way (variant ``node ^ 1``) in
    the opposite order: the two legs at its ends change, and so do the legs inside it
    and its cells' own costs where flying a cell one way differs from the other (a fixed
    wing's one-way cells and returns; a tour judged on the end legs alone reversed
    such a stretch back and forth for ever). Every stretch from ``i`` is judged at once;
    the best is taken while it saves.
    """
    count = len(sequence)
    improved = True
    while improved:
        improved = False
        for i in range(count):
            seq = np.asarray(sequence)
            flipped = seq ^ 1
            js = np.arange(i, count)
            last = js == count - 1
            following = seq[np.minimum(js + 1, count - 1)]
            if i == 0:
                before, new_before = start[seq[0]], start[flipped[js]]
            else:
                before, new_before = transit[seq[i - 1], seq[i]], transit[seq[i - 1], flipped[js]]
            after = np.where(last, end[seq[js]], transit[seq[js], following])
            new_after = np.where(last, end[flipped[i]], transit[flipped[i], following])
            # Legs k -> k + 1 inside the stretch i..j, as flown and reversed.
            inside = np.concatenate([[0.0], np.cumsum(transit[seq[i:-1], seq[i + 1:]])])
            inside_reversed = np.concatenate(
                [[0.0], np.cumsum(transit[flipped[i + 1:], flipped[i:-1]])])
            cells = np.cumsum(inner[flipped[i:]] - inner[seq[i:]])
            with np.errstate(invalid="ignore"):
                delta = ((new_before + new_after + inside_reversed + cells)
                         - (before + after + inside))
            delta = np.where(np.isnan(delta), np.inf, delta)
            j = int(np.argmin(delta))
            if delta[j] < -1e-9:
                sequence[i : i + j + 1] = [int(node) ^ 1 for node in reversed(seq[i : i + j + 1])]
                improved = True
    return sequence


def _move_cells(sequence: list[int], start: np.ndarray, transit: np.ndarray,
                end: np.ndarray, inner: np.ndarray) -> list[int]:
    """Or-opt: move single cells (either way round, its own cost counted) to where they
    cost least."""

    def leg(a: int | None, b: int | None) -> float:
        if a is None and b is None:
            return 0.0
        if a is None:
            return float(start[b])
        if b is None:
            return float(end[a])
        return float(transit[a, b])

    improved = True
    while improved and len(sequence) > 2:
        improved = False
        for i in range(len(sequence)):
            node = sequence[i]
            prev = sequence[i - 1] if i > 0 else None
            nxt = sequence[i + 1] if i + 1 < len(sequence) else None
            saving = leg(prev, node) + leg(node, nxt) - leg(prev, nxt)
            rest = sequence[:i] + sequence[i + 1 :]
            best_gain, best_move = 1e-9, None
            for k in range(len(rest) + 1):
                a = rest[k - 1] if k > 0 else None
                b = rest[k] if k < len(rest) else None
                for candidate in (node, node ^ 1):
                    gain = saving - (leg(a, candidate) + leg(candidate, b) - leg(a, b)
                                     + float(inner[candidate] - inner[node]))
                    if gain > best_gain:
                        best_gain, best_move = gain, (k, candidate)
            if best_move is not None:
                k, candidate = best_move
                sequence = rest[:k] + [candidate] + rest[k:]
                improved = True
                break
    return sequence
