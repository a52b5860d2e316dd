"""The client against a real, stock ArduCopter SITL (opt-in).

Set FLEET_SITL_ARDUCOPTER to an ``arducopter`` SITL binary (and, if it is not in an
ArduPilot build tree, FLEET_SITL_ARDUCOPTER_DEFAULTS to its Tools/autotest/
default_params/copter.parm, the defaults sim_vehicle.py gives it). Skipped otherwise.
No parameter is changed beyond what the client itself sends.
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
from pathlib import Path

import pytest

from mavlink_io.gcs import GroundStation, SigningProblemError
from mavlink_io.links import wait_until
from mavlink_io.signing import signing_for_link
from mavlink_io.types import MissionItem

BINARY = os.environ.get("FLEET_SITL_ARDUCOPTER")
pytestmark = [pytest.mark.sitl, pytest.mark.slow,
              pytest.mark.skipif(not BINARY, reason="set FLEET_SITL_ARDUCOPTER to run")]
HOME = (40.4547, -3.7503)


def _defaults() -> str:
    given = os.environ.get("FLEET_SITL_ARDUCOPTER_DEFAULTS")
    if given:
        return given
    # <tree>/build/sitl/bin/arducopter -> <tree>/Tools/autotest/default_params/copter.parm
    return str(Path(BINARY).resolve().parents[3] / "Tools/autotest/default_params/copter.parm")


def _free_instance() -> int:
    for instance in range(20, 60):
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", 5760 + 10 * instance)) != 0:
                return instance
    raise RuntimeError("no free SITL instance port between 5960 and 6350")


@pytest.fixture
def sitl(tmp_path):
    instance = _free_instance()
    with open(tmp_path / "sitl.out", "w") as out:
        proc = subprocess.Popen(
            [BINARY, "--model", "quad", "-w", "-I", str(instance), "--home",
             f"{HOME[0]},{HOME[1]},600,0", "--defaults", _defaults()],
            cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT)
        try:
            # SITL listens once it prints this (and then waits for its first client).
            assert wait_until(lambda: "Waiting for connection" in
                              (tmp_path / "sitl.out").read_text(errors="replace"), 30.0, 0.1)
            yield f"tcp:127.0.0.1:{5760 + 10 * instance}"
        finally:
            proc.terminate()
            proc.wait(10)


def _e7(deg: float) -> int:
    return int(round(deg * 1e7))


def test_stock_arducopter_streams_gets_ready_verifies_and_starts(sitl):
    with GroundStation(sitl) as gcs:
        v = gcs.wait_for_vehicle(timeout_s=30)
        assert v.streams.wait_until_flowing(30, ("GLOBAL_POSITION_INT", "GPS_RAW_INT",
                                                 "EKF_STATUS_REPORT"))
        r = v.wait_ready(180)
        assert r.has_3d_fix and r.estimator_healthy and r.home_set
        p = v.telemetry.position
        items = [MissionItem(seq=0, command=22, frame=6, param4=math.nan,
                             latitude_e7=_e7(p.latitude_deg), longitude_e7=_e7(p.longitude_deg),
                             altitude_m=20.0),
                 MissionItem(seq=1, command=178, frame=2, param1=1.0, param2=5.0, param3=-1.0)]
        for i in range(3):
            items.append(MissionItem(seq=len(items), command=16, frame=6, param4=math.nan,
                                     latitude_e7=_e7(p.latitude_deg + 0.0002 * (i + 1)),
                                     longitude_e7=_e7(p.longitude_deg), altitude_m=20.0))
        items.append(MissionItem(seq=len(items), command=20, frame=2))
        report = v.mission.upload(items, attempts=3)
        assert report.verified and report.attempts == 1
        assert v.action.start_survey(timeout_s=60) == ["mode GUIDED", "arm", "mission start"]
        assert v.telemetry.wait_for(lambda t: t.position is not None
                                    and t.position.relative_altitude_m > 10, 60)
        assert v.telemetry.mode == "AUTO"
        v.action.return_to_launch()


def test_stock_arducopter_signing_is_provisioned_and_cleared(sitl):
    key = bytes(range(1, 33))
    with GroundStation(sitl, signing=signing_for_link(key)) as gcs, \
            pytest.raises(SigningProblemError, match="sends unsigned frames"):
        gcs.wait_for_vehicle(timeout_s=8)
    with GroundStation(sitl) as gcs:
        v = gcs.wait_for_vehicle(timeout_s=10)
        v.signing.provision(key)
        v.mission.clear()  # a round trip, both ends signing
        v.signing.clear()
        assert gcs.links[0].codec.signing is None
