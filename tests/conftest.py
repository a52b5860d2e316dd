"""Shared test set-up. MAVLink 2 must be chosen before pymavlink is first imported."""

import os

os.environ.setdefault("MAVLINK20", "1")


def pytest_collection_modifyitems(config, items):
    """The slow tests first, in their order: pytest-xdist hands tests out in this order,
    so the long ones start early on every worker instead of one starting near the end
    and running on alone (the suite took 208-299 s on two cores, the tail most of the
    spread)."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
