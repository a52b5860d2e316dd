"""The ground station's record of an on-board session (:class:`OnboardResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fleet.onboard.control import Report
from mavlink_io.tunnel import TunnelStats
from negotiation.area_negotiation import AreaAgreement
from negotiation.events import Outcome


@dataclass(frozen=True)
class OnboardResult:
    """An on-board negotiation's end, as the ground station saw it.

    ``agreement`` is what :func:`negotiate_area` returns in ground mode for the vehicles
    in ``agreement.names`` (those that joined). ``left_out`` never answered the
    invitation within the join timeout; ``refused`` declined it (vehicle -> reason);
    ``missing_reports`` took part but never reported the end; ``unverified`` are the
    vehicles whose part grew in the repair and which never confirmed it clear of their
    zones; ``consistent`` says every report of a remaining participant agreed with the
    one used.
    """

    agreement: AreaAgreement
    session_id: int
    invited: tuple[str, ...]
    joined: tuple[str, ...]
    left_out: tuple[str, ...]
    refused: dict[str, str]
    missing_reports: tuple[str, ...]
    unverified: tuple[str, ...]
    consistent: bool
    reports: dict[str, Report] = field(repr=False)
    tunnel: TunnelStats = field(repr=False)

    def summary(self) -> str:
        """A few lines for a terminal: outcome, shares, and who was left out and why."""
        a = self.agreement
        lines = [f"on-board negotiation (session {self.session_id}): {a.outcome.value} after "
                 f"{a.steps} steps, G = {a.coverage_ratio:.3f} of the area"]
        for name in a.names:
            share = a.repaired_shares.get(name)
            lines.append(f"  {name}: " + (f"{share:.3f} of the area" if share is not None
                                          else "no part"))
        for name in self.left_out:
            lines.append(f"  {name}: left out, its agent never answered; the others divided "
                         "the whole area")
        for name, reason in self.refused.items():
            lines.append(f"  {name}: refused ({reason})")
        for name in a.dropped:
            lines.append(f"  {name}: dropped during the negotiation (went silent)")
        return "\n".join(lines)


@dataclass
class Settled:
    """The end as the ground settles it (``OnboardCoordinator._settle``)."""

    outcome: Outcome
    steps: int | None
    remaining: list[str]
    dropped: list[str]
    claims: dict[str, tuple[float, ...]]
    parts: dict[str, np.ndarray]
    missing: tuple[str, ...]
    unverified: tuple[str, ...]
    consistent: bool
