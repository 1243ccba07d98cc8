"""The EHA as a stepped model: exact ZOH linear core, physical limits applied per step.

States of the linear core (Eq. 2, 3, 7-9), SI units:

* ``i``  phase current, A;  L·di/dt = U − R·i − K_c·ω                       (Eq. 7-8)
* ``ω``  rotor speed, rad/s; J·dω/dt = K_t·i − K_vm·ω − D·p                 (Eq. 9)
* ``p``  load pressure p_1 − p_2, Pa; (V_1/B)·dp/dt = D·ω − A·v − (K_lk + K_b)·p (Eq. 1-2)

and, on the bench (``load_mass_kg`` given), the load mass on the piston (Eq. 3):
``x`` (m), ``v`` (m/s), M·dv/dt = A·p − K_vp·v − F_f(v) − F_ext.

Sign convention: + piston displacement/velocity = extension; + pressure pushes the piston out;
the force returned to a strut mount is F = A·p − K_vp·v − F_f(v) on the rod, + = extension, where
F_f is the seals' friction; and J·dω/dt has the rotor's dry friction T_f(ω) too. Both are
``step.dry_friction``, held over a step from its start velocity, none by default (the paper's).

The arithmetic of a step lives in ``step`` (shared with the vehicle runs); this module builds the
coefficients and reads the state. Between drive ticks the inputs (phase voltage U and piston velocity or external force) are held,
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

from .drive import CascadeDrive
from .params import EHAParams, FrictionLaw

# A dry friction (the seals', the rotor's) is computed from the velocity at a step's start and held
# over it, so near rest it acts as a damping of its slope (``FrictionLaw.slope_at_rest``), integrated
# explicitly: smooth (no chatter through rest) while slope·dt/m stays at most this, as the tyre's
# damping (``sim``).
FRICTION_STEP_LIMIT = 0.5
SPEED_LIMIT_FRACTION = 0.99  # |ω| at or above this share of the speed limit counts as "at the speed limit"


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


# The parameters of each dry friction, as a refusal names them: (its Coulomb friction, its breakaway
# velocity, the velocity's unit).
SEAL_FRICTION_FIELDS = ("seal_coulomb_friction_n", "seal_breakaway_velocity_m_s", "m/s")
ROTOR_FRICTION_FIELDS = ("rotor_coulomb_friction_nm", "rotor_breakaway_velocity_rad_s", "rad/s")


def check_friction_step(law: FrictionLaw, dt: float, inertia: float, what: str,
                        fields: tuple[str, str, str]) -> None:
    """Raise ValueError (one line, naming the field to change and its allowed range) when ``law`` is
    too steep at rest for a step of ``dt`` (s) on ``inertia`` (kg or kg·m², ``what`` it is):
    ``FRICTION_STEP_LIMIT``. ``fields``: ``SEAL_FRICTION_FIELDS`` or ``ROTOR_FRICTION_FIELDS``."""
    ratio = law.slope_at_rest * dt / inertia
    if ratio <= FRICTION_STEP_LIMIT:
        return
    coulomb, velocity, unit = fields
    v_min = law.breakaway_velocity * ratio / FRICTION_STEP_LIMIT
    raise ValueError(f"eha.{velocity} = {law.breakaway_velocity:g} {unit} makes the friction ({coulomb} = "
                     f"{law.coulomb:g}) too steep at rest for a {dt:g} s step on {what}: slope·dt/inertia = "
                     f"{ratio:.3g} > {FRICTION_STEP_LIMIT:g}; allowed: {velocity} >= {v_min:.3g} {unit}, a smaller "
                     "friction, or a smaller step")


def check_rotor_friction(params: EHAParams, dt: float) -> None:
    """The rotor's dry friction must fit the EHA step ``dt`` (s) on its inertia (``check_friction_step``)."""
    mot = params.motor
    check_friction_step(mot.rotor_friction, dt, mot.inertia, f"the {mot.inertia:.3g} kg·m² rotor",
                        ROTOR_FRICTION_FIELDS)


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
    seal_friction_loss: float = 0.0
    rotor_friction_loss: float = 0.0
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
                - self.seal_friction_loss - self.rotor_friction_loss - self.mechanical_work_out - self.stored_change)

    @property
    def residual_fraction(self) -> float:
        """|residual| over the larger of |electrical in| and the total throughput of losses and work."""
        scale = max(abs(self.electrical_in), self.copper_loss + self.motor_viscous_loss + self.pump_leakage_loss
                    + self.cylinder_leakage_loss + self.bypass_loss + self.relief_loss
                    + self.piston_damping_loss + self.seal_friction_loss + self.rotor_friction_loss
                    + abs(self.mechanical_work_out), 1e-300)
        return abs(self.residual) / scale

    def as_dict(self) -> dict[str, float]:
        names = ("electrical_in", "copper_loss", "motor_viscous_loss", "pump_leakage_loss", "cylinder_leakage_loss",
                 "bypass_loss", "relief_loss", "piston_damping_loss", "seal_friction_loss",
                 "rotor_friction_loss", "mechanical_work_out")
        out = {f"{n}_j": getattr(self, n) for n in names}
        out["stored_change_j"] = self.stored_change
        out["residual_j"] = self.residual
        out["residual_fraction"] = self.residual_fraction
        return out


