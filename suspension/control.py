"""Suspension controllers: the force each strut should add to the passive damper's.

Every controller maps one corner's measured state to an active force u (N, + = extension);
the actuated variants deliver F = u − c·v_rel, the damper's law plus u (see ``sim``).
Sensors are ideal; the controller runs at its own rate.

The interface (``ForceLaw``): any object with ``force(state: CornerState) -> float``, called per
corner at ``controller_hz``. The compiled run (``step.shipped_force``) runs the four shipped laws
below (exactly these classes); any other object — a user's law, or a subclass that overrides
``force`` — runs on the interpreted copy of the same step source, which calls its ``force``, with
the reason in the result's ``info["engine_note"]`` and a warning. It never crashes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.linalg import solve_continuous_are


@dataclass(frozen=True)
class CornerState:
    """Measured state of one corner (SI): travel (+ = extension), absolute velocities (+ up)."""

    travel: float
    travel_velocity: float
    body_velocity: float
    wheel_velocity: float
    tyre_deflection: float  # dynamic part, m (+ = more compressed than static)


class ControllerError(ValueError):
    pass


class ForceLaw(Protocol):
    """What the coupled loop calls at ``controller_hz``, per corner."""

    def force(self, state: CornerState) -> float:
        """Active force u (N, + = extension) on top of the passive damper's law."""
        ...


@dataclass(frozen=True)
class Skyhook:
    """u = −c_sky·ż_body: a damper to the sky on the body."""

    sky_damping_n_s_per_m: float = 2.0e4

    def force(self, s: CornerState) -> float:
        return -self.sky_damping_n_s_per_m * s.body_velocity


@dataclass(frozen=True)
class Groundhook:
    """u = +c_gnd·ż_wheel: a damper to the ground on the wheel (extension pushes the wheel down)."""

    ground_damping_n_s_per_m: float = 1.0e4

    def force(self, s: CornerState) -> float:
        return self.ground_damping_n_s_per_m * s.wheel_velocity


@dataclass(frozen=True)
class Hybrid:
    """u = α·skyhook + (1 − α)·groundhook."""

    sky_damping_n_s_per_m: float = 2.0e4
    ground_damping_n_s_per_m: float = 1.0e4
    alpha: float = 0.7

    def __post_init__(self) -> None:
        if not 0.0 <= self.alpha <= 1.0:
            raise ControllerError(f"controller.alpha must be in [0, 1], got {self.alpha!r}")

    def force(self, s: CornerState) -> float:
        return (-self.alpha * self.sky_damping_n_s_per_m * s.body_velocity
                + (1 - self.alpha) * self.ground_damping_n_s_per_m * s.wheel_velocity)


@dataclass(frozen=True)
class LQR:
    """Full-state feedback u = −K·x on the linear quarter car (damper included), x =
    [travel, ż_body, −tyre deflection, ż_wheel], minimising ∫ w_a·z̈_body² + w_s·travel² +
    w_t·(k_t·deflection)² + w_u·u² dt. ``gain`` holds K (set by ``design``)."""

    accel_weight: float = 1.0
    travel_weight: float = 1.0e3
    tyre_weight: float = 1.0e-8
    force_weight: float = 1.0e-10
    gain: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("accel_weight", "travel_weight", "tyre_weight"):
            if getattr(self, name) < 0:
                raise ControllerError(f"controller.{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.force_weight > 0:
            raise ControllerError(f"controller.force_weight must be > 0, got {self.force_weight!r}")

    def force(self, s: CornerState) -> float:
        k = self.gain
        return -(k[0] * s.travel + k[1] * s.body_velocity - k[2] * s.tyre_deflection + k[3] * s.wheel_velocity)


def quarter_car_matrices(ms: float, mu: float, ks: float, cs: float, kt: float) -> tuple[np.ndarray, ...]:
    """(A, B, E) of the linear quarter car with states [z_s − z_w, ż_s, z_w − z_r, ż_w],
    input u (N) and road velocity disturbance ż_r (m/s)."""
    a = np.array([[0, 1, 0, -1],
                  [-ks / ms, -cs / ms, 0, cs / ms],
                  [0, 0, 0, 1],
                  [ks / mu, cs / mu, -kt / mu, -cs / mu]], float)
    b = np.array([[0], [1 / ms], [0], [-1 / mu]], float)
    e = np.array([[0], [0], [-1], [0]], float)
    return a, b, e


def design_lqr(ctrl: LQR, ms: float, mu: float, ks: float, cs: float, kt: float) -> LQR:
    """LQR with the body-acceleration cross term, from the continuous algebraic Riccati equation."""
    a, b, _ = quarter_car_matrices(ms, mu, ks, cs, kt)
    acc_row, acc_u = a[1], b[1, 0]  # z̈_s = acc_row·x + acc_u·u
    q = ctrl.accel_weight * np.outer(acc_row, acc_row)
    q[0, 0] += ctrl.travel_weight
    q[2, 2] += ctrl.tyre_weight * kt ** 2
    n = ctrl.accel_weight * acc_u * acc_row[:, None]
    r = np.array([[ctrl.force_weight + ctrl.accel_weight * acc_u ** 2]])
    p = solve_continuous_are(a, b, q, r, s=n)
    k = np.linalg.solve(r, b.T @ p + n.T).ravel()
    return LQR(ctrl.accel_weight, ctrl.travel_weight, ctrl.tyre_weight, ctrl.force_weight, tuple(float(v) for v in k))


Controller = Skyhook | Groundhook | Hybrid | LQR
CONTROLLERS = {"skyhook": Skyhook, "groundhook": Groundhook, "hybrid": Hybrid, "lqr": LQR}


__all__ = ["CONTROLLERS", "Controller", "ControllerError", "CornerState", "ForceLaw", "Groundhook", "Hybrid", "LQR", "Skyhook",
           "design_lqr", "quarter_car_matrices"]
