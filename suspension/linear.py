"""The linear full car: small motions about static equilibrium of the body's heave z, pitch θ and
roll φ and the four wheels' heights w, on the struts' springs and dampers, the anti-roll bars and
the tyres (SI; signs as in ``vehicle``: + strut travel s = extension, pitch + = nose down, roll + =
left side up). Generalised coordinates q = [z, θ, φ, w_fl, w_fr, w_rl, w_rr].

The body's inertias are the sprung body's (``vehicle.pitch_inertia``, ``roll_inertia_kg_m2``); the
MuJoCo model matches them by taking the wheels' pendulum terms off its own body
(``vehicle.body_inertia``); the stiffness has the sprung weight's geometric term, which the MuJoCo
car has by its geometry (see ``full_car``), so this is the MuJoCo car linearised. Used to design
the full car's LQR (``control``) and, in the tests, for the 7-DOF spectral closed form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .vehicle import GRAVITY, WHEEL_DROP_M, VehicleParams, corners, pitch_inertia


@dataclass(frozen=True)
class LinearCar:
    """M q̈ + C q̇ + K q = Tᵀ u + K_t·z_road + C_t·ż_road, with s = T q the strut travels."""

    mass: np.ndarray  # (7, 7)
    damping: np.ndarray  # (7, 7), N·s/m and N·m·s/rad
    stiffness: np.ndarray  # (7, 7)
    travel: np.ndarray  # T (4, 7): s = T q
    mount: np.ndarray  # G (4, 3): the strut tops' heights = G·[z, θ, φ]
    tyre_stiffness: np.ndarray  # (4,), N/m
    tyre_damping: np.ndarray  # (4,), N·s/m

    def road_input(self) -> tuple[np.ndarray, np.ndarray]:
        """(7, 4) generalised forces per unit road height and per unit road velocity under each wheel."""
        kz, cz = np.zeros((7, 4)), np.zeros((7, 4))
        kz[3:, :] = np.diag(self.tyre_stiffness)
        cz[3:, :] = np.diag(self.tyre_damping)
        return kz, cz

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of x = [q, q̇] (14 states) with the strut forces u (N, + = extension) as input."""
        m_inv = np.linalg.inv(self.mass)
        a = np.zeros((14, 14))
        a[:7, 7:] = np.eye(7)
        a[7:, :7] = -m_inv @ self.stiffness
        a[7:, 7:] = -m_inv @ self.damping
        b = np.zeros((14, 4))
        b[7:, :] = m_inv @ self.travel.T
        return a, b


def full_car(params: VehicleParams, strut_damping: bool = True) -> LinearCar:
    """The full car's linear model; ``strut_damping`` False leaves the struts' dampers out."""
    struts = corners("full_car", params)
    mount = np.array([[1.0, -c.x_m, c.y_m] for c in struts])
    travel = np.hstack([mount, -np.eye(4)])
    k_s = np.diag([c.spring_n_per_m for c in struts])
    c_s = np.diag([c.damping_n_s_per_m if strut_damping else 0.0 for c in struts])
    t = params.track_width_m
    bar = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]])  # s_left − s_right per axle
    k_bar = np.diag([params.front_anti_roll_n_m_per_rad, params.rear_anti_roll_n_m_per_rad]) / t ** 2
    k_t = np.array([c.tyre_n_per_m for c in struts])
    c_t = np.array([c.tyre_damping_n_s_per_m for c in struts])
    stiffness = travel.T @ (k_s + bar.T @ k_bar @ bar) @ travel
    stiffness[3:, 3:] += np.diag(k_t)
    # The sprung weight's geometric stiffness: the struts hold the wheels WHEEL_DROP_M below the
    # pitch and roll axes, so as the body tilts by θ the tyres' support moves under it by drop·θ and
    # the weight W tips it further: −W·drop in pitch and in roll. The MuJoCo car has it by
    # construction; the textbook half and full car leave it out (2 % of the pitch stiffness here).
    tip = 4 * params.sprung_mass_kg * GRAVITY * WHEEL_DROP_M
    stiffness[1, 1] -= tip
    stiffness[2, 2] -= tip
    damping = travel.T @ c_s @ travel
    damping[3:, 3:] += np.diag(c_t)
    mass = np.diag([4 * params.sprung_mass_kg, pitch_inertia("full_car", params), params.roll_inertia_kg_m2,
                    *([params.unsprung_mass_kg] * 4)])
    return LinearCar(mass, damping, stiffness, travel, mount, k_t, c_t)
