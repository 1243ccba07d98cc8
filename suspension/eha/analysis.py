"""Sections 2-3 of the paper from the parameters: natural frequencies, gain, power demand.

Every figure is computed from the formulas; the paper's printed value sits beside it in
``PAPER_FIGURES`` so the CLI and README can show where they agree and where they do not.
"""

from __future__ import annotations

import math

from .params import RPM, EHAParams

# Section 3's operating point: a_1 = 1.5 % of the 50 mm half-stroke, attenuation η at 10 Hz.
OPERATING_AMPLITUDE_FRACTION = 0.015
OPERATING_ATTENUATION = 0.89125
OPERATING_FREQUENCY_HZ = 10.0

PAPER_FIGURES = {
    "hydraulic_natural_frequency_hz": 250.0,  # "above 250 Hz"
    "open_loop_gain_m_per_rad": 2.11e-4,  # "below 2.11e-4"
    "motor_natural_frequency_hz": 19.3,
    "motor_only_natural_frequency_hz": 22.6,
    "motor_speed_rpm": 1898.4,
    "motor_torque_nm": 15.0,
    "actuator_torque_nm": 0.049,
    "motor_power_w": 3800.0,
    "actuator_power_w": 33.8,
}


def hydraulic_natural_frequency_hz(params: EHAParams, load_mass_kg: float = 2000.0) -> float:
    """Eq. 5: (1/2π)·sqrt(B·(A² + K_vp·K_lk) / (M·V_1))."""
    h = params.hydraulic
    return math.sqrt(h.bulk_modulus_pa * (h.piston_area_m2 ** 2 + h.piston_damping_n_s_per_m * h.total_leakage)
                     / (load_mass_kg * h.cylinder_volume_m3)) / (2 * math.pi)


def open_loop_gain_m_per_rad(params: EHAParams) -> float:
    """Eq. 6: K_v = A·D / (A² + K_vp·K_lk), piston metres per pump radian."""
    h = params.hydraulic
    return h.piston_area_m2 * h.displacement_m3_per_rad / (h.piston_area_m2 ** 2 + h.piston_damping_n_s_per_m * h.total_leakage)


def motor_natural_frequency_hz(params: EHAParams, *, with_pump: bool = True) -> float:
    """Eq. 11: (1/2π)·sqrt((R·K_vm + K_t·K_c) / (L·J)), J with or without the pump rotor."""
    m = params.motor
    inertia = m.inertia if with_pump else m.motor_only_inertia
    return math.sqrt((m.resistance_ohm * m.viscous_nm_s_per_rad + m.torque_constant_nm_per_a * m.back_emf_v_s_per_rad)
                     / (m.inductance_h * inertia)) / (2 * math.pi)


def power_demand(params: EHAParams, frequency_hz: float = OPERATING_FREQUENCY_HZ, amplitude_m: float | None = None,
                 attenuation: float = OPERATING_ATTENUATION, load_mass_kg: float = 2000.0) -> dict[str, float]:
    """Eq. 12-18 peaks for a piston sine a·η·sin(2πft), leakage and friction neglected as in Section 3.

    Returns peak motor speed (r/min, Eq. 15), motor-pump inertial torque (N·m, Eq. 16), the torque
    that accelerating the load needs at the motor shaft (N·m, Eq. 13), and the peak powers (W) of
    Eq. 18 (motor-pump) and Eq. 14 (actuator): ½·J·(A/D)²·(aη)²·ω³ and ½·M·(aη)²·ω³.
    """
    h, m = params.hydraulic, params.motor
    a = (OPERATING_AMPLITUDE_FRACTION * h.stroke_half_m) if amplitude_m is None else amplitude_m
    w = 2 * math.pi * frequency_hz
    ratio = h.piston_area_m2 / h.displacement_m3_per_rad  # pump rad per piston metre
    x = a * attenuation
    return {
        "frequency_hz": frequency_hz,
        "amplitude_m": a,
        "piston_speed_m_s": x * w,
        "motor_speed_rpm": ratio * x * w / RPM,
        "motor_torque_nm": m.inertia * ratio * x * w ** 2,
        "actuator_torque_nm": load_mass_kg * x * w ** 2 / ratio,
        "motor_power_w": 0.5 * m.inertia * ratio ** 2 * x ** 2 * w ** 3,
        "actuator_power_w": 0.5 * load_mass_kg * x ** 2 * w ** 3,
    }


def load_characteristic(params: EHAParams, frequency_hz: float, amplitude_m: float | None = None,
                        attenuation: float = OPERATING_ATTENUATION, n: int = 200) -> tuple[list[float], list[float]]:
    """Eq. 17: the ellipse (speed r/min, torque N·m) the motor traverses over one cycle."""
    pd = power_demand(params, frequency_hz, amplitude_m, attenuation)
    phases = [2 * math.pi * k / (n - 1) for k in range(n)]
    return ([pd["motor_speed_rpm"] * math.cos(p) for p in phases], [pd["motor_torque_nm"] * math.sin(p) for p in phases])


def max_frequency_for_torque_hz(params: EHAParams, amplitude_m: float | None = None,
                                attenuation: float = OPERATING_ATTENUATION) -> float:
    """Frequency (Hz) at which Eq. 16's inertial torque reaches the motor's peak torque."""
    unit = power_demand(params, 1.0, amplitude_m, attenuation)["motor_torque_nm"]
    return math.sqrt(params.motor.peak_torque_nm / unit)


def analyze(params: EHAParams) -> dict[str, object]:
    """The figures of Sections 2-3 with the JSON keys of ``suspension eha analyze``."""
    return {
        "hydraulic_natural_frequency_hz": hydraulic_natural_frequency_hz(params),
        "open_loop_gain_m_per_rad": open_loop_gain_m_per_rad(params),
        "motor_natural_frequency_hz": motor_natural_frequency_hz(params, with_pump=True),
        "motor_only_natural_frequency_hz": motor_natural_frequency_hz(params, with_pump=False),
        "oil_stiffness_n_per_m": params.hydraulic.oil_stiffness_n_per_m,
        "rotor_equivalent_mass_kg": params.motor.inertia * (params.hydraulic.piston_area_m2
                                                            / params.hydraulic.displacement_m3_per_rad) ** 2,
        "torque_limited_frequency_hz": max_frequency_for_torque_hz(params),
        "power_demand": power_demand(params),
    }
