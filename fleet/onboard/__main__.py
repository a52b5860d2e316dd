"""``python -m fleet.onboard FLEET.toml --vehicle NAME --connect CONN``: run one agent.

Errors end as one line with the exit code of the one table (:mod:`fleet.error_codes`)."""

import sys

from fleet.error_codes import error_line, exit_code_for
from fleet.onboard.agent_process import main

try:
    code = main()
except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - one line and its code
    print(f"fleet agent: {error_line(exc)}", file=sys.stderr)
    code = int(exit_code_for(exc))
sys.exit(code)
