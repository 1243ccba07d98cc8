"""The EHA drive: discrete cascade of PI loops (current ⊂ speed ⊂ outer) with anti-windup; this
module derives its gains and limits, ``step.drive_update`` runs it.

Every loop is a PI with clamping anti-windup: its integrator stops whenever its output is at a
limit and the error would drive it further. The outer loop runs in one of two modes:

* ``position``: the paper's bench (Fig. 6) — piston position command, m;
* ``force``: what the vehicle needs — force demand on the piston, N (+ = extension), tracked as
  a load-pressure reference with flow feed-forward (pump supplies piston, leakage and bypass flow).
"""

from __future__ import annotations

import math

from .params import EHAParams


class CascadeDrive:
    """The drive's gains, limits and loop ratios for an EHA step ``dt`` (s); each loop period must be
    an integer multiple of it. The loops themselves run in ``step.drive_update``, once per EHA step."""

    def __init__(self, params: EHAParams, dt: float, mode: str) -> None:
        if mode not in ("position", "force"):
            raise ValueError(f"drive mode must be 'position' or 'force', got {mode!r}")
        self.mode = mode
        drive, motor, hyd = params.drive, params.motor, params.hydraulic
        self.ratio_current = _rate_ratio("current_loop_hz", drive.current_loop_hz, dt)
        self.ratio_speed = _rate_ratio("speed_loop_hz", drive.speed_loop_hz, dt)
        self.ratio_outer = _rate_ratio("outer_loop_hz", drive.outer_loop_hz, dt)
        self.t_current = self.ratio_current * dt
        self.t_speed = self.ratio_speed * dt
        self.t_outer = self.ratio_outer * dt

        w_i = 2 * math.pi * drive.current_bandwidth_hz
        self.kp_i = motor.inductance_h * w_i  # V/A: pole-zero cancellation of the armature L/R
        self.ki_i = motor.resistance_ohm * w_i  # V/(A·s)
        w_s = 2 * math.pi * drive.speed_bandwidth_hz
        self.kp_w = drive.tuned_inertia_kg_m2 * w_s / motor.torque_constant_nm_per_a  # A per rad/s
        self.ki_w = self.kp_w * w_s * drive.speed_integral_ratio
        self.kx = 2 * math.pi * drive.position_bandwidth_hz  # (m/s) per m
        self.ki_x = self.kx * drive.position_integral_per_s
        self.kv_ff = drive.position_velocity_feedforward
        w_p = 2 * math.pi * drive.pressure_bandwidth_hz
        self.kp_p = hyd.oil_capacitance * w_p  # m³/s per Pa
        self.ki_p = self.kp_p * drive.pressure_integral_per_s
        self.ff_inertia = drive.inertia_feedforward
        self.ff_load = drive.load_torque_feedforward
        self.k_pf = drive.pressure_feedback_m3_per_s_pa
        # Braking curve: the rotor can stop from ω within a piston travel A·ω²·J / (2·D·T_brake).
        t_brake = drive.braking_torque_fraction * motor.peak_torque_nm
        self.brake_w2_per_m = (2 * t_brake * hyd.piston_area_m2 / (motor.inertia * hyd.displacement_m3_per_rad)
                               if t_brake > 0 else math.inf)

        self.area = hyd.piston_area_m2
        self.disp = hyd.displacement_m3_per_rad
        self.leak_total = hyd.total_leakage + hyd.bypass_m3_per_s_pa
        self.vp = hyd.piston_damping_n_s_per_m
        self.p_relief = hyd.relief_pressure
        self.inertia = motor.inertia  # identified rotor inertia, used only as feed-forward
        self.kvm = motor.viscous_nm_s_per_rad
        self.kt = motor.torque_constant_nm_per_a
        self.kc = motor.back_emf_v_s_per_rad
        self.i_max = motor.current_limit_a
        self.p_max = motor.max_power_w
        self.w_max = motor.max_speed_rad_s
        self.u_max = motor.bus_voltage_v


def _rate_ratio(name: str, rate_hz: float, dt: float) -> int:
    """Steps of ``dt`` per loop period; refuses a period that is not an integer multiple of dt."""
    ratio = 1.0 / (rate_hz * dt)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ValueError(f"{name} = {rate_hz:g} Hz: its period must be an integer multiple of the step "
                         f"{dt:g} s (got {ratio:.4g} steps)")
    return n