@dataclass
class BusAccount:
    """A DC bus's energy terms since the start, J (``step.bus_step``): what the drives drew (net),
    what the source delivered (net, regeneration it kept subtracted), and the losses in the source's
    resistance, in the battery's acceptance and in the braking resistor; the lowest bus voltage, V;
    its steps, and those past the source's maximum power."""

    energy_load: float = 0.0
    energy_source: float = 0.0
    loss_source: float = 0.0
    loss_battery: float = 0.0
    energy_braking: float = 0.0
    voltage_min: float = math.inf
    steps: float = 0.0
    overload_steps: float = 0.0  # steps whose draw passed the source's maximum power V_s²/(4R)

    @property
    def overload_fraction(self) -> float:
        """Share of the steps past the source's maximum power: there the bus holds V_s/2 and books
        energy that no real source behind R could deliver (a collapse a real drive trips on)."""
        return self.overload_steps / self.steps if self.steps else 0.0

    @property
    def residual_fraction(self) -> float:
        """|source − (drives + source loss + battery loss + braking)| over the larger side's magnitude."""
        right = self.energy_load + self.loss_source + self.loss_battery + self.energy_braking
        scale = max(abs(self.energy_source), abs(self.energy_load) + self.loss_source + self.loss_battery
                    + self.energy_braking, 1e-300)
        return abs(self.energy_source - right) / scale

    @classmethod
    def of(cls, state, lane: int = 0) -> "BusAccount":
        """The account of the bus in lane ``lane`` of a ``records.EHA_STATE`` record (its ``bus_*``)."""
        return cls(**{f: float(state["bus_" + f][lane]) for f in cls.__dataclass_fields__})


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
    derated_steps: float = 0.0  # the thermal derating holds the current limit below the drive's own
    inverter_loss: float = 0.0  # J, the inverter's conduction and switching losses (drawn from the bus)


