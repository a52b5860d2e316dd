"""One exit-code table for every command: the table itself, and the CLI as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from fleet_files import write_fleet

from fleet.config import ConfigError
from fleet.error_codes import (
    EXCEPTION_CODES,
    class_name,
    error_line,
    exception_class,
    exit_code_for,
)
from fleet.errors import KeyFileError, LinkFailure, UploadFailure, UsageError
from fleet.exit_codes import ExitCode
from fleet.onboard.agent_process import EXIT_CODES, AgentStatus
from fleet.planning import PlanningError
from mavlink_io.commands import CommandError, CommandResult
from mavlink_io.connection_strings import ConnectionStringError, LinkError
from mavlink_io.gcs import VehicleNotFoundError
from mavlink_io.types import MissionError, MissionResult
from missions.errors import InvalidPolygonError


@pytest.mark.parametrize(("exc", "code"), [
    (ConfigError("x"), ExitCode.CONFIG),
    (ConnectionStringError("udpx:1"), ExitCode.CONFIG),
    (KeyFileError("x"), ExitCode.CONFIG),
    (InvalidPolygonError("x"), ExitCode.CONFIG),
    (UsageError("x"), ExitCode.USAGE),
    (LinkFailure("x"), ExitCode.LINK),
    (LinkError("x"), ExitCode.LINK),
    (PlanningError("x"), ExitCode.NEGOTIATION),
    (UploadFailure("x"), ExitCode.UPLOAD),
    (MissionError(MissionResult.NO_SPACE), ExitCode.UPLOAD),
    (VehicleNotFoundError("no heartbeat from vehicle 3"), ExitCode.LINK),
    (CommandError("MAV_CMD_COMPONENT_ARM_DISARM", CommandResult.DENIED, 1), ExitCode.LINK),
    (KeyboardInterrupt(), ExitCode.INTERRUPTED),
    (ValueError("a bug"), ExitCode.INTERNAL),
    (KeyError("a bug"), ExitCode.INTERNAL),
    (AssertionError(), ExitCode.INTERNAL),
])
def test_each_error_has_its_code(exc, code):
    assert exit_code_for(exc) is code


def test_an_unexpected_error_is_a_bug_report_never_a_configuration_error():
    line = error_line(ValueError("could not convert string to float: 'x'"))
    assert line.startswith("internal error (ValueError: could not convert")
    assert "please report it" in line and "configuration" not in line


def test_the_table_rows_are_reachable_in_order():
    # A row after a row of one of its base classes would never match.
    kinds = [exception_class(name) for name, _ in EXCEPTION_CODES]
    for i, later in enumerate(kinds):
        assert not any(issubclass(later, earlier) for earlier in kinds[:i]), later


def test_every_row_names_the_class_where_it_is_defined():
    # The rows are names (the CLI starts without importing the packages): a class that
    # moves or is renamed must fail here, not turn its errors into "internal error".
    for name, _ in EXCEPTION_CODES:
        assert class_name(exception_class(name)) == name


def test_the_command_line_starts_without_the_packages():
    # fleet --help and the codes of the table, without shapely, pyproj, Rerun or
    # pymavlink (1.6 s before the first line of any command).
    script = ("import sys, fleet.cli; fleet.cli.build_parser().format_help(); "
              "print(sorted(m for m in ('shapely', 'pyproj', 'rerun', 'pymavlink') "
              "if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60, check=True)
    assert done.stdout.strip() == "[]"


def test_the_agent_uses_the_same_codes():
    assert EXIT_CODES[AgentStatus.AGREED] is ExitCode.OK
    assert EXIT_CODES[AgentStatus.NO_SESSION] is ExitCode.LINK
    assert {EXIT_CODES[s] for s in AgentStatus} <= set(ExitCode)
    assert all(EXIT_CODES[s] is ExitCode.NEGOTIATION for s in AgentStatus
               if s not in (AgentStatus.AGREED, AgentStatus.NO_SESSION))


def fleet(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fleet.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_help_lists_every_code_of_the_enum():
    out = fleet("--help")
    text = " ".join(out.stdout.split())
    for code in ExitCode:
        assert f"{int(code)} " in text
    assert "130 interrupted" in text and "1 internal error" in text


def test_json_prints_one_object_on_a_configuration_error(tmp_path):
    path = write_fleet(tmp_path)
    path.write_text(path.read_text().replace("cruise_speed_m_s", "crusie_speed_m_s", 1))
    out = fleet("run", str(path), "--json")
    assert out.returncode == ExitCode.CONFIG
    payload = json.loads(out.stdout)  # exactly one object: json.loads rejects trailing text
    assert payload["exit_code"] == 3 and "did you mean" in payload["error"]


def test_json_prints_one_object_with_every_vehicle_when_none_answers(tmp_path):
    out = fleet("run", str(write_fleet(tmp_path, vehicles=2)), "--connect-timeout", "0.5",
                "--json", "--out", str(tmp_path / "out"))
    assert out.returncode == ExitCode.LINK, out.stderr
    payload = json.loads(out.stdout)
    assert payload["exit_code"] == 4 and "no vehicle answered" in payload["error"]
    assert payload["outcome"] == "error"
    assert [v["state"] for v in payload["vehicles"]] == ["left_out", "left_out"]
    assert all(v["error"] == "left_out: never answered" for v in payload["vehicles"])


def test_a_bad_command_line_value_is_a_usage_error(tmp_path):
    out = fleet("sim", str(write_fleet(tmp_path)), "--loss", "2", "--duration", "0")
    assert out.returncode == ExitCode.USAGE and "--loss must be a fraction" in out.stderr
    assert "Traceback" not in out.stderr
