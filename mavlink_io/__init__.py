"""Everything that talks MAVLink: links, discovery, telemetry, mission transfer,
commands, signing, and the simulated vehicle endpoint.

pymavlink is wrapped in :mod:`mavlink_io.wire` alone. Knows nothing of shapely,
pyproj, Rerun or the negotiation.
"""
