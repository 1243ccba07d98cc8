"""EHA parameters: the paper's Tables 1-2 and Section 3.2, plus what a real drive adds.

All values are SI. Leakage coefficients are in m³/(s·Pa) (laminar, q = K·Δp).
Presets: ``baseline`` (the paper's EHA), ``improved`` (Section 4: inertia −54 %,
peak torque 20 N·m) and the paper's intermediate sweep points.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, fields, replace

RPM = 2.0 * math.pi / 60.0  # rad/s per r/min


class ParameterError(ValueError):
    """A parameter is missing, of the wrong sign, or out of its physical range."""


def _require_positive(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ParameterError(f"{type(obj).__name__}.{name} must be a finite number > 0, got {value!r}")


def _require_non_negative(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ParameterError(f"{type(obj).__name__}.{name} must be a finite number >= 0, got {value!r}")


def _require_breakaway_ratio(obj: object, name: str) -> None:
    value = getattr(obj, name)
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 1.0):
        raise ParameterError(f"{type(obj).__name__}.{name} (breakaway over Coulomb friction) must be a finite "
                             f"number >= 1, got {value!r}")


@dataclass(frozen=True)
class FrictionLaw:
    """A dry friction in the form of Simscape's Translational and Rotational Friction blocks, without
    their viscous part: F = √(2e)·(F_brk − F_C)·exp(−(v/v_St)²)·v/v_St + F_C·tanh(v/v_Coul),
    v_St = √2·v_brk, v_Coul = v_brk/10 (``step.dry_friction`` evaluates it). ``coulomb``: F_C (N or
    N·m); ``breakaway_ratio``: F_brk/F_C; ``breakaway_velocity``: v_brk (m/s or rad/s), where the
    Stribeck peak and so the breakaway force lie."""

    coulomb: float
    breakaway_ratio: float
    breakaway_velocity: float

    @property
    def coulomb_velocity(self) -> float:
        """v_Coul = v_brk/10: the tanh reaches 76 % of the Coulomb friction here."""
        return self.breakaway_velocity / 10.0

    @property
    def stribeck_velocity(self) -> float:
        """v_St = √2·v_brk: the Stribeck term peaks at v_brk, where the friction is the breakaway force."""
        return math.sqrt(2.0) * self.breakaway_velocity

    @property
    def stribeck_gain(self) -> float:
        """√(2e)·(F_brk − F_C): the Stribeck term's factor."""
        return math.sqrt(2.0 * math.e) * (self.breakaway_ratio - 1.0) * self.coulomb

    @property
    def slope_at_rest(self) -> float:
        """The steepest slope, dF/dv at rest: √(2e)(F_brk − F_C)/v_St + F_C/v_Coul. A friction computed
        at a step's start acts as this much damping, integrated explicitly."""
        return self.stribeck_gain / self.stribeck_velocity + self.coulomb / self.coulomb_velocity


