"""The EHA drive: discrete cascade of PI loops (current ⊂ speed ⊂ outer) with anti-windup.

Every loop is a PI with clamping anti-windup: its integrator stops whenever its output is at a
limit and the error would drive it further. The outer loop runs in one of two modes:

* ``position``: the paper's bench (Fig. 6) — piston position command, m;
* ``force``: what the vehicle needs — force demand on the piston, N (+ = extension), tracked as
  a load-pressure reference with flow feed-forward (pump supplies piston, leakage and bypass flow).
"""

from __future__ import annotations

import math

import numpy as np

from .params import EHAParams


class ScalarOps:
    """Arithmetic of one drive on Python floats (the fast path for a single actuator)."""

    @staticmethod
    def clamp(value, limit):
        return limit if value > limit else (-limit if value < -limit else value)

    minimum = staticmethod(min)
    maximum = staticmethod(max)
    sqrt = staticmethod(math.sqrt)

    @staticmethod
    def free(saturated, error, unsat):
        """Clamping anti-windup: integrate unless the output is at its limit and the error pushes on."""
        return not (saturated and error * unsat > 0)

    @staticmethod
    def zeros(n):
        return 0.0


class ArrayOps:
    """The same arithmetic on numpy arrays: N drives advanced in lockstep."""

    @staticmethod
    def clamp(value, limit):
        return np.clip(value, -limit, limit)

    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)
    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def free(saturated, error, unsat):
        return ~(saturated & (error * unsat > 0))

    @staticmethod
    def zeros(n):
        return np.zeros(n)


class CascadeDrive:
    """Computes the phase voltage U (V) from measurements, one call per EHA step.

    ``dt`` (s) is the EHA step; each loop period must be an integer multiple of it.
    """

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
        self.ops = ScalarOps
        self.size = 1
        self.reset()

    @classmethod
    def stacked(cls, drives: list["CascadeDrive"]) -> "CascadeDrive":
        """One drive object that advances ``drives`` in lockstep, every gain and limit an array (N,)."""
        first = drives[0]
        for d in drives[1:]:
            if (d.mode, d.ratio_current, d.ratio_speed, d.ratio_outer) != (
                    first.mode, first.ratio_current, first.ratio_speed, first.ratio_outer):
                raise ValueError("stacked drives need the same mode and loop rates")
        out = cls.__new__(cls)
        for key, value in first.__dict__.items():
            if isinstance(value, float):
                value = np.array([d.__dict__[key] for d in drives])
            out.__dict__[key] = value
        out.ops = ArrayOps
        out.size = len(drives)
        out.reset()
        return out

    def reset(self) -> None:
        z = self.ops.zeros
        self.tick = 0
        self.int_i, self.int_w, self.int_outer = z(self.size), z(self.size), z(self.size)
        self.w_ref, self.w_ref_prev, self.w_ref_rate = z(self.size), z(self.size), z(self.size)
        self.i_ref = z(self.size)
        self.i_limit = self.i_max
        self.voltage = z(self.size)
        self.pressure_ref = z(self.size)
        self.command_prev = z(self.size)
        self.saturated_current = self.saturated_voltage = self.saturated_speed = False

    def update(self, command: float, current: float, speed: float, pressure: float,
               position: float, velocity: float) -> float:
        """Advance the loops due at this tick and return the phase voltage U (V)."""
        tick = self.tick
        if tick % self.ratio_outer == 0:
            self._outer(command, pressure, position, velocity)
        if tick % self.ratio_speed == 0:
            self._speed(speed, pressure)
        if tick % self.ratio_current == 0:
            self._current(current, speed)
        self.tick = tick + 1
        return self.voltage

    def _outer(self, command: float, pressure: float, position: float, velocity: float) -> None:
        if self.mode == "position":
            error = command - position
            command_rate = (command - self.command_prev) / self.t_outer if self.tick else 0.0
            self.command_prev = command
            flow = (self.area * (self.kx * error + self.int_outer + self.kv_ff * command_rate)
                    + (self.leak_total - self.k_pf) * pressure)
            gain_i = self.ki_x
        else:
            p_ref = self.ops.clamp((command + self.vp * velocity) / self.area, self.p_relief)
            self.pressure_ref = p_ref
            error = p_ref - pressure
            flow = self.area * velocity + self.leak_total * p_ref + self.kp_p * error + self.int_outer
            gain_i = self.ki_p
        ops = self.ops
        w_unsat = flow / self.disp
        w_limit = self.w_max
        if self.mode == "position":
            w_limit = ops.minimum(w_limit, ops.sqrt(self.brake_w2_per_m * abs(error))
                                  + self.kx * 1e-3 * self.area / self.disp)
        w_ref = ops.clamp(w_unsat, w_limit)
        self.saturated_speed = w_ref != w_unsat
        self.int_outer += gain_i * error * self.t_outer * ops.free(self.saturated_speed, error, w_unsat)
        self.w_ref_prev, self.w_ref = self.w_ref, w_ref
        self.w_ref_rate = (self.w_ref - self.w_ref_prev) / self.t_outer

    def _speed(self, speed: float, pressure: float) -> None:
        error = self.w_ref - speed
        torque_ff = (self.ff_inertia * self.inertia * self.w_ref_rate + self.ff_load * self.disp * pressure
                     + self.kvm * speed)
        i_unsat = self.kp_w * error + self.int_w + torque_ff / self.kt
        ops = self.ops
        # the drive's power limit caps the torque at speed
        limit = ops.minimum(self.i_max, self.p_max / (self.kt * ops.maximum(abs(speed), 1e-9)))
        self.i_limit = limit
        i_ref = ops.clamp(i_unsat, limit)
        self.saturated_current = i_ref != i_unsat
        self.int_w += self.ki_w * error * self.t_speed * ops.free(self.saturated_current, error, i_unsat)
        self.i_ref = i_ref

    def _current(self, current: float, speed: float) -> None:
        error = self.i_ref - current
        u_unsat = self.kp_i * error + self.int_i + self.kc * speed
        u = self.ops.clamp(u_unsat, self.u_max)
        self.saturated_voltage = u != u_unsat
        self.int_i += self.ki_i * error * self.t_current * self.ops.free(self.saturated_voltage, error, u_unsat)
        self.voltage = u


def _rate_ratio(name: str, rate_hz: float, dt: float) -> int:
    """Steps of ``dt`` per loop period; refuses a period that is not an integer multiple of dt."""
    ratio = 1.0 / (rate_hz * dt)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ValueError(f"{name} = {rate_hz:g} Hz: its period must be an integer multiple of the step "
                         f"{dt:g} s (got {ratio:.4g} steps)")
    return n
