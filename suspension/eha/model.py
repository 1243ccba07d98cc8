"""The EHA as a stepped model: exact ZOH linear core, physical limits applied per step.

States of the linear core (Eq. 2, 3, 7-9), SI units:

* ``i``  phase current, A;  L·di/dt = U − R·i − K_c·ω                       (Eq. 7-8)
* ``ω``  rotor speed, rad/s; J·dω/dt = K_t·i − K_vm·ω − D·p                 (Eq. 9)
* ``p``  load pressure p_1 − p_2, Pa; (V_1/B)·dp/dt = D·ω − A·v − (K_lk + K_b)·p (Eq. 1-2)

and, on the bench (``load_mass_kg`` given), the load mass on the piston (Eq. 3):
``x`` (m), ``v`` (m/s), M·dv/dt = A·p − K_vp·v − F_ext.

Sign convention: + piston displacement/velocity = extension; + pressure pushes the piston out;
the force returned to a strut mount is F = A·p − K_vp·v on the rod, + = extension.

Between drive ticks the inputs (phase voltage U and piston velocity or external force) are held,
so the linear core is advanced exactly by its zero-order-hold discretisation. Nonlinear limits act
on top: the drive clamps voltage, current (torque), power and speed references; the cross-port
relief valve caps |p| and dissipates the excess; the make-up check valves hold the low-pressure
chamber at the boost pressure (so no chamber falls below vapour pressure); the bypass orifice is
a laminar path between the chambers (linear, part of the core).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .drive import ArrayOps, CascadeDrive, ScalarOps
from .params import EHAParams

SPEED_LIMIT_FRACTION = 0.99  # |ω| at or above this share of the speed limit counts as "at the speed limit"
END_STOP_STIFFNESS_N_PER_M = 5.0e7  # bench rig end stops: steel-on-steel with an elastomer pad
END_STOP_DAMPING_N_S_PER_M = 2.0e5


def continuous_matrices(params: EHAParams, load_mass_kg: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(A_c, B_c) of the linear core; inputs are [U, v_piston] (strut) or [U, F_ext] (bench)."""
    hyd, mot = params.hydraulic, params.motor
    L, R, kc, kt = mot.inductance_h, mot.resistance_ohm, mot.back_emf_v_s_per_rad, mot.torque_constant_nm_per_a
    J, kvm = mot.inertia, mot.viscous_nm_s_per_rad
    D, A, C = hyd.displacement_m3_per_rad, hyd.piston_area_m2, hyd.oil_capacitance
    k_flow = hyd.total_leakage + hyd.bypass_m3_per_s_pa
    n = 3 if load_mass_kg is None else 5
    a = np.zeros((n, n))
    b = np.zeros((n, 2))
    a[0, 0], a[0, 1], b[0, 0] = -R / L, -kc / L, 1.0 / L
    a[1, 0], a[1, 1], a[1, 2] = kt / J, -kvm / J, -D / J
    a[2, 1], a[2, 2] = D / C, -k_flow / C
    if load_mass_kg is None:
        b[2, 1] = -A / C
    else:
        M, kvp = load_mass_kg, hyd.piston_damping_n_s_per_m
        a[2, 4] = -A / C
        a[3, 4] = 1.0
        a[4, 2], a[4, 4] = A / M, -kvp / M
        b[4, 1] = -1.0 / M
    return a, b


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation (Ad, Bd) over dt seconds."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    phi = expm(block * dt)
    return phi[:n, :n], phi[:n, n:]


@dataclass
class EnergyAccount:
    """Energy terms since the start, J. ``residual`` closes the balance; see ``residual_fraction``."""

    electrical_in: float = 0.0
    copper_loss: float = 0.0
    motor_viscous_loss: float = 0.0
    pump_leakage_loss: float = 0.0
    cylinder_leakage_loss: float = 0.0
    bypass_loss: float = 0.0
    relief_loss: float = 0.0
    piston_damping_loss: float = 0.0
    mechanical_work_out: float = 0.0
    stored_initial: float = 0.0
    stored_final: float = 0.0

    @property
    def stored_change(self) -> float:
        return self.stored_final - self.stored_initial

    @property
    def residual(self) -> float:
        return (self.electrical_in - self.copper_loss - self.motor_viscous_loss - self.pump_leakage_loss
                - self.cylinder_leakage_loss - self.bypass_loss - self.relief_loss - self.piston_damping_loss
                - self.mechanical_work_out - self.stored_change)

    @property
    def residual_fraction(self) -> float:
        """|residual| over the larger of |electrical in| and the total throughput of losses and work."""
        scale = max(abs(self.electrical_in), self.copper_loss + self.motor_viscous_loss + self.pump_leakage_loss
                    + self.cylinder_leakage_loss + self.bypass_loss + self.relief_loss
                    + self.piston_damping_loss + abs(self.mechanical_work_out), 1e-300)
        return abs(self.residual) / scale

    def as_dict(self) -> dict[str, float]:
        names = ("electrical_in", "copper_loss", "motor_viscous_loss", "pump_leakage_loss", "cylinder_leakage_loss",
                 "bypass_loss", "relief_loss", "piston_damping_loss", "mechanical_work_out")
        out = {f"{n}_j": getattr(self, n) for n in names}
        out["stored_change_j"] = self.stored_change
        out["residual_j"] = self.residual
        out["residual_fraction"] = self.residual_fraction
        return out