@dataclass(frozen=True)
class HydraulicParams:
    """Pump, cylinder and valve block (Table 1; valve block after Fig. 1)."""

    stroke_half_m: float = 0.050  # end stops at ±stroke_half_m
    max_force_n: float = 1.0e5
    displacement_m3_per_rad: float = 1.5e-6  # "1.5 mL/r" read as per radian (paper-reading.md)
    piston_area_m2: float = 7.1e-3
    pump_leakage_m3_per_s_pa: float = 1.58e-12  # paper's total K_lk; exponent lost in print, see README
    cylinder_leakage_m3_per_s_pa: float = 0.0
    cylinder_volume_m3: float = 4.5e-4  # V_1 of Eq. 2
    bulk_modulus_pa: float = 6.5e8
    piston_damping_n_s_per_m: float = 150.0  # K_vp
    # Seal friction between piston and cylinder, after Simscape's Translational Friction (Coulomb
    # plus a Stribeck peak at breakaway, smoothed through rest): 0 N = the paper's viscous-only
    # cylinder (K_vp). Breakaway force = ratio × Coulomb force; 0.1 m/s is Simscape's default velocity.
    seal_coulomb_friction_n: float = 0.0
    seal_breakaway_ratio: float = 1.0  # >= 1; 1 = no Stribeck peak
    seal_breakaway_velocity_m_s: float = 0.1
    bypass_m3_per_s_pa: float = 0.0  # laminar orifice between chambers; 0 = the paper's bench
    relief_pressure_pa: float | None = None  # None: max_force_n / piston_area_m2
    reservoir_pressure_pa: float = 1.0e6  # boost (make-up) pressure of the closed circuit
    vapour_pressure_pa: float = 2.0e3

    def __post_init__(self) -> None:
        _require_positive(self, "stroke_half_m", "max_force_n", "displacement_m3_per_rad", "piston_area_m2",
                          "cylinder_volume_m3", "bulk_modulus_pa", "reservoir_pressure_pa",
                          "seal_breakaway_velocity_m_s")
        _require_non_negative(self, "pump_leakage_m3_per_s_pa", "cylinder_leakage_m3_per_s_pa",
                              "piston_damping_n_s_per_m", "bypass_m3_per_s_pa", "vapour_pressure_pa",
                              "seal_coulomb_friction_n")
        _require_breakaway_ratio(self, "seal_breakaway_ratio")
        if self.relief_pressure_pa is not None:
            _require_positive(self, "relief_pressure_pa")
        if self.reservoir_pressure_pa <= self.vapour_pressure_pa:
            raise ParameterError(
                f"HydraulicParams.reservoir_pressure_pa ({self.reservoir_pressure_pa}) must exceed "
                f"vapour_pressure_pa ({self.vapour_pressure_pa}) so the make-up valves prevent cavitation")

    @property
    def relief_pressure(self) -> float:
        """Cross-port relief setting in Pa (default: the rated force over the piston area)."""
        return self.relief_pressure_pa if self.relief_pressure_pa is not None else self.max_force_n / self.piston_area_m2

    @property
    def seal_friction(self) -> FrictionLaw:
        """The seals' friction on the piston (N, over its velocity in m/s)."""
        return FrictionLaw(self.seal_coulomb_friction_n, self.seal_breakaway_ratio, self.seal_breakaway_velocity_m_s)

    @property
    def total_leakage(self) -> float:
        """K_lk = K_i + K_il of Eq. 4, in m³/(s·Pa)."""
        return self.pump_leakage_m3_per_s_pa + self.cylinder_leakage_m3_per_s_pa

    @property
    def oil_capacitance(self) -> float:
        """V_1/B of Eq. 2, in m³/Pa."""
        return self.cylinder_volume_m3 / self.bulk_modulus_pa

    @property
    def oil_stiffness_n_per_m(self) -> float:
        """Hydraulic spring seen by the piston, B·A²/V_1, in N/m."""
        return self.piston_area_m2 ** 2 / self.oil_capacitance


@dataclass(frozen=True)
class MotorParams:
    """BLDC motor and the pump rotor (Table 2, Section 3.2)."""

    resistance_ohm: float = 1.5  # the winding's at ThermalParams.ambient_c (it rises as the winding warms)
    inductance_h: float = 2.3e-3
    back_emf_v_s_per_rad: float = 0.2
    torque_constant_nm_per_a: float = 0.2
    # Table 2's J = 1.2e-3 is motor + pump: Eq. 11 then gives 19.3 Hz; 22.6 Hz without the pump
    # needs a motor-only inertia of 8.76e-4 (paper-reading.md).
    motor_inertia_kg_m2: float = 8.76e-4
    pump_inertia_kg_m2: float = 3.24e-4
    inertia_scale: float = 1.0  # multiplies both rotor inertias (Section 4.1: 0.7, 0.46)
    viscous_nm_s_per_rad: float = 4.2e-4
    # Dry friction of the motor's and the pump's rotor (bearings, shaft seal, the pump's sliding
    # parts), in the form of Simscape's Rotational Friction: 0 N·m = the paper's viscous-only rotor
    # (K_vm). The breakaway speed is 1 rad/s (Simscape's default is 0.1): the friction is held over
    # an EHA step, and 0.1 rad/s would make 0.02 N·m too steep for the light rotor's 0.2 ms step.
    rotor_coulomb_friction_nm: float = 0.0
    rotor_breakaway_ratio: float = 1.0  # >= 1; 1 = no Stribeck peak
    rotor_breakaway_velocity_rad_s: float = 1.0
    peak_torque_nm: float = 10.0
    max_speed_rad_s: float = 10_000 * RPM
    max_power_w: float = 10_000.0
    bus_voltage_v: float = 300.0  # phase-voltage limit of the inverter

    def __post_init__(self) -> None:
        _require_positive(self, "resistance_ohm", "inductance_h", "back_emf_v_s_per_rad",
                          "torque_constant_nm_per_a", "motor_inertia_kg_m2", "inertia_scale",
                          "peak_torque_nm", "max_speed_rad_s", "max_power_w", "bus_voltage_v",
                          "rotor_breakaway_velocity_rad_s")
        _require_non_negative(self, "pump_inertia_kg_m2", "viscous_nm_s_per_rad", "rotor_coulomb_friction_nm")
        _require_breakaway_ratio(self, "rotor_breakaway_ratio")

    @property
    def rotor_friction(self) -> FrictionLaw:
        """The rotor's dry friction (N·m, over its speed in rad/s)."""
        return FrictionLaw(self.rotor_coulomb_friction_nm, self.rotor_breakaway_ratio,
                           self.rotor_breakaway_velocity_rad_s)

    @property
    def inertia(self) -> float:
        """Motor-pump rotor inertia J of Eq. 9, kg·m²."""
        return (self.motor_inertia_kg_m2 + self.pump_inertia_kg_m2) * self.inertia_scale

    @property
    def motor_only_inertia(self) -> float:
        return self.motor_inertia_kg_m2 * self.inertia_scale

    @property
    def current_limit_a(self) -> float:
        """Phase-current limit that realises the peak torque, A."""
        return self.peak_torque_nm / self.torque_constant_nm_per_a


