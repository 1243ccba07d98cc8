"""The named records that the per-step arithmetic (``step``) reads and writes: numpy structured
dtypes, one field per quantity, so the compiled and the interpreted runs of that one source, and
the Python objects around them, agree on names rather than on slot numbers.

A car's record is sized for its model (``car_dtype``): its per-corner fields hold its 1, 2 or 4
corners, so the compiled step knows a car's corners, and whether its body pitches and rolls, when
it compiles (a fleet's cars share one model).

The EHAs' records are blocks of ``lanes``: every field has a last axis of one entry per EHA (one
lane per EHA), so the compiled step advances the EHAs of a block in one loop over its lanes, which
the compiler turns into vector instructions (a fleet's EHAs in blocks of ``LANES``, of which a block
uses its first ``block_lanes``; one actuator and the bench rig in records of one lane).
"""

from __future__ import annotations

import functools

import numpy as np

from .eha.model import DutyAccount, EnergyAccount

CORNERS = (1, 2, 4)  # the quarter, half and full car
EHA_STATES = 5  # i, ω, p, and on the bench the load's x, v
LANES = 8  # EHAs per block of a fleet: two AVX2 vectors of four doubles

f8, i8 = np.float64, np.int64

# One EHA's constants: its linear core (exact ZOH over ``dt``), physical constants, and its drive's
# gains, limits and loop ratios (``CascadeDrive``). SI units.
_EHA_COEF = np.dtype([
    ("ad", f8, (EHA_STATES, EHA_STATES)), ("bd_voltage", f8, (EHA_STATES,)), ("bd_external", f8, (EHA_STATES,)),
    ("bench", i8), ("load_mass", f8), ("stroke", f8), ("dt", f8),
    ("resistance", f8), ("inductance", f8), ("inertia", f8), ("viscous", f8), ("torque_constant", f8),
    ("back_emf", f8), ("piston_area", f8), ("displacement", f8), ("capacitance", f8), ("pump_leakage", f8),
    ("cylinder_leakage", f8), ("bypass", f8), ("leak_total", f8), ("piston_damping", f8), ("relief_pressure", f8),
    # dry frictions (``FrictionLaw``) of the seals (N over m/s) and the rotor (N·m over rad/s): Coulomb
    # friction F_C, Stribeck gain √(2e)(F_brk − F_C), 1/v_St and 1/v_Coul; the rotor's torque enters
    # the core through ``bd_torque``
    ("seal_coulomb", f8), ("seal_stribeck", f8), ("seal_per_v_stribeck", f8), ("seal_per_v_coulomb", f8),
    ("rotor_coulomb", f8), ("rotor_stribeck", f8), ("rotor_per_v_stribeck", f8), ("rotor_per_v_coulomb", f8),
    ("bd_torque", f8, (EHA_STATES,)),
    # the inverter (``DriveParams``): its two conducting devices' threshold drop (V) and resistance (Ω),
    # and its switching loss per bus volt and phase ampere, ½·(t_rise + t_fall)·f_PWM
    ("inverter", i8), ("inverter_drop", f8), ("inverter_resistance", f8), ("inverter_switching", f8),
    ("voltage_delay", i8),  # 1: the current loop's voltage is applied a period after it is computed
    ("thermal_decay", f8), ("thermal_resistance", f8), ("ambient", f8),
    ("resistance_rise_per_k", f8),  # dR/dT of the winding, Ω/K (``ThermalParams.copper_coefficient_per_k``)
    ("speed_at_limit", f8),
    ("position_mode", i8), ("ratio_current", i8), ("ratio_speed", i8), ("ratio_outer", i8),
    ("t_current", f8), ("t_speed", f8), ("t_outer", f8), ("kp_i", f8), ("ki_i", f8), ("kp_w", f8), ("ki_w", f8),
    ("kx", f8), ("ki_x", f8), ("kv_ff", f8), ("kp_p", f8), ("ki_p", f8), ("ff_inertia", f8), ("ff_load", f8),
    ("ff_friction", f8),
    ("k_pf", f8), ("brake_w2_per_m", f8), ("current_max", f8), ("power_max", f8), ("speed_max", f8),
    ("voltage_max", f8),
    # thermal derating (and the saturation-aware force loop that comes with it) and the DC bus
    ("derating", i8), ("derating_start", f8), ("temperature_limit", f8), ("current_floor", f8),
    ("bus_source_v", f8), ("bus_resistance", f8), ("regen_battery", i8), ("battery_efficiency", f8),
    ("chopper_v", f8),
    # reciprocals of constants the step divides by: it multiplies instead (a division takes the
    # divider several times as long; 2 % of a fleet's step, ten divisions per car-step)
    ("per_dt", f8), ("per_t_outer", f8), ("per_displacement", f8), ("per_piston_area", f8),
    ("per_torque_constant", f8),
    # where the lane's EHA sits in its fleet: its corner of its car (the car's bus is in the lane of
    # corner 0), its steps per physics step, and its strut's bypass damping c_b (N·s/m)
    ("corner", i8), ("n_sub", i8), ("c_bypass", f8),
    ("block_lanes", i8),  # the lanes of its block that hold EHAs, the first ones (the same in each lane)
])