class EHA:
    """One electro-hydrostatic actuator with its drive, stepped at a fixed ``dt`` (s).

    ``mode``: ``"force"`` (command = force demand on the piston, N) or ``"position"``
    (command = piston position, m). ``load_mass_kg``: None for a strut (piston motion given from
    outside each step), or the bench's load mass (the piston and mass are states here).

    The object holds the actuator's constants and state as named records of one lane
    (``records.EHA_COEF``, ``EHA_STATE``); ``step`` runs ``step.eha_step`` on them, the arithmetic
    the vehicle runs too.
    """

    def __init__(self, params: EHAParams, dt: float, *, mode: str = "force",
                 load_mass_kg: float | None = None) -> None:
        from .. import records

        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"EHA step dt must be > 0 s, got {dt!r}")
        if load_mass_kg is not None and not load_mass_kg > 0:
            raise ValueError(f"load_mass_kg must be > 0 kg, got {load_mass_kg!r}")
        if load_mass_kg is not None:
            check_friction_step(params.hydraulic.seal_friction, dt, load_mass_kg, f"a {load_mass_kg:g} kg bench load",
                                SEAL_FRICTION_FIELDS)
        check_rotor_friction(params, dt)
        self.params = params
        self.dt = dt
        self.bench = load_mass_kg is not None
        self.load_mass = load_mass_kg
        self.drive = CascadeDrive(params, dt, mode)
        a, b = continuous_matrices(params, load_mass_kg)
        ad, bd = zoh(a, b, dt)
        hyd, mot, th, d = params.hydraulic, params.motor, params.thermal, self.drive
        self.coef = np.zeros(1, records.EHA_COEF)  # one record, kept as an array: numba reads it in place
        c = self.coef[0]
        n = ad.shape[0]
        c["ad"][:n, :n, 0], c["bd_voltage"][:n, 0], c["bd_external"][:n, 0] = ad, bd[:, 0], bd[:, 1]
        # The rotor's friction torque, held over the step, is a third input (its own ZOH, so the
        # others' coefficients are those of the core without it, to the bit; none without friction).
        if params.motor.rotor_coulomb_friction_nm > 0:
            torque_input = np.zeros((n, 1))
            torque_input[1, 0] = -1.0 / params.motor.inertia
            c["bd_torque"][:n, 0] = zoh(a, torque_input, dt)[1][:, 0]
        values = dict(
            bench=int(self.bench), load_mass=load_mass_kg or 0.0, stroke=hyd.stroke_half_m, dt=dt,
            resistance=mot.resistance_ohm, inductance=mot.inductance_h, inertia=mot.inertia,
            viscous=mot.viscous_nm_s_per_rad, torque_constant=mot.torque_constant_nm_per_a,
            back_emf=mot.back_emf_v_s_per_rad, piston_area=hyd.piston_area_m2,
            displacement=hyd.displacement_m3_per_rad, capacitance=hyd.oil_capacitance,
            pump_leakage=hyd.pump_leakage_m3_per_s_pa, cylinder_leakage=hyd.cylinder_leakage_m3_per_s_pa,
            bypass=hyd.bypass_m3_per_s_pa, leak_total=d.leak_total, piston_damping=hyd.piston_damping_n_s_per_m,
            relief_pressure=hyd.relief_pressure,
            # a BLDC's current flows through two of the bridge's devices at a time; one of them switches
            inverter=int(params.drive.inverter_threshold_v > 0 or params.drive.inverter_resistance_ohm > 0
                         or params.drive.inverter_switching_time_s > 0),
            voltage_delay=int(params.drive.current_loop_delay_periods),
            inverter_drop=2.0 * params.drive.inverter_threshold_v,
            inverter_resistance=2.0 * params.drive.inverter_resistance_ohm,
            inverter_switching=0.5 * params.drive.inverter_switching_time_s * params.drive.pwm_hz,
            **{f"{part}_{key}": value for part, law in (("seal", hyd.seal_friction), ("rotor", mot.rotor_friction))
               for key, value in (("coulomb", law.coulomb), ("stribeck", law.stribeck_gain),
                                  ("per_v_stribeck", 1.0 / law.stribeck_velocity),
                                  ("per_v_coulomb", 1.0 / law.coulomb_velocity))},
            thermal_decay=math.exp(-dt / (th.resistance_k_per_w * th.capacitance_j_per_k)),
            thermal_resistance=th.resistance_k_per_w, ambient=th.ambient_c,
            resistance_rise_per_k=params.resistance_rise_per_k,
            speed_at_limit=SPEED_LIMIT_FRACTION * mot.max_speed_rad_s,
            position_mode=int(mode == "position"), ratio_current=d.ratio_current, ratio_speed=d.ratio_speed,
            ratio_outer=d.ratio_outer, t_current=d.t_current, t_speed=d.t_speed, t_outer=d.t_outer, kp_i=d.kp_i,
            ki_i=d.ki_i, kp_w=d.kp_w, ki_w=d.ki_w, kx=d.kx, ki_x=d.ki_x, kv_ff=d.kv_ff, kp_p=d.kp_p, ki_p=d.ki_p,
            ff_inertia=d.ff_inertia, ff_load=d.ff_load,
            ff_friction=params.drive.seal_friction_feedforward, k_pf=d.k_pf, brake_w2_per_m=d.brake_w2_per_m,
            current_max=d.i_max, power_max=d.p_max, speed_max=d.w_max, voltage_max=d.u_max,
            derating=int(th.derating), derating_start=th.derating_start_c, temperature_limit=th.limit_c,
            current_floor=min(params.continuous_current_a, d.i_max), bus_source_v=mot.bus_voltage_v,
            bus_resistance=params.bus.source_resistance_ohm, regen_battery=int(params.bus.regen == "battery"),
            battery_efficiency=params.bus.battery_efficiency, chopper_v=params.bus.chopper_threshold_v,
            per_dt=1.0 / dt, per_t_outer=1.0 / d.t_outer, per_displacement=1.0 / hyd.displacement_m3_per_rad,
            per_piston_area=1.0 / hyd.piston_area_m2, per_torque_constant=1.0 / mot.torque_constant_nm_per_a)
        for key, value in values.items():
            c[key] = value
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self, position: float = 0.0) -> None:
        from .. import records

        self.record = np.zeros(1, records.EHA_STATE)
        s = self.record[0]
        if self.bench:
            s["x"][3, 0] = position
        s["i_limit"] = self.drive.i_max
        s["voltage_limit"] = self.drive.u_max
        s["temperature"] = self.params.thermal.ambient_c
        s["duty_temperature_peak"] = s["temperature"]
        s["bus_voltage"] = s["bus_voltage_min"] = self.params.motor.bus_voltage_v  # its bus at rest
        s["bus_power_peak"] = -math.inf
        s["stored_initial"] = s["stored_final"] = _functions().stored_energy(self.coef[0], s, 0, self.bench)

    @property
    def state(self) -> list[float]:
        """[i (A), ω (rad/s), p (Pa)] and on the bench [x (m), v (m/s)]."""
        return self.record[0]["x"][:5 if self.bench else 3, 0].tolist()

    def _get(self, name: str) -> float:
        return float(self.record[0][name][0])

    @property
    def time(self) -> float:
        return self._get("time")

    @property
    def voltage(self) -> float:
        """Phase voltage U of the last step, V."""
        return self._get("voltage")

    @property
    def winding_temperature_c(self) -> float:
        return self._get("temperature")

    @property
    def relief_flow(self) -> float:
        """Oil vented by the relief valve, mean over the last step, m³/s."""
        return self._get("relief_flow")

    @property
    def step_power(self) -> float:
        """Mean electrical power over the last step, W."""
        return self._get("step_power")

    @property
    def saturated_current(self) -> bool:
        """The drive's current reference is clamped (peak torque or power limit)."""
        return bool(self._get("sat_current"))

    @property
    def saturated_speed(self) -> bool:
        """The drive's speed reference is clamped."""
        return bool(self._get("sat_speed"))

    @property
    def energy(self) -> EnergyAccount:
        s = self.record[0]
        return EnergyAccount(**{f: float(s[f][0]) for f in EnergyAccount.__dataclass_fields__})

    @property
    def duty(self) -> DutyAccount:
        s = self.record[0]
        return DutyAccount(**{f: float(s["duty_" + f][0]) for f in DutyAccount.__dataclass_fields__})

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
        return self.drive.kt * self.current

    @property
    def torque_limit(self) -> float:
        """Torque the drive may command now (peak torque, or less under the power limit), N·m."""
        return self.drive.kt * self._get("i_limit")

    @property
    def at_speed_limit(self) -> bool:
        """|ω| ≥ SPEED_LIMIT_FRACTION · ω_max (the rotor's own state, not its reference)."""
        return abs(self.speed) >= float(self.coef[0]["speed_at_limit"][0])

    @property
    def pump_flow(self) -> float:
        """Geometric pump flow D·ω, m³/s."""
        return self.drive.disp * self.speed

    @property
    def chamber_pressures(self) -> tuple[float, float]:
        """Absolute chamber pressures (Pa): the make-up valves hold the low side at boost pressure."""
        p, boost = self.pressure, self.params.hydraulic.reservoir_pressure_pa
        return boost + max(p, 0.0), boost + max(-p, 0.0)

    @property
    def electrical_power(self) -> float:
        """U·i, W (negative = regeneration into the bus)."""
        return self.voltage * self.current

    # -- stepping ------------------------------------------------------------------------------
    def step(self, command: float, *, piston_velocity: float = 0.0, piston_position: float = 0.0,
             load_force: float = 0.0) -> float:
        """Advance one step of ``dt``; return the force on the piston rod (N, + = extension).

        Strut: give ``piston_velocity``/``piston_position`` (m/s, m) measured at the step start.
        Bench: give the external ``load_force`` (N, opposing extension when positive).
        """
        functions, c, s = _functions(), self.coef[0], self.record[0]
        functions.frictions(c, s, 0, piston_velocity)
        return float(functions.eha_step(c, s, 0, command, piston_velocity, piston_position, load_force))

    def drive_voltage(self, command: float, current: float, speed: float, pressure: float, position: float,
                      velocity: float) -> float:
        """Run only the drive on measured values (a continuous plant outside, as in ``reference``);
        returns the phase voltage U (V)."""
        s, c, functions = self.record[0], self.coef[0], _functions()
        friction = functions.dry_friction(c["seal_coulomb"][0], c["seal_stribeck"][0], c["seal_per_v_stribeck"][0],
                                          c["seal_per_v_coulomb"][0], velocity)  # what the drive feeds forward of it
        functions.drive_update(c, s, 0, command, current, speed, pressure, position, velocity, friction)
        return float(s["voltage"][0])


def _functions():
    """The interpreted copy of ``step`` (one actuator stepped from Python pays no compilation)."""
    from .. import engine

    return engine.interpreted()