AMBIENT_C = 40.0  # the winding's and the oil's surroundings, where the motor's resistance is given
# IEC 60034-1's k for copper (°C): a copper winding's resistance is proportional to k + T, so it rises
# by 1/(k + T_amb) of its value at T_amb per kelvin above it.
COPPER_K_C = 235.0


@dataclass(frozen=True)
class ThermalParams:
    """Lumped winding thermal model: C·dT/dt = R(T)·i² − (T − T_amb)/R_th (assumed values, see
    docs/reference.md), R(T) = R·(1 + α·(T − T_amb)) with R the motor's resistance at T_amb and α
    ``copper_coefficient_per_k`` (copper's; 0: a resistance that does not rise), and the drive's
    thermal derating: as the winding warms from ``derating_start_c`` to ``limit_c``
    the current limit falls linearly from the peak-torque current to the continuous current (the one
    that holds the winding at ``limit_c`` in steady state, ``EHAParams.continuous_current_a``);
    above ``limit_c`` the drive trips to that floor. ``derating`` False: no derating, and the drive's
    force loop as before it (no saturation-aware demand, see ``step.drive_update``)."""

    capacitance_j_per_k: float = 800.0
    resistance_k_per_w: float = 0.08
    ambient_c: float = AMBIENT_C
    copper_coefficient_per_k: float = 1.0 / (COPPER_K_C + AMBIENT_C)  # 3.64e-3 /K at 40 °C
    limit_c: float = 155.0  # insulation class F
    derating_start_c: float = 140.0
    derating: bool = True

    def __post_init__(self) -> None:
        _require_positive(self, "capacitance_j_per_k", "resistance_k_per_w", "limit_c")
        _require_non_negative(self, "copper_coefficient_per_k")
        if not self.ambient_c < self.derating_start_c < self.limit_c:
            raise ParameterError(f"EHA thermal band: need ambient_c < derating_start_c < limit_c, got "
                                 f"{self.ambient_c:g}, {self.derating_start_c:g}, {self.limit_c:g} °C")


REGEN = ("battery", "resistor")


@dataclass(frozen=True)
class BusParams:
    """The DC bus the car's drives share: a source of ``MotorParams.bus_voltage_v`` behind
    ``source_resistance_ohm``, so it sags by R·I under load. Net regenerated power goes back into the
    source (``regen`` battery), which keeps ``battery_efficiency`` of it, or is burnt by a braking
    chopper that holds the bus at ``chopper_threshold_v`` (``regen`` resistor: a diode front end
    that takes no current back). The default is the ideal bus: no resistance, every joule accepted."""

    source_resistance_ohm: float = 0.0
    regen: str = "battery"
    battery_efficiency: float = 1.0
    chopper_threshold_v: float = 360.0

    def __post_init__(self) -> None:
        _require_non_negative(self, "source_resistance_ohm")
        _require_positive(self, "chopper_threshold_v")
        if self.regen not in REGEN:
            raise ParameterError(f"bus.regen must be one of {', '.join(REGEN)}, got {self.regen!r}")
        if not 0.0 < self.battery_efficiency <= 1.0:
            raise ParameterError(f"bus.battery_efficiency must lie in (0, 1], got {self.battery_efficiency!r}")


