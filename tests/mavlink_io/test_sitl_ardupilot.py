"""The client against a real, stock ArduCopter / ArduPlane SITL (opt-in).

Set FLEET_SITL_ARDUCOPTER to an ``arducopter`` SITL binary and/or FLEET_SITL_ARDUPLANE
to an ``arduplane`` one (and, outside an ArduPilot build tree, FLEET_SITL_ARDUCOPTER_
DEFAULTS / FLEET_SITL_ARDUPLANE_DEFAULTS to the defaults sim_vehicle.py gives them:
Tools/autotest/default_params/copter.parm, Tools/autotest/models/plane.parm). Each test
is skipped without its binary. No parameter is changed beyond what the client sends.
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

COPTER = os.environ.get("FLEET_SITL_ARDUCOPTER")
PLANE = os.environ.get("FLEET_SITL_ARDUPLANE")
pytestmark = [pytest.mark.sitl, pytest.mark.slow, pytest.mark.timeout(420)]
needs_copter = pytest.mark.skipif(not COPTER, reason="set FLEET_SITL_ARDUCOPTER to run")
needs_plane = pytest.mark.skipif(not PLANE, reason="set FLEET_SITL_ARDUPLANE to run")
HOME = (40.4547, -3.7503)
# (model, defaults inside an ArduPilot tree, environment override)
_FLAVOURS = {"copter": ("quad", "Tools/autotest/default_params/copter.parm",
                        "FLEET_SITL_ARDUCOPTER"),
             "plane": ("plane", "Tools/autotest/models/plane.parm", "FLEET_SITL_ARDUPLANE")}


def _defaults(binary: str, flavour: str) -> str:
    _model, in_tree, env = _FLAVOURS[flavour]
    given = os.environ.get(f"{env}_DEFAULTS")
    if given:
        return given
    # <tree>/build/sitl/bin/arducopter -> <tree>/Tools/autotest/...
    return str(Path(binary).resolve().parents[3] / in_tree)


def _free_instance() -> int:
    for instance in range(20, 60):
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", 5760 + 10 * instance)) != 0:
                return instance
    raise RuntimeError("no free SITL instance port between 5960 and 6350")


@pytest.fixture
def sitl(tmp_path, request):
    flavour = getattr(request, "param", "copter")
    binary = COPTER if flavour == "copter" else PLANE
    instance = _free_instance()
    with open(tmp_path / "sitl.out", "w") as out:
        proc = subprocess.Popen(
            [binary, "--model", _FLAVOURS[flavour][0], "-w", "-I", str(instance), "--home",
             f"{HOME[0]},{HOME[1]},600,0", "--defaults", _defaults(binary, flavour)],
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


def _survey(p, fixed_wing: bool) -> list[MissionItem]:
    """A small survey-shaped mission from the vehicle's position (as missions/ builds one)."""
    step_deg, alt_m = (0.003, 60.0) if fixed_wing else (0.0002, 20.0)
    items = [MissionItem(seq=0, command=22, frame=6, param1=15.0 if fixed_wing else 0.0,
                         param4=math.nan, latitude_e7=_e7(p.latitude_deg),
                         longitude_e7=_e7(p.longitude_deg), altitude_m=alt_m),
             MissionItem(seq=1, command=178, frame=2, param1=0.0 if fixed_wing else 1.0,
                         param2=18.0 if fixed_wing else 5.0, param3=-1.0)]
    for i in range(3):
        items.append(MissionItem(seq=len(items), command=16, frame=6, param4=math.nan,
                                 latitude_e7=_e7(p.latitude_deg + step_deg * (i + 1)),
                                 longitude_e7=_e7(p.longitude_deg), altitude_m=alt_m))
    items.append(MissionItem(seq=len(items), command=20, frame=2))
    return items


@needs_plane
@pytest.mark.parametrize("sitl", ["plane"], indirect=True)
def test_stock_arduplane_arms_in_auto_and_takes_off(sitl):
    with GroundStation(sitl) as gcs:
        v = gcs.wait_for_vehicle(timeout_s=30)
        v.wait_ready(180)
        report = v.mission.upload(_survey(v.telemetry.position, fixed_wing=True), attempts=3)
        assert report.verified and report.attempts == 1
        assert v.action.start_survey(timeout_s=60) == ["mode AUTO", "arm"]
        assert v.telemetry.wait_for(lambda t: t.position is not None
                                    and t.position.relative_altitude_m > 10, 60)
        v.action.return_to_launch()


@needs_copter
def test_stock_arducopter_streams_gets_ready_verifies_and_starts(sitl):
    with GroundStation(sitl) as gcs:
        v = gcs.wait_for_vehicle(timeout_s=30)
        assert v.streams.wait_until_flowing(30, ("GLOBAL_POSITION_INT", "GPS_RAW_INT",
                                                 "EKF_STATUS_REPORT"))
        r = v.wait_ready(180)
        assert r.has_3d_fix and r.estimator_healthy and r.home_set
        report = v.mission.upload(_survey(v.telemetry.position, fixed_wing=False), attempts=3)
        assert report.verified and report.attempts == 1
        assert v.action.start_survey(timeout_s=60) == ["mode GUIDED", "arm", "mission start"]
        assert v.telemetry.wait_for(lambda t: t.position is not None
                                    and t.position.relative_altitude_m > 10, 60)
        assert v.telemetry.mode == "AUTO"
        v.action.return_to_launch()


@needs_copter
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
