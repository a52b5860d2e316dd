"""Everything that talks MAVLink: links, discovery, telemetry, mission transfer,
commands, signing, and the simulated vehicle endpoint.

pymavlink is wrapped in :mod:`mavlink_io.wire` alone. Knows nothing of shapely,
pyproj, Rerun or the negotiation.

Front doors (what the rest of the project imports; import-linter holds ``fleet`` to them):
:mod:`.gcs` (the ground station: discovery, loss, routing), :mod:`.vehicle` (one vehicle
and one object per capability: mission, fence, rally, action, telemetry, signing),
:mod:`.links` (connection strings and links), :mod:`.signing` (keys), :mod:`.types`
(mission items, results, errors), :mod:`.autopilots` (each firmware's quirks),
:mod:`.router`, :mod:`.tunnel` (the TUNNEL transport) and :mod:`.sim` (the simulator).
Every other module is behind them.
"""
