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
    w_t·(k_t·deflection)² + w_u·u² dt. ``gain`` holds K (set by ``design_lqr``). On the full car the
    design is one, on the whole car's linear model: ``design_full_car_lqr``."""

    accel_weight: float = 1.0
    travel_weight: float = 1.0e3
    tyre_weight: float = 1.0e-8
    force_weight: float = 1.0e-10
    gain: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    # Set by ``design_full_car_lqr``: u = −G·y over the whole car (rows: corners; ``records.lqr_measures``).
    gain_matrix: tuple[tuple[float, ...], ...] = ()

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


def design_full_car_lqr(ctrl: LQR, params) -> LQR:
    """LQR on the full car's 14 states x = [q, q̇] (``linear.full_car``, dampers included), minimising
    the quarter car's cost summed over the corners: ∫ Σ_k w_a·a_k² + w_s·s_k² + w_t·(k_t·d_k)² +
    w_u·u_k² dt, with a_k the vertical acceleration of the body at strut k's top, s_k its travel and
    d_k its tyre's deflection (the road taken as the reference: d = −w). Riccati with the
    acceleration's cross term, as ``design_lqr``.

    The gain acts on what the car measures, ``gain_matrix`` over y = [s (4), d (4), ż, θ̇, φ̇, ẇ (4)]:
    the wheels' heights above their road points are −d, the strut tops' s − d, and the body's
    heave, pitch and roll the least-squares plane through those four points."""
    from .linear import full_car

    car = full_car(params)
    a, b = car.state_space()
    acc_x = car.mount @ a[7:10]  # a_k = acc_x·x + acc_u·u
    acc_u = car.mount @ b[7:10]
    q = ctrl.accel_weight * acc_x.T @ acc_x
    q[:7, :7] += ctrl.travel_weight * car.travel.T @ car.travel
    q[3:7, 3:7] += ctrl.tyre_weight * np.diag(car.tyre_stiffness ** 2)
    n = ctrl.accel_weight * acc_x.T @ acc_u
    r = ctrl.force_weight * np.eye(4) + ctrl.accel_weight * acc_u.T @ acc_u
    p = solve_continuous_are(a, b, q, r, s=n)
    k = np.linalg.solve(r, b.T @ p + n.T)  # u = −k·x
    plane = np.linalg.pinv(car.mount)  # [z, θ, φ] from the strut tops' heights
    k_body, k_wheel = k[:, :3], k[:, 3:7]
    g = np.hstack([k_body @ plane, -k_body @ plane - k_wheel, k[:, 7:10], k[:, 10:14]])
    return LQR(ctrl.accel_weight, ctrl.travel_weight, ctrl.tyre_weight, ctrl.force_weight,
               gain_matrix=tuple(tuple(float(v) for v in row) for row in g))


Controller = Skyhook | Groundhook | Hybrid | LQR
CONTROLLERS = {"skyhook": Skyhook, "groundhook": Groundhook, "hybrid": Hybrid, "lqr": LQR}


__all__ = ["CONTROLLERS", "Controller", "ControllerError", "CornerState", "ForceLaw", "Groundhook", "Hybrid", "LQR", "Skyhook",
           "design_full_car_lqr", "design_lqr", "quarter_car_matrices"]