@dataclass(frozen=True)
class DriveParams:
    """Cascade controller: discrete PI loops (current ⊂ speed ⊂ outer) at stated rates.

    Gains come from loop bandwidths; the speed loop is tuned for ``tuned_inertia_kg_m2`` (the
    baseline rotor) and kept for every variant, as the paper compares actuators under one drive.
    """

    current_loop_hz: float = 5000.0
    speed_loop_hz: float = 2500.0
    outer_loop_hz: float = 1000.0
    current_bandwidth_hz: float = 250.0
    speed_bandwidth_hz: float = 25.0
    speed_integral_ratio: float = 0.2  # Ki/Kp as a fraction of the speed crossover
    tuned_inertia_kg_m2: float = 1.2e-3
    position_bandwidth_hz: float = 8.5  # outer position loop gain, 1/s = 2π·this
    position_integral_per_s: float = 2.0
    position_velocity_feedforward: float = 0.0  # 0 = the paper's plain cascade
    pressure_bandwidth_hz: float = 30.0  # outer force loop (as load pressure)
    pressure_integral_per_s: float = 20.0
    braking_torque_fraction: float = 0.7  # position mode: speed ref ≤ the braking curve at this share of peak torque
    pressure_feedback_m3_per_s_pa: float = 8.0e-11  # position mode: damps the oil-column resonance
    inertia_feedforward: float = 1.0  # share of J·dω_ref/dt fed to the current reference
    load_torque_feedforward: float = 0.0  # share of D·p fed to the current reference
    # force mode: share of the seals' friction (HydraulicParams' law at the measured piston velocity)
    # added to the force demand, as K_vp·v is; 0 = the drive does not know the friction
    seal_friction_feedforward: float = 0.0
    # A digital current loop applies the voltage it computes from a sample one period later (its
    # computation time): 1 = that delay, 0 = the paper's drive, which applies it at once.
    current_loop_delay_periods: int = 0
    # The inverter between the bus and the motor: each device a threshold voltage and a slope
    # resistance (conduction), and hard switching of t_rise + t_fall once per PWM period. 0 = the
    # paper's model, whose electrical power is the motor's, at its terminals.
    inverter_threshold_v: float = 0.0
    inverter_resistance_ohm: float = 0.0
    inverter_switching_time_s: float = 0.0
    pwm_hz: float = 20_000.0

    def __post_init__(self) -> None:
        _require_positive(self, "current_loop_hz", "speed_loop_hz", "outer_loop_hz", "current_bandwidth_hz",
                          "speed_bandwidth_hz", "tuned_inertia_kg_m2", "position_bandwidth_hz",
                          "pressure_bandwidth_hz", "pwm_hz")
        _require_non_negative(self, "inverter_threshold_v", "inverter_resistance_ohm", "inverter_switching_time_s")
        if self.current_loop_delay_periods not in (0, 1):
            raise ParameterError(f"DriveParams.current_loop_delay_periods must be 0 or 1, got "
                                 f"{self.current_loop_delay_periods!r}")
        if self.inverter_switching_time_s * self.pwm_hz >= 1.0:
            raise ParameterError(f"DriveParams.inverter_switching_time_s ({self.inverter_switching_time_s:g} s) must "
                                 f"be shorter than a PWM period (1/pwm_hz = {1.0 / self.pwm_hz:g} s)")
        _require_non_negative(self, "speed_integral_ratio", "position_integral_per_s",
                              "position_velocity_feedforward", "pressure_integral_per_s",
                              "pressure_feedback_m3_per_s_pa", "braking_torque_fraction", "inertia_feedforward", "load_torque_feedforward",
                              "seal_friction_feedforward")
        if self.current_bandwidth_hz * 5 > self.current_loop_hz:
            raise ParameterError(
                f"DriveParams.current_bandwidth_hz ({self.current_bandwidth_hz}) must be at most a fifth of "
                f"current_loop_hz ({self.current_loop_hz})")


