"""Markers of the mavlink_io client tests."""

from __future__ import annotations

import pytest


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "sitl: runs against a real autopilot SITL binary named by an environment "
        "variable (FLEET_SITL_ARDUCOPTER); skipped without it")