BUS_FIELDS = ("voltage", "voltage_min", "energy_load", "energy_source", "loss_source", "loss_battery", "energy_braking",
              "steps", "overload_steps", "power", "power_peak")
ENERGY_FIELDS = tuple(f for f in EnergyAccount.__dataclass_fields__)
DUTY_FIELDS = tuple("duty_" + f for f in DutyAccount.__dataclass_fields__)
# One EHA's state, its drive's, and its energy and duty accounts (``EnergyAccount``, ``DutyAccount``).
_EHA_STATE = np.dtype([
    ("x", f8, (EHA_STATES,)), ("voltage", f8), ("temperature", f8), ("relief_flow", f8), ("time", f8), ("tick", i8),
    ("next_outer", i8), ("next_speed", i8), ("next_current", i8),  # the ticks at which each loop runs next
    ("int_i", f8), ("int_w", f8), ("int_outer", f8), ("w_ref", f8), ("w_ref_prev", f8), ("w_ref_rate", f8),
    ("i_ref", f8), ("i_limit", f8), ("pressure_ref", f8), ("command_prev", f8),
    ("sat_current", f8), ("sat_voltage", f8), ("sat_speed", f8), ("step_power", f8),
    ("voltage_limit", f8), ("derated", f8),  # the bus voltage the inverter has now; the thermal limit acts
    ("voltage_next", f8),  # with ``voltage_delay``: the voltage computed at the last current-loop tick, V
    ("inverter_power", f8),  # the inverter's loss over the last step, W, drawn from the bus with the motor's power
    *((n, f8) for n in ENERGY_FIELDS), *((n, f8) for n in DUTY_FIELDS),
    # a strut's motion at the physics step's start (m, m/s, m/s²) and its force demand (N), written
    # before the EHAs step; the sum of its rod forces over the physics step's EHA steps (N); the seals'
    # friction (N) and the rotor's (N·m) of the present EHA step
    ("in_travel", f8), ("in_velocity", f8), ("in_accel", f8), ("in_demand", f8), ("force_sum", f8),
    ("friction", f8), ("torque_friction", f8),
    # The DC bus of the lane's car (``step.bus_step``; one per car, shared by its drives; one per bench
    # rig), kept in the lane of its first corner (the other corners' copies are not stepped): its
    # voltage now and lowest, V, its energy accounts since the start, J, its EHA steps, all and past
    # the source's maximum power, and what its drives drew in the present step and at most, W.
    *(("bus_" + n, f8) for n in BUS_FIELDS),
])


def in_lanes(dtype: np.dtype, lanes: int) -> np.dtype:
    """``dtype`` with a last axis of ``lanes`` added to every field."""
    return np.dtype([(name, dtype[name].base, dtype[name].shape + (lanes,)) for name in dtype.names])


EHA_COEF, EHA_STATE = in_lanes(_EHA_COEF, 1), in_lanes(_EHA_STATE, 1)  # one actuator


# A block of a fleet's EHAs: their constants and their state, of LANES lanes, as the two halves of
# one record (``step.block_step`` says why one).
EHA_BLOCK = np.dtype([("coef", in_lanes(_EHA_COEF, LANES)), ("state", in_lanes(_EHA_STATE, LANES))])


CACHE_LINE = 64  # bytes: one lane field of a block (LANES doubles)


def zeros_aligned(n: int, dtype: np.dtype) -> np.ndarray:
    """``np.zeros(n, dtype)`` starting on a cache line. Every field of a block of lanes is one cache
    line then; numpy's allocator starts an array on any 16 bytes, and a block 16 or 48 bytes off
    splits half its four-lane vector loads and stores across two lines (3 % of a fleet's step,
    256 EHA quarter cars, measured)."""
    dtype = np.dtype(dtype)
    raw = np.zeros(n * dtype.itemsize + CACHE_LINE, np.uint8)
    start = -raw.ctypes.data % CACHE_LINE
    return raw[start:start + n * dtype.itemsize].view(dtype)


def copy_lanes(to: np.ndarray, rows, lanes, source: np.ndarray, source_lanes) -> None:
    """Every field of ``source[i]``'s lane ``source_lanes`` (one lane, or one per record) into lane
    ``lanes[i]`` of record ``to[rows[i]]``, for every record i of the array ``source``."""
    for name in source.dtype.names:
        field = source[name]
        picked = (field[..., source_lanes] if np.ndim(source_lanes) == 0
                  else field[np.arange(len(field)), ..., source_lanes])
        to[name][rows, ..., lanes] = picked

