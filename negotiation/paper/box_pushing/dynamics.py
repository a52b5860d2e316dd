"""Planar yaw dynamics of a pushed box, and the torque it needs over one push period.

The box turns about its centre (its translation is not modelled: only its heading
matters to the task). With ``I`` the yaw inertia, ``b`` the viscous floor damping and
``τ_c`` the Coulomb (dry) friction torque::

    I · ω' = τ − b · ω − τ_c · sign(ω)      (ω stays 0 while |τ| ≤ τ_c: stiction)

:meth:`BoxModel.advance` integrates this (semi-implicit Euler, small steps) for a constant
applied torque. :meth:`BoxModel.torque_demand` is the public planner both robots run at
the start of every period: the constant torque that, by the viscous model in closed
form, brings the heading at the end of the period closest to the target while arriving
slowly (a one-step predictive law), plus the dry friction it has to overcome, capped at
what the team may apply. Both robots see the box, so this number is public: it is the
task ``T`` they divide.

    >>> box = BoxModel()
    >>> demand = box.torque_demand(0.0, 0.0, 1.0, period_s=3.0)
    >>> bool(0.0 < demand <= box.max_torque_nm)
    True
    >>> heading, rate = box.advance(0.0, 0.0, demand, 3.0)
    >>> bool(0.3 < heading[-1] < 1.2)
    True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from negotiation.errors import NegotiationInputError


def wrap_angle_rad(angle_rad: float | np.ndarray) -> float | np.ndarray:
    """Angle folded into ``(−π, π]``.

    >>> round(float(wrap_angle_rad(3 * np.pi / 2)), 6)
    -1.570796
    """
    return np.pi - np.mod(np.pi - np.asarray(angle_rad, dtype=float), 2.0 * np.pi)


@dataclass(frozen=True)
class BoxModel:
    """The box: yaw inertia, floor friction, and the planner's gains and torque cap.

    Defaults: a 60 kg crate 2.0 m × 1.2 m (``I = m (a² + b²) / 12 ≈ 27 kg·m²``) on a
    rough floor. ``rate_weight_s`` weighs the end-of-period turn rate against the heading
    error in the planner (a larger value arrives more slowly, with less overshoot);
    below ``deadband_nm`` of needed torque (friction aside) the planner asks for nothing.
    ``max_torque_nm`` caps the demand (public: what the box may take).
    """

    inertia_kg_m2: float = 27.2
    damping_nm_s: float = 30.0
    dry_friction_nm: float = 4.0
    max_torque_nm: float = 40.0
    rate_weight_s: float = 2.0
    deadband_nm: float = 0.3
    step_s: float = 0.01

    def __post_init__(self) -> None:
        for name in ("inertia_kg_m2", "damping_nm_s", "max_torque_nm", "step_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise NegotiationInputError(f"box {name}={value} must be positive")
        for name in ("dry_friction_nm", "rate_weight_s", "deadband_nm"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise NegotiationInputError(f"box {name}={value} must be non-negative")
        if self.dry_friction_nm >= self.max_torque_nm:
            raise NegotiationInputError(
                f"the box's dry friction {self.dry_friction_nm} N·m is not below the torque "
                f"cap {self.max_torque_nm} N·m: it could never turn"
            )

    def advance(
        self, heading_rad: float, rate_rad_s: float, torque_nm: float, duration_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Heading and rate at every integration step over ``duration_s`` (the last entry
        is the state at the end), under a constant applied ``torque_nm``."""
        steps = max(1, int(round(duration_s / self.step_s)))
        dt = duration_s / steps
        heading = np.empty(steps)
        rate = np.empty(steps)
        theta, omega = float(heading_rad), float(rate_rad_s)
        inertia, damping, dry = self.inertia_kg_m2, self.damping_nm_s, self.dry_friction_nm
        for k in range(steps):
            if omega == 0.0 and abs(torque_nm) <= dry:
                pass  # stiction holds the box
            else:
                friction = dry * np.sign(omega if omega != 0.0 else torque_nm)
                new_omega = omega + dt * (torque_nm - damping * omega - friction) / inertia
                # Dry friction stops the box rather than reversing it.
                if omega != 0.0 and np.sign(new_omega) != np.sign(omega) and abs(torque_nm) <= dry:
                    new_omega = 0.0
                omega = new_omega
                theta += dt * omega
            heading[k], rate[k] = theta, omega
        return heading, rate

    def torque_demand(
        self, heading_rad: float, rate_rad_s: float, target_rad: float, period_s: float
    ) -> float:
        """The constant torque for the next ``period_s`` (signed, N·m; see module doc)."""
        if not period_s > 0:
            raise NegotiationInputError(f"push period {period_s} s must be positive")
        tau = self.inertia_kg_m2 / self.damping_nm_s
        decay = np.exp(-period_s / tau)
        b = self.damping_nm_s
        error = float(wrap_angle_rad(target_rad - heading_rad))
        # End state, affine in the torque u: θ1 − θ0 = a0 + a1 u, ω1 = c0 + c1 u.
        a0 = rate_rad_s * tau * (1.0 - decay)
        a1 = (period_s - tau * (1.0 - decay)) / b
        c0 = rate_rad_s * decay
        c1 = (1.0 - decay) / b
        k = self.rate_weight_s
        u = (a1 * (error - a0) - k * k * c1 * c0) / (a1 * a1 + k * k * c1 * c1)
        # Below the deadband the box is where it should be: pushing just against dry
        # friction would not move it, so there is nothing to do this period.
        if abs(u) <= self.deadband_nm:
            return 0.0
        u += self.dry_friction_nm * np.sign(u)
        return float(np.clip(u, -self.max_torque_nm, self.max_torque_nm))