@dataclass
class DutyAccount:
    """What one actuator did, counted at every EHA step (not at the log's samples): sums and peaks
    for its RMS figures, peaks and the time it spent at each limit. Counts are floats (stackable)."""

    steps: float = 0.0
    current_sq: float = 0.0  # Σ i² at the end of each step, A²
    current_peak: float = 0.0  # max |i|, A
    pressure_peak: float = 0.0  # max |p|, Pa
    power_peak: float = 0.0  # max of the step's mean electrical power, W
    regenerated: float = 0.0  # Σ of the steps' electrical energy where it is negative (into the bus), J
    current_limit_steps: float = 0.0  # the drive's current reference is clamped (peak torque or power limit)
    speed_limit_steps: float = 0.0  # |ω| ≥ SPEED_LIMIT_FRACTION · ω_max at the end of the step
    speed_reference_clamped_steps: float = 0.0  # the drive's speed reference is clamped
    relief_steps: float = 0.0  # the relief valve vents oil
    temperature_peak: float = -math.inf  # °C


def _stack_accounts(cls, accounts: list):
    """One account whose every field is an array (N,) of ``accounts``' values."""
    return cls(**{f: np.array([getattr(a, f) for a in accounts]) for f in cls.__dataclass_fields__})


def _pick_account(cls, stacked, k: int):
    """Vehicle k's account of a stacked one."""
    return cls(**{f: float(getattr(stacked, f)[k]) for f in cls.__dataclass_fields__})