@dataclass(frozen=True)
class EHAParams:
    hydraulic: HydraulicParams = field(default_factory=HydraulicParams)
    motor: MotorParams = field(default_factory=MotorParams)
    thermal: ThermalParams = field(default_factory=ThermalParams)
    drive: DriveParams = field(default_factory=DriveParams)
    bus: BusParams = field(default_factory=BusParams)

    def __post_init__(self) -> None:
        if self.bus.chopper_threshold_v <= self.motor.bus_voltage_v:
            raise ParameterError(f"bus.chopper_threshold_v ({self.bus.chopper_threshold_v:g} V) must lie above the "
                                 f"source voltage bus_voltage_v ({self.motor.bus_voltage_v:g} V)")

    @property
    def continuous_current_a(self) -> float:
        """The current that holds the winding at ``thermal.limit_c`` in steady state, A:
        T_amb + R(T_limit)·I²·R_th = T_limit."""
        th = self.thermal
        return math.sqrt((th.limit_c - th.ambient_c) / (self.winding_resistance(th.limit_c) * th.resistance_k_per_w))

    @property
    def resistance_rise_per_k(self) -> float:
        """dR/dT of the winding, Ω/K: its resistance at ambient times ``copper_coefficient_per_k``."""
        return self.motor.resistance_ohm * self.thermal.copper_coefficient_per_k

    def winding_resistance(self, temperature_c: float) -> float:
        """The winding's resistance at ``temperature_c`` (°C), Ω: R + dR/dT·(T − T_amb) (``ThermalParams``;
        the compiled step adds the same rise, ``step.eha_step``)."""
        return self.motor.resistance_ohm + self.resistance_rise_per_k * (temperature_c - self.thermal.ambient_c)

    def with_overrides(self, **overrides: float) -> "EHAParams":
        """Flat overrides by field name, e.g. ``inertia_scale=0.46, peak_torque_nm=20`` (numbers only:
        ``thermal.derating`` and ``bus.regen`` are set with ``dataclasses.replace``)."""
        groups = {"hydraulic": self.hydraulic, "motor": self.motor, "thermal": self.thermal, "drive": self.drive,
                  "bus": self.bus}
        changes: dict[str, dict[str, float]] = {g: {} for g in groups}
        table = _override_table()
        for key, value in overrides.items():
            if key not in table:
                raise ParameterError(f"unknown EHA parameter {key!r}; allowed: {', '.join(override_names())}")
            group, default = table[key]
            _check_range(key, value, default)
            changes[group][key] = value
        return EHAParams(**{g: replace(obj, **changes[g]) if changes[g] else obj for g, obj in groups.items()})


OVERRIDE_DECADES = 6  # an override may lie at most this many decades from the paper's (default) value


def _check_range(key: str, value: object, default: object) -> None:
    """Refuse a non-number, a non-finite number, or one more than OVERRIDE_DECADES decades from the
    default (where the default is a positive number): 1e-300 of the rotor inertia is not a design."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"EHA parameter {key} must be a finite number, got {value!r}")
    if isinstance(default, (int, float)) and default > 0 and value > 0:
        lo, hi = default * 10.0 ** -OVERRIDE_DECADES, default * 10.0 ** OVERRIDE_DECADES
        if not lo <= value <= hi:
            raise ParameterError(f"EHA parameter {key} = {value:g} is outside its physical range "
                                 f"[{lo:.3g}, {hi:.3g}] ({OVERRIDE_DECADES} decades either side of {default:g})")


@functools.cache
def _override_table() -> dict[str, tuple[str, float]]:
    """Each flat name ``with_overrides`` accepts (the numeric fields) → its group in EHAParams and
    its default. Derived from the dataclasses once (building them per call was most of a sweep
    case's set-up)."""
    table: dict[str, tuple[str, float]] = {}
    for group in fields(EHAParams):
        default = group.default_factory()
        for f in fields(default):
            value = getattr(default, f.name)
            if type(value) in (int, float):
                assert f.name not in table, f"EHA parameter {f.name} is in two groups: flat names must be unique"
                table[f.name] = (group.name, value)
    return table


def override_names() -> list[str]:
    """Every flat EHA parameter name that ``with_overrides`` accepts: the numeric ones."""
    return sorted(_override_table())


PRESETS: dict[str, dict[str, float]] = {
    "baseline": {},
    "improved": {"inertia_scale": 0.46, "peak_torque_nm": 20.0},  # Section 4, both measures
    "inertia_30": {"inertia_scale": 0.70},  # Section 4.1 sweep points
    "inertia_54": {"inertia_scale": 0.46},
    "torque_15": {"peak_torque_nm": 15.0},  # Section 4.2 sweep points
    "torque_20": {"peak_torque_nm": 20.0},
}


def preset(name: str, **overrides: float) -> EHAParams:
    """A named EHA preset with optional flat overrides."""
    if name not in PRESETS:
        raise ParameterError(f"unknown EHA preset {name!r}; allowed: {', '.join(PRESETS)}")
    return EHAParams().with_overrides(**{**PRESETS[name], **overrides})