VARIANT_KINDS = {"passive": 0, "ideal": 1, "eha": 2}
CONTROLLER_KINDS = {"Skyhook": 0, "Groundhook": 1, "Hybrid": 2, "LQR": 3}
FULL_CAR_LQR = 4  # an LQR designed on the full car: one gain matrix over the whole car's measures
CUSTOM_CONTROLLER = -1  # any other force law: the interpreted run calls its ``force``


def lqr_measures(n_corners: int) -> int:
    """The full car's LQR's measures per step (``control.design_full_car_lqr``): each corner's travel
    and tyre deflection, the body's heave, pitch and roll rates, each wheel's velocity."""
    return 3 * n_corners + 3


@functools.cache
def car_dtype(n_corners: int) -> np.dtype:
    """One car of a fleet of ``n_corners``-corner cars (``CORNERS``): where its state lives —
    indices in the car's own model, which in the fleet model sit at the block offsets q0 and v0
    (+ local index) — its tyres and geometry, the row of the fleet's road arrays each wheel reads
    (cars on one road share a row), its actuator kind, controller and step counts. Its body pitches
    with 2 or more corners and rolls with 4 (``step.pitches``, ``step.rolls``); ``q_pitch`` …
    ``v_roll`` index those joints where it has them."""
    if n_corners not in CORNERS:
        raise ValueError(f"a car has 1, 2 or 4 corners, got {n_corners}")
    c = (n_corners,)
    return np.dtype([
        ("q0", i8), ("v0", i8), ("nq", i8), ("nv", i8),
        ("q_heave", i8), ("v_heave", i8), ("q_pitch", i8), ("v_pitch", i8), ("q_roll", i8), ("v_roll", i8),
        ("q_strut", i8, c), ("v_strut", i8, c), ("road", i8, c),
        ("eha_block", i8, c), ("eha_lane", i8, c),  # where each corner's EHA is in the fleet's EHA blocks
        ("arm", f8, c), ("lateral", f8, c), ("deflection0", f8, c), ("tyre_static", f8, c),
        ("tyre_k", f8, c), ("tyre_c", f8, c),
        ("wheel_drop", f8), ("stroke", f8), ("reach", f8), ("at_stop", f8),
        ("travel_bound", f8), ("dt", f8), ("per_dt", f8), ("interval", f8),  # per_dt = 1/dt, as in EHA_COEF
        ("seat_x", f8), ("seat_y", f8),
        ("kind", i8), ("n_sub", i8), ("impact_k", i8), ("controller", i8), ("gains", f8, (n_corners, 4)),
        ("gain_matrix", f8, (n_corners, lqr_measures(n_corners))), ("n_ctrl", i8),
    ])


STRUT_TOTALS = ("steps", "travel_sq", "travel_peak", "end_stop_steps", "tyre_dynamic_sq", "liftoff_steps")
CAR_TOTALS = ("body_accel_sq", "body_accel_peak", "pitch_accel_sq", "roll_accel_sq", "roll_sq", "power_peak")


@functools.cache
def car_state_dtype(n_corners: int) -> np.dtype:
    """One ``n_corners``-corner car's running state outside MuJoCo and the EHAs: the held demand and
    delivered forces, tyre loads, the velocities at the last log sample (for interval-mean
    accelerations), whether this step starts near an end stop and its starting heave, pitch and roll
    velocities, its totals (``metrics.StrutTotals`` per corner, ``metrics.CarTotals``) and the step
    it diverged at (-1)."""
    c = (n_corners,)
    return np.dtype([
        ("demand", f8, c), ("forces", f8, c), ("tyre_load", f8, c),
        ("heave_v_logged", f8), ("pitch_v_logged", f8), ("roll_v_logged", f8), ("seat_v_logged", f8),
        ("mount_v_logged", f8, c), ("near", i8), ("heave_v0", f8), ("pitch_v0", f8), ("roll_v0", f8),
        ("next_control", i8),
        *((n, f8, c) for n in STRUT_TOTALS), *((n, f8) for n in CAR_TOTALS), ("diverged_at", i8),
    ])


# One comfort channel's running figures (``step.comfort_block``, ``metrics._Channel``): samples so
# far, the sums of a², aw² and aw⁴ (a raw, aw ISO-weighted), the peaks of |a| and |aw|, the peak
# of the windowed mean of aw² (MTVV²), and how many of the last aw² values its tail holds.
COMFORT = np.dtype([("n", i8), ("sum_sq", f8), ("sum_w_sq", f8), ("sum_w4", f8), ("peak", f8), ("peak_w", f8),
                    ("mtvv_sq", f8), ("n_tail", i8)])