class EHA:
    """One electro-hydrostatic actuator with its drive, stepped at a fixed ``dt`` (s).

    ``mode``: ``"force"`` (command = force demand on the piston, N) or ``"position"``
    (command = piston position, m). ``load_mass_kg``: None for a strut (piston motion given from
    outside each step), or the bench's load mass (the piston and mass are states here).
    """

    def __init__(self, params: EHAParams, dt: float, *, mode: str = "force",
                 load_mass_kg: float | None = None) -> None:
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"EHA step dt must be > 0 s, got {dt!r}")
        if load_mass_kg is not None and not load_mass_kg > 0:
            raise ValueError(f"load_mass_kg must be > 0 kg, got {load_mass_kg!r}")
        self.params = params
        self.dt = dt
        self.bench = load_mass_kg is not None
        self.load_mass = load_mass_kg
        self.drive = CascadeDrive(params, dt, mode)
        a, b = continuous_matrices(params, load_mass_kg)
        self._ad, self._bd = zoh(a, b, dt)
        hyd, mot, th = params.hydraulic, params.motor, params.thermal
        self._R, self._L, self._J = mot.resistance_ohm, mot.inductance_h, mot.inertia
        self._kvm, self._kt = mot.viscous_nm_s_per_rad, mot.torque_constant_nm_per_a
        self._A, self._D, self._C = hyd.piston_area_m2, hyd.displacement_m3_per_rad, hyd.oil_capacitance
        self._k_pump, self._k_cyl, self._k_byp = (hyd.pump_leakage_m3_per_s_pa, hyd.cylinder_leakage_m3_per_s_pa,
                                                  hyd.bypass_m3_per_s_pa)
        self._kvp = hyd.piston_damping_n_s_per_m
        self._p_relief = hyd.relief_pressure
        self._p_boost = hyd.reservoir_pressure_pa
        self._stroke = hyd.stroke_half_m
        self._th_decay = math.exp(-dt / (th.resistance_k_per_w * th.capacitance_j_per_k))
        self._th_rth, self._th_amb = th.resistance_k_per_w, th.ambient_c
        self._w_at_limit = SPEED_LIMIT_FRACTION * mot.max_speed_rad_s
        self._ops = ScalarOps
        self.reset()

    @classmethod
    def stacked(cls, ehas: list["EHA"]) -> "EHA":
        """N strut EHAs (fresh, same step and drive rates) advanced in lockstep by one object whose
        coefficients and states are arrays (N,); ``energy_of(k)`` gives vehicle k's account."""
        if any(e.bench for e in ehas) or len({e.dt for e in ehas}) != 1:
            raise ValueError("stacking needs strut EHAs with one common step")
        first = ehas[0]
        out = cls.__new__(cls)
        for key, value in first.__dict__.items():
            if isinstance(value, float):
                value = np.array([e.__dict__[key] for e in ehas])
            out.__dict__[key] = value
        out.dt, out.time, out.params = first.dt, first.time, first.params
        out._ad_rows = [[np.array([e._ad_rows[r][c] for e in ehas]) for c in range(3)] for r in range(3)]
        out._bd_u = [np.array([e._bd_u[r] for e in ehas]) for r in range(3)]
        out._bd_exo = [np.array([e._bd_exo[r] for e in ehas]) for r in range(3)]
        out.state = [np.array([e.state[r] for e in ehas]) for r in range(3)]
        out.drive = CascadeDrive.stacked([e.drive for e in ehas])
        out.energy = _stack_accounts(EnergyAccount, [e.energy for e in ehas])
        out.duty = _stack_accounts(DutyAccount, [e.duty for e in ehas])
        out.step_power = np.zeros(len(ehas))
        out._ops = ArrayOps
        out.size = len(ehas)
        return out

    def energy_of(self, k: int) -> EnergyAccount:
        """Vehicle k's energy account of a stacked EHA."""
        return _pick_account(EnergyAccount, self.energy, k)

    def duty_of(self, k: int) -> DutyAccount:
        """Vehicle k's duty account of a stacked EHA."""
        return _pick_account(DutyAccount, self.duty, k)

    # -- state ---------------------------------------------------------------------------------
    def reset(self, position: float = 0.0) -> None:
        n = 5 if self.bench else 3
        # Plain floats: per-step numpy calls would cost more than the arithmetic they do.
        self.state: list[float] = [0.0] * n
        if self.bench:
            self.state[3] = position
        self._ad_rows = [list(map(float, row)) for row in self._ad]
        self._bd_u = [float(v) for v in self._bd[:, 0]]
        self._bd_exo = [float(v) for v in self._bd[:, 1]]
        self.drive.reset()
        self.time = 0.0
        self.winding_temperature_c = self.params.thermal.ambient_c
        self.relief_flow = 0.0  # m³/s, mean over the last step
        self.energy = EnergyAccount()
        self.energy.stored_initial = self.energy.stored_final = self._stored(self.state)
        self.duty = DutyAccount(temperature_peak=self.winding_temperature_c)
        self.step_power = 0.0  # W, mean electrical power over the last step
        self.voltage = 0.0

    @property
    def current(self) -> float:
        return self.state[0]

    @property
    def speed(self) -> float:
        return self.state[1]

    @property
    def pressure(self) -> float:
        return self.state[2]

    @property
    def motor_torque(self) -> float:
        """Electromagnetic torque K_t·i, N·m."""
        return self._kt * self.state[0]

    @property
    def torque_limit(self) -> float:
        """Torque the drive may command now (peak torque, or less under the power limit), N·m."""
        return self._kt * self.drive.i_limit

    @property
    def at_speed_limit(self) -> bool:
        """|ω| ≥ SPEED_LIMIT_FRACTION · ω_max (the rotor's own state, not its reference)."""
        return abs(self.state[1]) >= self._w_at_limit

    @property
    def pump_flow(self) -> float:
        """Geometric pump flow D·ω, m³/s."""
        return self._D * self.state[1]

    @property
    def chamber_pressures(self) -> tuple[float, float]:
        """Absolute chamber pressures (Pa): the make-up valves hold the low side at boost pressure."""
        p = self.state[2]
        return self._p_boost + max(p, 0.0), self._p_boost + max(-p, 0.0)

    @property
    def electrical_power(self) -> float:
        """U·i, W (negative = regeneration into the bus)."""
        return self.voltage * self.state[0]

    def _stored(self, s: list[float]) -> float:
        e = 0.5 * self._L * s[0] ** 2 + 0.5 * self._J * s[1] ** 2 + 0.5 * self._C * s[2] ** 2
        if self.bench:
            e += 0.5 * self.load_mass * s[4] ** 2
        return e

    # -- stepping ------------------------------------------------------------------------------
    def step(self, command: float, *, piston_velocity: float = 0.0, piston_position: float = 0.0,
             load_force: float = 0.0) -> float:
        """Advance one step of ``dt``; return the force on the piston rod (N, + = extension).

        Strut: give ``piston_velocity``/``piston_position`` (m/s, m) measured at the step start.
        Bench: give the external ``load_force`` (N, opposing extension when positive).
        """
        s = self.state
        i0, w0, p0 = s[0], s[1], s[2]
        if self.bench:
            x, v = s[3], s[4]
            over = abs(x) - self._stroke
            f_ext = load_force
            if over > 0:
                f_ext += math.copysign(END_STOP_STIFFNESS_N_PER_M * over, x) + END_STOP_DAMPING_N_S_PER_M * v
            exo = f_ext
        else:
            x, v, f_ext = piston_position, piston_velocity, 0.0
            exo = v
        u = self.drive.update(command, i0, w0, p0, x, v)
        self.voltage = u
        bu, be = self._bd_u, self._bd_exo
        if self.bench:
            new = [sum(a * b for a, b in zip(row, s)) + bu[r] * u + be[r] * exo
                   for r, row in enumerate(self._ad_rows)]
        else:  # the strut's three states, unrolled: this runs every physics step
            (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self._ad_rows
            new = [a00 * i0 + a01 * w0 + a02 * p0 + bu[0] * u + be[0] * exo,
                   a10 * i0 + a11 * w0 + a12 * p0 + bu[1] * u + be[1] * exo,
                   a20 * i0 + a21 * w0 + a22 * p0 + bu[2] * u + be[2] * exo]
        # Cross-port relief: the oil above the setting is vented, its compression energy lost.
        p1 = new[2]
        p_cap = self._ops.clamp(p1, self._p_relief)
        relief_loss = 0.5 * self._C * (p1 * p1 - p_cap * p_cap)
        self.relief_flow = self._C * (abs(p1) - abs(p_cap)) / self.dt
        new[2] = p1 = p_cap
        i1, w1 = new[0], new[1]
        v1 = new[4] if self.bench else v
        # Trapezoidal integrals of each power over the step (inputs held, states at both ends).
        h = 0.5 * self.dt
        pp = p0 * p0 + p1 * p1
        e = self.energy
        step_energy = h * u * (i0 + i1)
        e.electrical_in += step_energy
        copper = h * self._R * (i0 * i0 + i1 * i1)
        e.copper_loss += copper
        e.motor_viscous_loss += h * self._kvm * (w0 * w0 + w1 * w1)
        e.pump_leakage_loss += h * self._k_pump * pp
        e.cylinder_leakage_loss += h * self._k_cyl * pp
        e.bypass_loss += h * self._k_byp * pp
        e.piston_damping_loss += h * self._kvp * (v * v + v1 * v1)
        if self.bench:
            e.mechanical_work_out += h * f_ext * (v + v1)
        else:
            e.mechanical_work_out += h * ((self._A * p0 - self._kvp * v) * v + (self._A * p1 - self._kvp * v) * v)
        e.relief_loss += relief_loss
        self.state = new
        e.stored_final = self._stored(new)
        steady = self._th_amb + (copper / self.dt) * self._th_rth
        self.winding_temperature_c = steady + (self.winding_temperature_c - steady) * self._th_decay
        self.step_power = step_energy / self.dt
        ops, d, drive = self._ops, self.duty, self.drive
        d.steps += 1.0
        d.current_sq += i1 * i1
        d.current_peak = ops.maximum(d.current_peak, abs(i1))
        d.pressure_peak = ops.maximum(d.pressure_peak, abs(p1))
        d.power_peak = ops.maximum(d.power_peak, self.step_power)
        d.regenerated -= ops.minimum(step_energy, 0.0)
        d.current_limit_steps += drive.saturated_current
        d.speed_limit_steps += self.at_speed_limit
        d.speed_reference_clamped_steps += drive.saturated_speed
        d.relief_steps += self.relief_flow > 0.0
        d.temperature_peak = ops.maximum(d.temperature_peak, self.winding_temperature_c)
        self.time += self.dt
        return self._A * p1 - self._kvp * v1
