"""Cell ordering (route stage): which cell next, and which way through it.

Each cell offers four *variants* (two pass patterns, each flown forwards or backwards),
so node ``4·c + v`` is cell ``c`` flown as variant ``v``. Given the cost from the start
to each node's entry, between one node's exit and another's entry, back from each
node's exit to the start, and inside each node, :func:`order_cells` finds the cheapest
tour that flies every cell once:

* up to :data:`EXACT_CELL_LIMIT` cells, exactly (dynamic programming over subsets,
  Held–Karp, vectorised over the nodes);
* beyond, nearest-neighbour construction then 2-opt moves on the cell order, each order
  scored with its best variants (a Viterbi pass), until no move helps.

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


def _held_karp(start, transit, end, inner, cells: int) -> list[int]:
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


def _viterbi(cell_order: list[int], start, transit, end, inner) -> tuple[float, list[int]]:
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


def _two_opt(start, transit, end, inner, cells: int) -> list[int]:
    # Nearest neighbour: from the start, always the cheapest next (entry + inside) node.
    unvisited = set(range(cells))
    order: list[int] = []
    cost_from = start
    while unvisited:
        candidates = [c * VARIANTS + v for c in sorted(unvisited) for v in range(VARIANTS)]
        node = min(candidates, key=lambda n: (cost_from[n] + inner[n], n))
        order.append(node // VARIANTS)
        unvisited.discard(node // VARIANTS)
        cost_from = transit[node]
    best_cost, best_nodes = _viterbi(order, start, transit, end, inner)
    improved = True
    rounds = 0
    while improved and rounds < 50:
        improved = False
        rounds += 1
        for i in range(cells - 1):
            for j in range(i + 1, cells):
                trial = order[:i] + order[i : j + 1][::-1] + order[j + 1 :]
                cost, nodes = _viterbi(trial, start, transit, end, inner)
                if cost < best_cost - 1e-9:
                    order, best_cost, best_nodes, improved = trial, cost, nodes, True
    return best_nodes
