"""The MAVLink mission protocol, client side: upload, download and clear a vehicle's
mission, fence or rally list, with the retries of the best ground stations.

This module gathers the public names; the protocol lives in
:mod:`~mavlink_io.mission_upload` (vehicle-driven, with early re-sends),
:mod:`~mavlink_io.mission_download` (client-driven, RTT-paced re-requests) and
:mod:`~mavlink_io.transfer_common` (configuration, progress and results).

Example (see :class:`~mavlink_io.vehicle.MissionList` for the usual entry point)::

    stats = upload_items(vehicle, items, MissionType.MISSION, vehicle.autopilot)
    items_back, home, stats = download_items(vehicle, MissionType.MISSION, vehicle.autopilot)
"""

from mavlink_io.mission_download import clear_items, download_items
from mavlink_io.mission_upload import upload_items
from mavlink_io.transfer_common import (
    ProgressCallback,
    TransferConfig,
    TransferProgress,
    TransferStats,
)

__all__ = ["ProgressCallback", "TransferConfig", "TransferProgress", "TransferStats",
           "clear_items", "download_items", "upload_items"]
