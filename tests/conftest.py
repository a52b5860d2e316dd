"""Shared test set-up. MAVLink 2 must be chosen before pymavlink is first imported."""

import os

os.environ.setdefault("MAVLINK20", "1")
