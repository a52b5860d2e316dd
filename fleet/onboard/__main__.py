"""``python -m fleet.onboard FLEET.toml --vehicle NAME --connect CONN``: run one agent."""

import sys

from fleet.onboard.agent_process import main

sys.exit(main())
