"""From a sub-area to a flyable lawnmower mission: geodesy, coverage pipeline, files.

Geometry is in local metres (shapely); :mod:`missions.geodesy` owns every pyproj call.
Knows nothing of MAVLink sockets or Rerun.
"""
