import subprocess
import sys


def test_fleet_help_runs():
    out = subprocess.run([sys.executable, "-m", "fleet.cli", "--help"], capture_output=True,
                         text=True, check=True)
    assert "fleet" in out.stdout
