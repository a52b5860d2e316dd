"""The division: recursive straight cuts, each a bilateral bargain between two coalitions.

Where to start: :func:`negotiation.division.recursive.divide_area` (the negotiated
division) and :func:`negotiation.division.recursive.oracle_divide` (the centralised
optimiser over the same partition family and time model), then
:func:`negotiation.division.trades.trade_with_neighbours` (neighbours trading area by
their planned missions); ``docs/division.md`` argues
the choice of the family.
"""

from negotiation.division.bargain import CutSettings
from negotiation.division.pieces import (
    Piece,
    SideLines,
    as_region,
    in_parts_beyond,
    line_stretches,
)
from negotiation.division.recursive import (
    Division,
    DivisionAgentSpec,
    TreeNode,
    divide_area,
    oracle_cut,
    oracle_divide,
)
from negotiation.division.time_model import (
    PieceEstimate,
    PieceSeconds,
    SideProfile,
    SideSeconds,
    balanced_seconds,
)
from negotiation.division.trades import TradeReport, hand_over_slivers, trade_with_neighbours

__all__ = [
    "CutSettings",
    "Division",
    "DivisionAgentSpec",
    "Piece",
    "PieceEstimate",
    "PieceSeconds",
    "SideLines",
    "SideProfile",
    "SideSeconds",
    "TradeReport",
    "TreeNode",
    "as_region",
    "balanced_seconds",
    "divide_area",
    "hand_over_slivers",
    "in_parts_beyond",
    "line_stretches",
    "oracle_cut",
    "oracle_divide",
    "trade_with_neighbours",
]
