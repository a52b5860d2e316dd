"""Shared fixtures of the negotiation tests: small areas and teams."""

from __future__ import annotations

import pytest
from shapely.geometry import Polygon


@pytest.fixture
def holed_area() -> Polygon:
    """A concave (L-shaped, notched) polygon with a hole, 1.2 km × 0.8 km."""
    return Polygon(
        [(0, 0), (1200, 0), (1200, 500), (800, 500), (800, 200), (500, 200), (500, 800),
         (0, 800)],
        [[(100, 150), (300, 150), (300, 450), (100, 450)]],
    )
