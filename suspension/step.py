"""The per-step arithmetic of the coupled simulation, written once: the EHA drive's cascade, the
EHA's linear core with its limits and accounts, the tyres, the controllers, impact sub-steps,
the multirate step, the per-step totals and the log — for a fleet of N cars stepped in lockstep
(N = 1 is a single run), and for the bench rig.

The same source runs two ways (``engine``): compiled by numba (``nogil``, so threads use every
core), and interpreted, a second copy of this module executed with ``INTERPRETED = True``, where
``jit`` is the identity. The interpreted copy is the readable reference and the loop that runs a
user's force law (it rebinds ``custom_force``); the equality tests compare the two runs of this
one source bit for bit. ``reference.py`` (``solve_ivp``) stays the independent outside check.

Everything is read and written through the named records of ``records`` — no numbered slots.
MuJoCo is called through its C library (``mj_step1``/``mj_step2`` on raw model/data pointers, and
``memcpy`` to move a car's state to its own end-stop model); the pointers are arguments, never
constants, so numba's on-disk cache stays valid across processes.

Sign conventions as in ``eha.model`` and ``vehicle``: + travel / force = strut extension.
"""

from __future__ import annotations

import math

import numpy as np

from .signals import BODY_SIGNALS, CORNER_SIGNALS

try:
    INTERPRETED  # noqa: B018 — set in the module's namespace by engine.interpreted() before it runs
except NameError:
    INTERPRETED = False

if INTERPRETED:
    def jit(function):
        return function

    outlined = jit

    def borrowed(array):
        return array
else:
    import numba
    from numba.core import cgutils
    from numba.core import types as numba_types
    from numba.extending import intrinsic

    @intrinsic
    def borrowed(typingctx, array):
        """The same array without its reference count (no NRT meminfo): a view that the compiled
        code neither counts nor frees, for an array that its caller holds while it is used.

        Why: numba counts every array handed to an inlined helper with an atomic increment and
        decrement, which its pruning pass cannot remove across the helpers' loops: in a fleet's step,
        10 atomic operations per car-step, 13 % of the step (0.455 → 0.396 µs per car-step for 256
        EHA quarter cars) and 40 % of our arithmetic's share of it."""
        if not isinstance(array, numba_types.Array):
            return None

        def codegen(context, builder, signature, args):
            view = context.make_array(array)(context, builder, value=args[0])
            view.meminfo = cgutils.get_null_value(view.meminfo.type)
            view.parent = cgutils.get_null_value(view.parent.type)
            return view._getvalue()
        return array(array), codegen

    # inline="always": every helper is inlined into its caller (numba IR level), which saves about a
    # sixth of a fleet's step in call overhead; the arithmetic is unchanged. error_model="numpy":
    # no zero-divisor test and branch before each division (3 % of a fleet's step; no divisor here
    # can be zero, as the parameters are validated, and a zero would give inf, caught as divergence).
    jit = numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
    # A helper that runs only at log steps or near an end stop is compiled as a function of its own
    # and called: inlined, numba copied its IR into each call site (a quarter of the step's compile
    # time, 21 -> 16 s per model), for no speed that the step could measure. So are the fleet's EHA
    # blocks (``step_ehas``, one call per physics step): their arguments do not depend on the cars'
    # record type, so they compile once for the three models (the second model's step 21 -> 8 s).
    outlined = numba.njit(cache=True, nogil=True, error_model="numpy")

# Log rows: the car's, then CORNER_ROWS per corner, in the order of ``signals``.
BODY_ROWS = len(BODY_SIGNALS)
CORNER_ROWS = len(CORNER_SIGNALS)
(ROW_HEAVE_ACCEL, ROW_BODY_HEIGHT, ROW_PITCH_ACCEL, ROW_PITCH, ROW_ROLL_ACCEL, ROW_ROLL, ROW_SEAT_ACCEL) = (
    BODY_SIGNALS.index(n) for n in ("heave_accel", "body_height", "pitch_accel", "pitch", "roll_accel", "roll",
                                    "seat_accel"))
(ROW_ROAD, ROW_TRAVEL, ROW_TRAVEL_V, ROW_TYRE, ROW_WHEEL, ROW_MOUNT_ACCEL, ROW_DEMAND, ROW_DELIVERED, ROW_CURRENT,
 ROW_VOLTAGE, ROW_SPEED, ROW_TORQUE, ROW_TORQUE_LIMIT, ROW_PRESSURE, ROW_PUMP_FLOW, ROW_POWER, ROW_TEMPERATURE,
 ROW_RELIEF, ROW_AT_CURRENT, ROW_AT_SPEED, ROW_SPEED_CLAMPED, ROW_DERATED, ROW_BUS_VOLTAGE) = (
    CORNER_SIGNALS.index(n) for n in (
        "road_height", "suspension_travel", "suspension_velocity", "tyre_load", "wheel_height", "body_accel_corner",
        "force_demand", "force_delivered", "eha_current", "eha_voltage", "eha_speed", "eha_torque", "eha_torque_limit",
        "eha_pressure", "eha_pump_flow", "eha_power", "eha_temperature", "eha_relief_flow", "eha_at_current_limit",
        "eha_at_speed_limit", "eha_speed_reference_clamped", "eha_derated", "eha_bus_voltage"))
KIND_PASSIVE, KIND_IDEAL, KIND_EHA = 0, 1, 2
WARN_BADQPOS, WARN_BADQVEL, WARN_BADQACC = 3, 4, 5  # mujoco.mjtWarning (tested)
SKYHOOK, GROUNDHOOK, HYBRID, LQR, FULL_CAR_LQR, CUSTOM = 0, 1, 2, 3, 4, -1
DOUBLE = 8  # bytes


@jit
def clamp(value, limit):
    return limit if value > limit else (-limit if value < -limit else value)


@jit
def biquad_cascade(sos, x, state, y):
    """y = x through a cascade of biquads, transposed direct form II (the recursion of
    ``scipy.signal.sosfilt``, bit for bit); ``sos`` rows (b0, b1, b2, 1, a1, a2), ``state``
    (sections × 2) carried from the last block and updated. The ISO 2631-1 weightings.

    Each sample goes through every section before the next sample: the sections' recursions then
    overlap in the processor, twice as fast as one section over the whole block after another, with
    the same operations on the same operands."""
    for i in range(x.shape[0]):
        v = x[i]
        for k in range(sos.shape[0]):
            out = sos[k, 0] * v + state[k, 0]
            state[k, 0] = sos[k, 1] * v - sos[k, 4] * out + state[k, 1]
            state[k, 1] = sos[k, 2] * v - sos[k, 5] * out
            v = out
        y[i] = v


@jit
def comfort_block(sos, state, a, aw, tail, window, stats, running):
    """One block ``a`` (m/s² or rad/s²) of a comfort channel (``metrics._Channel``): ``aw`` = a
    through the ISO 2631-1 weighting (``biquad_cascade``, ``state`` carried), and into ``stats`` (a
    ``records.COMFORT`` record): the sums of a², aw² and aw⁴, the peaks of |a| and |aw|, and the peak
    of the mean of aw² over ``window`` consecutive samples (the MTVV's), the first windows reaching
    back into ``tail``: the last ``window`` − 1 values of aw² before this block, oldest first, of which
    ``stats["n_tail"]`` are filled (fewer at the start of a run). One pass over the block.
    ``running``: scratch, at least ``window`` + the block long (the caller's: nothing is allocated
    here, so the compiled code needs no allocator, ``machine_code``)."""
    biquad_cascade(sos, a, state, aw)
    n = a.shape[0]
    sum_sq = sum_w_sq = sum_w4 = 0.0
    peak, peak_w = stats["peak"], stats["peak_w"]
    for i in range(n):
        x, w = a[i], aw[i]
        w2 = w * w
        sum_sq += x * x
        sum_w_sq += w2
        sum_w4 += w2 * w2
        peak = max(peak, abs(x))
        peak_w = max(peak_w, abs(w))
    stats["n"] += n
    stats["sum_sq"] += sum_sq
    stats["sum_w_sq"] += sum_w_sq
    stats["sum_w4"] += sum_w4
    stats["peak"], stats["peak_w"] = peak, peak_w
    # The squares of the tail and this block in a row (tail, then aw²), their running sum (as np.cumsum
    # gives it), and each window's sum as the difference of two running sums.
    n_tail = stats["n_tail"]
    total = n_tail + n
    if total >= window:
        running[0] = 0.0
        for i in range(n_tail):
            running[i + 1] = running[i] + tail[i]
        for i in range(n):
            running[n_tail + i + 1] = running[n_tail + i] + aw[i] * aw[i]
        best = running[window] - running[0]
        for i in range(1, total - window + 1):
            best = max(best, running[i + window] - running[i])
        stats["mtvv_sq"] = max(stats["mtvv_sq"], best / window)
    # The new tail: the last ``kept`` of the row. Its entries from the old tail move towards the
    # front, each read before it is overwritten (index total − kept + i ≥ i).
    kept = min(total, window - 1)
    for i in range(kept):
        j = total - kept + i
        tail[i] = tail[j] if j < n_tail else aw[j - n_tail] * aw[j - n_tail]
    stats["n_tail"] = kept


@jit
def comfort_channels(sos, sections, state, log, car, row, start, m, aw, tail, window, stats, running):
    """``comfort_block`` for many channels in one call (a fleet's, ``metrics.ComfortBank``): channel c
    takes samples ``start`` … ``start + m`` of row ``row[c]`` of car ``car[c]``'s log (car × row ×
    sample), through the first ``sections[c]`` sections of ``sos[c]`` with ``state[c]``, into its
    ``tail[c]`` and ``stats[c]``. ``aw``, ``running``: scratch, at least m and window + m long."""
    for c in range(sos.shape[0]):
        k = sections[c]
        comfort_block(sos[c, :k], state[c, :k], log[car[c], row[c], start:start + m], aw[:m], tail[c], window,
                      stats[c], running)


# -- the drive (eha.drive.CascadeDrive derives the gains) -----------------------------------------
@jit
def drive_update(c, s, l, command, current, speed, pressure, position, velocity, friction):
    """Advance the loops of lane ``l``'s drive due at this tick (outer ⊃ speed ⊃ current, PI with
    clamping anti-windup) and set its ``voltage``, the phase voltage U (V). ``command``: force
    demand (N, force mode) or piston position (m, position mode); ``friction``: the seals' friction
    at ``velocity`` (N), of which force mode feeds ``ff_friction`` forward."""
    outer_loop(c, s, l, command, pressure, position, velocity, friction)
    speed_loop(c, s, l, speed, pressure)
    current_loop(c, s, l, current, speed)
    s["tick"][l] += 1


@jit
def anti_windup(clamped, unclamped, error):
    """A PI loop's clamping anti-windup: whether its output is clamped (1.0 or 0.0), and the gate on
    its integral, 0.0 while it is clamped and its error would drive it further, else 1.0."""
    saturated = clamped != unclamped
    return (1.0 if saturated else 0.0), (0.0 if saturated and error * unclamped > 0 else 1.0)


# A loop runs at every ratio-th tick; counters rather than tick % ratio, a division per loop.
@jit
def outer_loop(c, s, l, command, pressure, position, velocity, friction):
    """The position or force loop of lane ``l``'s drive, where due: its speed reference (rad/s)."""
    tick = s["tick"][l]
    if tick == s["next_outer"][l]:
        s["next_outer"][l] = tick + c["ratio_outer"][l]
        if c["position_mode"][l]:
            error = command - position
            command_rate = (command - s["command_prev"][l]) * c["per_t_outer"][l] if tick else 0.0
            s["command_prev"][l] = command
            flow = (c["piston_area"][l] * (c["kx"][l] * error + s["int_outer"][l] + c["kv_ff"][l] * command_rate)
                    + (c["leak_total"][l] - c["k_pf"][l]) * pressure)
            gain_i = c["ki_x"][l]
        else:  # force mode: a load-pressure reference with flow feed-forward
            demand = command + c["piston_damping"][l] * velocity + c["ff_friction"][l] * friction
            p_ref = clamp(demand * c["per_piston_area"][l], c["relief_pressure"][l])
            if c["derating"][l]:  # saturation-aware: no more pressure than the present current limit holds
                p_ref = clamp(p_ref, c["torque_constant"][l] * s["i_limit"][l] * c["per_displacement"][l])
            s["pressure_ref"][l] = p_ref
            error = p_ref - pressure
            flow = (c["piston_area"][l] * velocity + c["leak_total"][l] * p_ref + c["kp_p"][l] * error
                    + s["int_outer"][l])
            gain_i = c["ki_p"][l]
        w_unsat = flow * c["per_displacement"][l]
        w_limit = c["speed_max"][l]
        if c["position_mode"][l]:  # the rotor must be able to brake within the remaining travel
            braking = (math.sqrt(c["brake_w2_per_m"][l] * abs(error))
                       + c["kx"][l] * 1e-3 * c["piston_area"][l] * c["per_displacement"][l])
            w_limit = braking if braking < w_limit else w_limit
        w_ref = clamp(w_unsat, w_limit)
        s["sat_speed"][l], gate = anti_windup(w_ref, w_unsat, error)
        if c["derating"][l] and not c["position_mode"][l] and s["sat_current"][l] > 0 and error * s["i_ref"][l] > 0:
            gate = 0.0  # the torque is at its limit: the force loop's integral must not wind up either
        s["int_outer"][l] += gain_i * error * c["t_outer"][l] * gate
        s["w_ref_prev"][l] = s["w_ref"][l]
        s["w_ref"][l] = w_ref
        s["w_ref_rate"][l] = (s["w_ref"][l] - s["w_ref_prev"][l]) * c["per_t_outer"][l]


@jit
def speed_loop(c, s, l, speed, pressure):
    """The speed loop of lane ``l``'s drive, where due: its current reference (A) within the limits."""
    tick = s["tick"][l]
    if tick == s["next_speed"][l]:
        s["next_speed"][l] = tick + c["ratio_speed"][l]
        error = s["w_ref"][l] - speed
        torque_ff = (c["ff_inertia"][l] * c["inertia"][l] * s["w_ref_rate"][l]
                     + c["ff_load"][l] * c["displacement"][l] * pressure + c["viscous"][l] * speed)
        i_unsat = c["kp_w"][l] * error + s["int_w"][l] + torque_ff * c["per_torque_constant"][l]
        speed_abs = abs(speed)
        # the drive's power limit caps the torque at speed (divided out only where it binds)
        limit = c["current_max"][l]
        torque_speed = c["torque_constant"][l] * (1e-9 if 1e-9 > speed_abs else speed_abs)
        if c["power_max"][l] < limit * torque_speed:
            limit = c["power_max"][l] / torque_speed
        if c["derating"][l]:
            thermal = derated_current(c, l, s["temperature"][l])
            s["derated"][l] = 1.0 if thermal < limit else 0.0
            limit = thermal if thermal < limit else limit
        s["i_limit"][l] = limit
        i_ref = clamp(i_unsat, limit)
        s["sat_current"][l], gate = anti_windup(i_ref, i_unsat, error)
        s["int_w"][l] += c["ki_w"][l] * error * c["t_speed"][l] * gate
        s["i_ref"][l] = i_ref


@jit
def current_loop(c, s, l, current, speed):
    """The current loop of lane ``l``'s drive, where due: its phase voltage (V) within the bus's."""
    tick = s["tick"][l]
    if tick == s["next_current"][l]:
        s["next_current"][l] = tick + c["ratio_current"][l]
        error = s["i_ref"][l] - current
        u_unsat = c["kp_i"][l] * error + s["int_i"][l] + c["back_emf"][l] * speed
        # the bus voltage now (``bus_step``), less the inverter's drop at this current
        u = clamp(u_unsat, s["voltage_limit"][l] - c["inverter_drop"][l] - c["inverter_resistance"][l] * abs(current))
        s["sat_voltage"][l], gate = anti_windup(u, u_unsat, error)
        s["int_i"][l] += c["ki_i"][l] * error * c["t_current"][l] * gate
        if c["voltage_delay"][l]:  # computed from this sample, applied from the next tick on
            s["voltage"][l] = s["voltage_next"][l]
            s["voltage_next"][l] = u
        else:
            s["voltage"][l] = u


@jit
def derated_current(c, l, temperature):
    """The thermal current limit at the winding's ``temperature`` (°C), A: the peak current up to the
    band's start, falling linearly to the continuous current at the class limit, and that floor above."""
    if temperature <= c["derating_start"][l]:
        return c["current_max"][l]
    if temperature >= c["temperature_limit"][l]:
        return c["current_floor"][l]
    share = (temperature - c["derating_start"][l]) / (c["temperature_limit"][l] - c["derating_start"][l])
    return c["current_max"][l] - (c["current_max"][l] - c["current_floor"][l]) * share


@jit
def bus_step(c, s, l, power):
    """One EHA step of the DC bus in lane ``l`` (its car's first corner's, ``records``) carrying
    ``power`` (W, the drives' summed electrical power over the step, + = drawn): its energy
    accounts, its peak power, and its voltage for the next step. A source of ``bus_source_v``
    behind ``bus_resistance``: V = V_s − R·I with I = P/V, the root V = (V_s + √(V_s² − 4·R·P))/2
    (V_s/2, counted as an overload, past the source's maximum power V_s²/(4R)). Net regeneration
    goes back into the source, which keeps ``battery_efficiency`` of what reaches it, or
    (``regen_battery`` 0) is burnt by the braking chopper, which holds the bus at ``chopper_v``."""
    dt = c["dt"][l]
    if power > s["bus_power_peak"][l]:  # one bus: the car's peak is of its motors' sum
        s["bus_power_peak"][l] = power
    s["bus_energy_load"][l] += power * dt
    s["bus_steps"][l] += 1.0
    if power < 0.0 and not c["regen_battery"][l]:
        s["bus_energy_braking"][l] -= power * dt
        v = c["chopper_v"][l]
    else:
        v_s, r = c["bus_source_v"][l], c["bus_resistance"][l]
        disc = v_s * v_s - 4.0 * r * power
        if disc > 0.0:
            v = 0.5 * (v_s + math.sqrt(disc))
        else:  # past the source's maximum power: counted, as the figures then are not a real source's
            v = 0.5 * v_s
            s["bus_overload_steps"][l] += 1.0
        current = power / v
        loss = r * current * current * dt
        s["bus_loss_source"][l] += loss
        if power >= 0.0:
            s["bus_energy_source"][l] += power * dt + loss
        else:
            arriving = -power * dt - loss
            s["bus_energy_source"][l] -= c["battery_efficiency"][l] * arriving
            s["bus_loss_battery"][l] += (1.0 - c["battery_efficiency"][l]) * arriving
    s["bus_voltage"][l] = v
    if v < s["bus_voltage_min"][l]:
        s["bus_voltage_min"][l] = v


@jit
def dry_friction(coulomb, stribeck, per_v_stribeck, per_v_coulomb, v):
    """A dry friction at velocity ``v``, + for v > 0 (it opposes the motion), after Simscape's
    Translational and Rotational Friction (``eha.params.FrictionLaw``):
    √(2e)(F_brk − F_C)·exp(−(v/v_St)²)·v/v_St + F_C·tanh(v/v_Coul), its viscous part being K_vp or
    K_vm; 0 where there is none (the paper's EHA)."""
    if coulomb == 0.0:
        return 0.0
    r = v * per_v_stribeck
    return stribeck * math.exp(-r * r) * r + coulomb * math.tanh(v * per_v_coulomb)


@jit
def stored_energy(c, s, l, bench):
    """Energy in lane ``l``'s inductance, rotor, oil (and on the ``bench``, its load mass), J."""
    x = s["x"]
    e = (0.5 * c["inductance"][l] * x[0, l] * x[0, l] + 0.5 * c["inertia"][l] * x[1, l] * x[1, l]
         + 0.5 * c["capacitance"][l] * x[2, l] * x[2, l])
    if bench:
        e += 0.5 * c["load_mass"][l] * x[4, l] * x[4, l]
    return e


@jit
def frictions(c, s, l, piston_velocity):
    """Lane ``l``'s dry frictions at the step's start, held over it, into its ``friction`` (the
    seals', N, at the piston's velocity: the strut's ``piston_velocity``, m/s, or on the bench the
    load's) and ``torque_friction`` (the rotor's, N·m). Apart from ``eha_step``, as their ``exp``
    and ``tanh`` are calls, which would keep the lanes' loop of ``eha_step`` from being vectorised."""
    velocity = s["x"][4, l] if c["bench"][l] else piston_velocity
    s["friction"][l] = dry_friction(c["seal_coulomb"][l], c["seal_stribeck"][l], c["seal_per_v_stribeck"][l],
                                    c["seal_per_v_coulomb"][l], velocity)
    s["torque_friction"][l] = dry_friction(c["rotor_coulomb"][l], c["rotor_stribeck"][l], c["rotor_per_v_stribeck"][l],
                                           c["rotor_per_v_coulomb"][l], s["x"][1, l])


@jit
def eha_step(c, s, l, command, piston_velocity, piston_position, load_force):
    """One step of ``dt`` of lane ``l``'s EHA: the drive (``drive_update``), then its plant
    (``plant_step``). Returns the rod force A·p − K_vp·v − F_f (N), F_f the seals' friction at the
    step's start velocity (``frictions``, called before), held over the step.

    Strut: the piston's motion is given at the step start. Bench: the load mass is a state, pushed
    back by ``load_force`` (N, opposing extension when positive), by the end stops and by the seal
    friction."""
    x = s["x"]
    if c["bench"][l]:
        position, velocity = x[3, l], x[4, l]
        over = abs(position) - c["stroke"][l]
        f_ext = load_force
        if over > 0:
            f_ext += math.copysign(END_STOP_STIFFNESS_N_PER_M * over, position) + END_STOP_DAMPING_N_S_PER_M * velocity
    else:
        position, velocity, f_ext = piston_position, piston_velocity, 0.0
    drive_update(c, s, l, command, x[0, l], x[1, l], x[2, l], position, velocity, s["friction"][l])
    return plant_step(c, s, l, position, velocity, f_ext, c["bench"][l] != 0)


@jit
def plant_step(c, s, l, position, velocity, f_ext, bench):
    """One step of lane ``l``'s plant under the phase voltage its drive has set: the exact ZOH of the
    linear core (Eq. 2, 3, 7-9) with the voltage and the piston velocity (strut) or the external
    force ``f_ext`` (bench, N) held, the relief valve, then the energy (trapezoidal) and duty
    accounts. The piston at ``position`` (m) and ``velocity`` (m/s) at the step's start. Returns the
    rod force (N), as ``eha_step``. ``bench``: whether lane ``l`` is a bench's (its load mass two more
    states; a constant where the caller knows it, so that the compiled strut step has no bench code)."""
    x = s["x"]
    i0, w0, p0 = x[0, l], x[1, l], x[2, l]
    friction, torque_friction = s["friction"][l], s["torque_friction"][l]
    exo = f_ext + friction if bench else velocity
    u = s["voltage"][l]
    # The winding's resistance above its value at ambient, which the linear core (``ad``) holds: its
    # drop, at the step's start current, comes off the phase voltage the core sees.
    d_r = c["resistance_rise_per_k"][l] * (s["temperature"][l] - c["ambient"][l])
    u_core = u - d_r * i0
    ad, bu, be = c["ad"], c["bd_voltage"], c["bd_external"]
    new0 = ad[0, 0, l] * i0 + ad[0, 1, l] * w0 + ad[0, 2, l] * p0
    new1 = ad[1, 0, l] * i0 + ad[1, 1, l] * w0 + ad[1, 2, l] * p0
    new2 = ad[2, 0, l] * i0 + ad[2, 1, l] * w0 + ad[2, 2, l] * p0
    new3 = new4 = 0.0
    if bench:
        new0 += ad[0, 3, l] * x[3, l] + ad[0, 4, l] * x[4, l]
        new1 += ad[1, 3, l] * x[3, l] + ad[1, 4, l] * x[4, l]
        new2 += ad[2, 3, l] * x[3, l] + ad[2, 4, l] * x[4, l]
        new3 = (ad[3, 0, l] * i0 + ad[3, 1, l] * w0 + ad[3, 2, l] * p0 + ad[3, 3, l] * x[3, l] + ad[3, 4, l] * x[4, l]
                + bu[3, l] * u_core + be[3, l] * exo)
        new4 = (ad[4, 0, l] * i0 + ad[4, 1, l] * w0 + ad[4, 2, l] * p0 + ad[4, 3, l] * x[3, l] + ad[4, 4, l] * x[4, l]
                + bu[4, l] * u_core + be[4, l] * exo)
    i1 = new0 + bu[0, l] * u_core + be[0, l] * exo
    w1 = new1 + bu[1, l] * u_core + be[1, l] * exo
    p1 = new2 + bu[2, l] * u_core + be[2, l] * exo
    if torque_friction != 0.0:  # (skipped where the rotor has none: the core's numbers stay its own)
        bt = c["bd_torque"]
        i1 += bt[0, l] * torque_friction
        w1 += bt[1, l] * torque_friction
        p1 += bt[2, l] * torque_friction
        new3 += bt[3, l] * torque_friction
        new4 += bt[4, l] * torque_friction
    # Cross-port relief: the oil above the setting is vented, its compression energy lost.
    p_cap = clamp(p1, c["relief_pressure"][l])
    relief_loss = 0.5 * c["capacitance"][l] * (p1 * p1 - p_cap * p_cap)
    s["relief_flow"][l] = c["capacitance"][l] * (abs(p1) - abs(p_cap)) * c["per_dt"][l]
    p1 = p_cap
    v1 = new4 if bench else velocity
    # Trapezoidal integrals of each power over the step (inputs held, states at both ends).
    h = 0.5 * c["dt"][l]
    pp = p0 * p0 + p1 * p1
    step_energy = h * u * (i0 + i1)
    s["electrical_in"][l] += step_energy
    copper = h * (c["resistance"][l] + d_r) * (i0 * i0 + i1 * i1)
    s["copper_loss"][l] += copper
    s["motor_viscous_loss"][l] += h * c["viscous"][l] * (w0 * w0 + w1 * w1)
    s["rotor_friction_loss"][l] += h * torque_friction * (w0 + w1)
    s["pump_leakage_loss"][l] += h * c["pump_leakage"][l] * pp
    s["cylinder_leakage_loss"][l] += h * c["cylinder_leakage"][l] * pp
    s["bypass_loss"][l] += h * c["bypass"][l] * pp
    s["piston_damping_loss"][l] += h * c["piston_damping"][l] * (velocity * velocity + v1 * v1)
    if bench:  # forces held on the load over the step: their work is exact on its travel
        travel = new3 - position
        s["seal_friction_loss"][l] += friction * travel
        s["mechanical_work_out"][l] += f_ext * travel
    else:
        s["seal_friction_loss"][l] += 2.0 * h * friction * velocity
        area, kvp = c["piston_area"][l], c["piston_damping"][l]
        s["mechanical_work_out"][l] += h * ((area * p0 - kvp * velocity - friction) * velocity
                                            + (area * p1 - kvp * velocity - friction) * velocity)
    s["relief_loss"][l] += relief_loss
    x[0, l], x[1, l], x[2, l] = i1, w1, p1
    if bench:
        x[3, l], x[4, l] = new3, new4
    s["stored_final"][l] = stored_energy(c, s, l, bench)
    steady = c["ambient"][l] + (copper * c["per_dt"][l]) * c["thermal_resistance"][l]
    s["temperature"][l] = steady + (s["temperature"][l] - steady) * c["thermal_decay"][l]
    s["step_power"][l] = step_energy * c["per_dt"][l]
    if c["inverter"][l]:  # its two conducting devices' drop and resistance, and one device's switching
        i_mean = 0.5 * (abs(i0) + abs(i1))
        s["inverter_power"][l] = (c["inverter_drop"][l] * i_mean
                                  + c["inverter_resistance"][l] * 0.5 * (i0 * i0 + i1 * i1)
                                  + c["inverter_switching"][l] * s["voltage_limit"][l] * i_mean)
        s["duty_inverter_loss"][l] += s["inverter_power"][l] * c["dt"][l]
    s["duty_steps"][l] += 1.0
    s["duty_current_sq"][l] += i1 * i1
    s["duty_current_peak"][l] = max(s["duty_current_peak"][l], abs(i1))
    s["duty_pressure_peak"][l] = max(s["duty_pressure_peak"][l], abs(p1))
    s["duty_power_peak"][l] = max(s["duty_power_peak"][l], s["step_power"][l])
    s["duty_regenerated"][l] -= min(step_energy, 0.0)
    s["duty_current_limit_steps"][l] += s["sat_current"][l]
    s["duty_speed_limit_steps"][l] += 1.0 if abs(w1) >= c["speed_at_limit"][l] else 0.0
    s["duty_speed_reference_clamped_steps"][l] += s["sat_speed"][l]
    s["duty_relief_steps"][l] += 1.0 if s["relief_flow"][l] > 0.0 else 0.0
    s["duty_temperature_peak"][l] = max(s["duty_temperature_peak"][l], s["temperature"][l])
    s["duty_derated_steps"][l] += s["derated"][l]
    s["time"][l] += c["dt"][l]
    return c["piston_area"][l] * p1 - c["piston_damping"][l] * v1 - friction


BENCH_ROWS = ("position", "current", "speed", "pressure", "voltage", "winding_temperature_c", "at_current_limit",
              "relief_active", "bus_voltage", "electrical_power")
END_STOP_STIFFNESS_N_PER_M = 5.0e7  # bench rig end stops: steel-on-steel with an elastomer pad
END_STOP_DAMPING_N_S_PER_M = 2.0e5


@jit
def bench_run(coef, state, command, load_force, out):
    """The bench rig: one EHA (lane 0 of ``coef[0]``, ``state[0]``) on its own DC bus (the lane's)
    with ``command[k]`` (m) and ``load_force[k]`` (N) held over step k; ``out`` rows (BENCH_ROWS) get
    the state at the end of every step."""
    c, s, l = coef[0], state[0], 0
    for k in range(command.shape[0]):
        s["voltage_limit"][l] = s["bus_voltage"][l]
        frictions(c, s, l, 0.0)
        eha_step(c, s, l, command[k], 0.0, 0.0, load_force[k])
        bus_step(c, s, l, s["step_power"][l] + s["inverter_power"][l])
        x = s["x"]
        out[0, k] = x[3, l]
        out[1, k] = x[0, l]
        out[2, k] = x[1, l]
        out[3, k] = x[2, l]
        out[4, k] = s["voltage"][l]
        out[5, k] = s["temperature"][l]
        out[6, k] = s["sat_current"][l]
        out[7, k] = 1.0 if s["relief_flow"][l] > 0.0 else 0.0
        out[8, k] = s["bus_voltage"][l]
        out[9, k] = s["step_power"][l]


# -- the car: readouts of one corner (vehicle.Fleet's conventions) ---------------------------------
@jit
def n_corners(car):
    """The car's corners, 1, 2 or 4: the length of its record's corner fields (``records.car_dtype``),
    so a constant of the compiled code, which unrolls the loops over them and drops the branches of
    the models it is not (a fleet's cars share one model; 8 of our 46 ns per car-step on 256 quarter
    cars when read from a field at run time)."""
    return len(car["q_strut"])


@jit
def pitches(car):
    """Whether the car's body pitches: the half and the full car."""
    return n_corners(car) >= 2


@jit
def rolls(car):
    """Whether the car's body rolls: the full car."""
    return n_corners(car) == 4


@jit
def attitude(q, car):
    """sin θ, cos θ of the pitch and sin φ, cos φ of the roll (0 and 1 where the car has no pitch or
    no roll). The readouts below take it as an argument: computed once per car and state, not per
    corner and readout (the full car's step made 30 sin/cos pairs of the same two angles)."""
    if not pitches(car):
        return 0.0, 1.0, 0.0, 1.0
    th = q[car["q0"] + car["q_pitch"]]
    if not rolls(car):
        return math.sin(th), math.cos(th), 0.0, 1.0
    ph = q[car["q0"] + car["q_roll"]]
    return math.sin(th), math.cos(th), math.sin(ph), math.cos(ph)


@jit
def roll_rate(v, car):
    """φ̇ (rad/s), 0 where the car has no roll."""
    return v[car["v0"] + car["v_roll"]] if rolls(car) else 0.0


@jit
def wheel_height(q, car, k, att):
    """Wheel centre height from its static position (m): the body's heave z, pitch θ and roll φ carry
    the strut top at (x, y) from the CG, the wheel hangs drop + travel s below it along the body's
    −z: z − x·sin θ + cos θ·(y·sin φ − (drop + s)·cos φ) + drop. ``att``: ``attitude(q, car)``."""
    q0 = car["q0"]
    if not pitches(car):
        return q[q0 + car["q_heave"]] - q[q0 + car["q_strut"][k]]
    sth, cth, sph, cph = att
    h = car["wheel_drop"] + q[q0 + car["q_strut"][k]]
    return q[q0 + car["q_heave"]] - car["arm"][k] * sth - h * cth * cph + car["lateral"][k] * sph * cth + car[
        "wheel_drop"]


@jit
def wheel_jacobian(q, car, k, att):
    """The partial derivatives of ``wheel_height`` of wheel k by the pitch θ, the roll φ and the
    strut's travel s (by the heave z it is 1): −x·cos θ + (drop + s)·sin θ·cos φ − y·sin θ·sin φ (m/rad),
    cos θ·(y·cos φ + (drop + s)·sin φ) (m/rad) and −cos θ·cos φ. The wheel's vertical velocity is
    this row times the velocities, and a vertical force F on the wheel is F times it in generalized
    forces (virtual work). On the quarter car (0, 0, −1)."""
    if not pitches(car):
        return 0.0, 0.0, -1.0
    sth, cth, sph, cph = att
    h, y = car["wheel_drop"] + q[car["q0"] + car["q_strut"][k]], car["lateral"][k]
    return -car["arm"][k] * cth + h * sth * cph - y * sth * sph, cth * (y * cph + h * sph), -cth * cph


@jit
def wheel_velocity(q, v, car, k, att):
    """Absolute vertical velocity of wheel k (m/s): the time derivative of ``wheel_height``,
    ``wheel_jacobian`` times the velocities."""
    v0 = car["v0"]
    if not pitches(car):
        return v[v0 + car["v_heave"]] - v[v0 + car["v_strut"][k]]
    by_pitch, by_roll, by_strut = wheel_jacobian(q, car, k, att)
    return (v[v0 + car["v_heave"]] + by_pitch * v[v0 + car["v_pitch"]] + by_roll * roll_rate(v, car)
            + by_strut * v[v0 + car["v_strut"][k]])


@jit
def point_velocity(v, car, x, y, att):
    """Absolute vertical velocity of the body's point (x, y) from the CG at its height (m/s)."""
    if not pitches(car):
        return v[car["v0"] + car["v_heave"]]
    sth, cth, sph, cph = att
    w, wr = v[car["v0"] + car["v_pitch"]], roll_rate(v, car)
    return v[car["v0"] + car["v_heave"]] - x * cth * w + y * (cth * cph * wr - sth * w * sph)


@jit
def mount_velocity(v, car, k, att):
    """Absolute vertical velocity of the body above strut k (m/s)."""
    return point_velocity(v, car, car["arm"][k], car["lateral"][k], att)


@jit
def tyre_loads(q, v, car, cs, road_z, road_v, j, att):
    """Point-follower tyres that can only push: ``cs["tyre_load"]`` F = k·(static deflection +
    z_road − z_wheel) + c·(ż_road − ż_wheel), floored at 0 (N, up on the wheel); wheel k's road is
    row ``car["road"][k]`` of ``road_z``/``road_v`` (road × step); ``att``: ``attitude(q, car)``."""
    for k in range(n_corners(car)):
        zw = wheel_height(q, car, k, att)
        vw = wheel_velocity(q, v, car, k, att)
        row = car["road"][k]
        f = car["tyre_k"][k] * (car["deflection0"][k] + road_z[row, j] - zw) + car["tyre_c"][k] * (road_v[row, j] - vw)
        cs["tyre_load"][k] = f if f > 0.0 else 0.0


@jit
def load_forces(q, qfrc, car, cs, att):
    """The car's applied generalized forces (``qfrc``, MjData.qfrc_applied of its block): each tyre
    load up on its wheel through ``wheel_jacobian`` (N on the heave and the struts, N·m on pitch and
    roll), and each strut's force ``cs["forces"]`` on its strut (N, + = extension)."""
    v0 = car["v0"]
    heave = pitch = roll = 0.0
    for k in range(n_corners(car)):
        f = cs["tyre_load"][k]
        by_pitch, by_roll, by_strut = wheel_jacobian(q, car, k, att)
        heave += f
        pitch += by_pitch * f
        roll += by_roll * f
        qfrc[v0 + car["v_strut"][k]] = by_strut * f + cs["forces"][k]
    qfrc[v0 + car["v_heave"]] = heave
    if pitches(car):
        qfrc[v0 + car["v_pitch"]] = pitch
    if rolls(car):
        qfrc[v0 + car["v_roll"]] = roll


@jit
def shipped_force(car, k, travel, travel_velocity, body_velocity, wheel_velocity_, tyre_deflection):
    """The active force u (N) at corner k of the shipped laws (``control``): skyhook −c·ż_body,
    groundhook +c·ż_wheel, their α-blend, and LQR −K·[travel, ż_body, −deflection, ż_wheel]."""
    g, kind = car["gains"][k], car["controller"]
    if kind == SKYHOOK:
        return -g[0] * body_velocity
    if kind == GROUNDHOOK:
        return g[0] * wheel_velocity_
    if kind == HYBRID:
        return -g[2] * g[0] * body_velocity + (1 - g[2]) * g[1] * wheel_velocity_
    return -(g[0] * travel + g[1] * body_velocity - g[2] * tyre_deflection + g[3] * wheel_velocity_)


@jit
def full_car_lqr(qpos, qvel, car, cs, att):
    """The full car's LQR: every strut's demand u = −G·y from the car's measures y (``records.lqr_measures``:
    travels, tyre deflections, heave, pitch and roll rates, wheel velocities; ``control``)."""
    n = n_corners(car)
    q0, v0 = car["q0"], car["v0"]
    g = car["gain_matrix"]
    for k in range(n):
        cs["demand"][k] = 0.0
    for j in range(n):
        travel = qpos[q0 + car["q_strut"][j]]
        deflection = (cs["tyre_load"][j] - car["tyre_static"][j]) / car["tyre_k"][j]
        wheel_v = wheel_velocity(qpos, qvel, car, j, att)
        for k in range(n):
            cs["demand"][k] -= g[k, j] * travel + g[k, n + j] * deflection + g[k, 2 * n + 3 + j] * wheel_v
    rates = (qvel[v0 + car["v_heave"]], qvel[v0 + car["v_pitch"]], qvel[v0 + car["v_roll"]])
    for k in range(n):
        for r in range(3):
            cs["demand"][k] -= g[k, 2 * n + r] * rates[r]


@jit
def custom_force(car_index, corner, travel, travel_velocity, body_velocity, wheel_velocity_, tyre_deflection):
    """A user's force law: never compiled (``engine`` runs such a car on the interpreted copy, which
    binds this name to the law's ``force``)."""
    return math.nan


@jit
def strut_inputs(qpos, qvel, qacc, car, cs, ehas):
    """Before the EHAs step: an ideal actuator's force is its demand exactly; an EHA's strut gets its
    motion at the step's start and its demand into its lane (``in_*``), its force sum zeroed. (A
    passive strut has no force here: the MJCF damper acts.)"""
    if car["kind"] == KIND_IDEAL:
        for k in range(n_corners(car)):
            cs["forces"][k] = cs["demand"][k]
    elif car["kind"] == KIND_EHA:
        for k in range(n_corners(car)):
            s, l = ehas[car["eha_block"][k]]["state"], car["eha_lane"][k]
            s["in_travel"][l] = qpos[car["q0"] + car["q_strut"][k]]
            s["in_velocity"][l] = qvel[car["v0"] + car["v_strut"][k]]
            s["in_accel"][l] = qacc[car["v0"] + car["v_strut"][k]]
            s["in_demand"][l] = cs["demand"][k]
            s["force_sum"][l] = 0.0


@jit
def strut_motion(c, s, l, sub):
    """Lane ``l``'s strut velocity (m/s) and travel (m) at its EHA step ``sub`` of the physics step,
    extrapolated from MuJoCo's last strut acceleration."""
    ts = sub * c["dt"][l]
    velocity, accel = s["in_velocity"][l], s["in_accel"][l]
    return velocity + accel * ts, s["in_travel"][l] + (velocity + 0.5 * accel * ts) * ts


@jit
def block_step(c, s, sub):
    """EHA step ``sub`` of the physics step for every EHA of a block of struts (never a bench), ``c``
    and ``s`` its constants and state: ``eha_step``'s arithmetic in the same order, lane by lane.
    The drive tracks the demand plus the damper's law; the bypass orifice supplies −c_b·v itself.

    The loops over the lanes are what the compiler turns into vector instructions, four lanes at a
    time: they have no calls, and ``c`` and ``s`` are the two halves of one record
    (``records.EHA_BLOCK``), so the compiler sees that the lanes' stores cannot overlap its loads
    (with two arrays it would need a run-time overlap check, which it does not make for a loop of 8).
    A vector computes both sides of every branch, so the outer and speed loops, due at every 5th and
    2nd step at the paper's rates, run only where some lane is due."""
    lanes = c["block_lanes"][0]  # (a small fleet's block is not full: its loops stop at its last EHA)
    outer_due = speed_due = False
    for l in range(lanes):  # each drive sees its car's bus voltage now
        s["voltage_limit"][l] = s["bus_voltage"][l - c["corner"][l]]
    for l in range(lanes):
        if c["seal_coulomb"][l] != 0.0 or c["rotor_coulomb"][l] != 0.0:  # else they stay 0
            frictions(c, s, l, strut_motion(c, s, l, sub)[0])
        outer_due = outer_due or s["tick"][l] == s["next_outer"][l]
        speed_due = speed_due or s["tick"][l] == s["next_speed"][l]
    if outer_due:
        for l in range(lanes):
            velocity, travel = strut_motion(c, s, l, sub)
            outer_loop(c, s, l, s["in_demand"][l] - c["c_bypass"][l] * velocity, s["x"][2, l], travel, velocity,
                       s["friction"][l])
    if speed_due:
        for l in range(lanes):
            speed_loop(c, s, l, s["x"][1, l], s["x"][2, l])
    for l in range(lanes):
        velocity, travel = strut_motion(c, s, l, sub)
        current_loop(c, s, l, s["x"][0, l], s["x"][1, l])
        s["tick"][l] += 1
        s["force_sum"][l] += plant_step(c, s, l, travel, velocity, 0.0, False)
    for l in range(lanes):  # each car's motors' power, summed in its first lane in the corners' order
        power = s["step_power"][l] + s["inverter_power"][l]
        if c["corner"][l] == 0:
            s["bus_power"][l] = 0.0 + power
        else:
            s["bus_power"][l - c["corner"][l]] += power
    for l in range(lanes):
        if c["corner"][l] == 0:
            bus_step(c, s, l, s["bus_power"][l])


@outlined
def step_ehas(ehas):
    """Every EHA of the fleet through one physics step: each block (whole cars, one ``n_sub``) in
    ``n_sub`` EHA steps (``block_step``), each car's motors on its one bus."""
    for b in range(ehas.shape[0]):
        c, s = ehas[b]["coef"], ehas[b]["state"]
        for sub in range(c["n_sub"][0]):
            block_step(c, s, sub)


@jit
def strut_forces(car, cs, ehas):
    """An EHA car's strut forces (N) after ``step_ehas``: each rod force's mean over the physics step."""
    if car["kind"] == KIND_EHA:
        for k in range(n_corners(car)):
            total = ehas[car["eha_block"][k]]["state"]["force_sum"][car["eha_lane"][k]]
            cs["forces"][k] = total / car["n_sub"] if car["n_sub"] > 1 else total  # (x / 1 is x: skipped)


@jit
def near_end_stop(qpos, qvel, car):
    """Whether a strut is at its end stop, or within ``reach`` (s) of it at its present speed."""
    for k in range(n_corners(car)):
        if (abs(qpos[car["q0"] + car["q_strut"][k]]) + car["reach"] * abs(qvel[car["v0"] + car["v_strut"][k]])
                > car["stroke"]):
            return True
    return False


# Rows of ``aux_addr`` / ``fleet_addr``: the data arrays moved between a car's block of the fleet and
# its own model.
A_QPOS, A_QVEL, A_QACC, A_WARMSTART, A_QFRC, A_WARNING = range(6)


@jit
def move_state(memcpy, to_addr, from_addr, to_own, car, fields):
    """Copy the listed arrays of car's block between the fleet data and its own data (each array
    the car's qpos or dofs: from the block's offset in the fleet, from 0 in its own model)."""
    for f in fields:
        block = DOUBLE * (car["q0"] if f == A_QPOS else car["v0"])
        size = DOUBLE * (car["nq"] if f == A_QPOS else car["nv"])
        # int(): the interpreted run hands ctypes plain ints, not numpy's
        if to_own:
            memcpy(int(to_addr[f]), int(from_addr[f] + block), int(size))
        else:
            memcpy(int(to_addr[f] + block), int(from_addr[f]), int(size))


@outlined
def impact_steps(mj_step1, mj_step2, memcpy, own_m, own_d, own_addr, fleet_addr, qpos, qvel, qfrc, car, cs, road_z,
                 road_v, j, own_warning):
    """Integrate a car that starts near an end stop on its own model (end stops on, step dt/impact_k)
    in ``impact_k`` steps, its strut forces held and its tyres recomputed on the step's road; its
    state was moved there (``move_state``) before the fleet's integration, and goes back after."""
    own_m, own_d = int(own_m), int(own_d)
    mj_step1(own_m, own_d)
    mj_step2(own_m, own_d)
    for _ in range(car["impact_k"] - 1):
        move_state(memcpy, fleet_addr, own_addr, False, car, (A_QPOS, A_QVEL))
        att = attitude(qpos, car)
        tyre_loads(qpos, qvel, car, cs, road_z, road_v, j, att)
        load_forces(qpos, qfrc, car, cs, att)
        move_state(memcpy, own_addr, fleet_addr, True, car, (A_QFRC,))
        mj_step1(own_m, own_d)
        mj_step2(own_m, own_d)
    move_state(memcpy, fleet_addr, own_addr, False, car, (A_QPOS, A_QVEL, A_QACC, A_WARMSTART))
    memcpy(own_warning.ctypes.data, int(own_addr[A_WARNING]), int(4 * own_warning.shape[0]))


@jit
def count_step(qpos, qvel, car, cs):
    """The car's totals of every physics step (metrics.StrutTotals, CarTotals); an acceleration is
    the step's mean, its velocity change over the step."""
    heave = (qvel[car["v0"] + car["v_heave"]] - cs["heave_v0"]) * car["per_dt"]
    cs["body_accel_sq"] += heave * heave
    heave = abs(heave)
    if heave > cs["body_accel_peak"]:
        cs["body_accel_peak"] = heave
    if pitches(car):
        pitch = (qvel[car["v0"] + car["v_pitch"]] - cs["pitch_v0"]) * car["per_dt"]
        cs["pitch_accel_sq"] += pitch * pitch
    if rolls(car):
        roll = (qvel[car["v0"] + car["v_roll"]] - cs["roll_v0"]) * car["per_dt"]
        cs["roll_accel_sq"] += roll * roll
        angle = qpos[car["q0"] + car["q_roll"]]
        cs["roll_sq"] += angle * angle
    for k in range(n_corners(car)):
        x = qpos[car["q0"] + car["q_strut"][k]]
        cs["steps"][k] += 1.0
        cs["travel_sq"][k] += x * x
        x = abs(x)
        if x > cs["travel_peak"][k]:
            cs["travel_peak"][k] = x
        if x >= car["at_stop"]:
            cs["end_stop_steps"][k] += 1.0
        load = cs["tyre_load"][k]
        dyn = load - car["tyre_static"][k]
        cs["tyre_dynamic_sq"][k] += dyn * dyn
        if load <= 0.0:
            cs["liftoff_steps"][k] += 1.0


@outlined
def log_sample(qpos, qvel, car, cs, ehas, road_z, j, log, i, full_log):
    """Log column i: accelerations as the mean over the log interval (velocity change over it), the
    rest sampled now; with ``full_log`` every corner's traces, else the car's rows only."""
    interval = car["interval"]
    att = attitude(qpos, car)
    heave_v = qvel[car["v0"] + car["v_heave"]]
    log[ROW_HEAVE_ACCEL, i] = (heave_v - cs["heave_v_logged"]) / interval
    log[ROW_BODY_HEIGHT, i] = qpos[car["q0"] + car["q_heave"]]
    cs["heave_v_logged"] = heave_v
    if pitches(car):
        pitch_v = qvel[car["v0"] + car["v_pitch"]]
        log[ROW_PITCH_ACCEL, i] = (pitch_v - cs["pitch_v_logged"]) / interval
        log[ROW_PITCH, i] = qpos[car["q0"] + car["q_pitch"]]
        cs["pitch_v_logged"] = pitch_v
    if rolls(car):
        roll_v = qvel[car["v0"] + car["v_roll"]]
        log[ROW_ROLL_ACCEL, i] = (roll_v - cs["roll_v_logged"]) / interval
        log[ROW_ROLL, i] = qpos[car["q0"] + car["q_roll"]]
        cs["roll_v_logged"] = roll_v
        seat_v = point_velocity(qvel, car, car["seat_x"], car["seat_y"], att)
        log[ROW_SEAT_ACCEL, i] = (seat_v - cs["seat_v_logged"]) / interval
        cs["seat_v_logged"] = seat_v
    if not full_log:
        return
    for k in range(n_corners(car)):
        r = BODY_ROWS + CORNER_ROWS * k
        mount_v = mount_velocity(qvel, car, k, att)
        log[r + ROW_ROAD, i] = road_z[car["road"][k], j]
        log[r + ROW_TRAVEL, i] = qpos[car["q0"] + car["q_strut"][k]]
        log[r + ROW_TRAVEL_V, i] = qvel[car["v0"] + car["v_strut"][k]]
        log[r + ROW_TYRE, i] = cs["tyre_load"][k]
        log[r + ROW_WHEEL, i] = wheel_height(qpos, car, k, att)
        log[r + ROW_MOUNT_ACCEL, i] = (mount_v - cs["mount_v_logged"][k]) / interval
        cs["mount_v_logged"][k] = mount_v
        log[r + ROW_DEMAND, i] = cs["demand"][k]
        log[r + ROW_DELIVERED, i] = cs["forces"][k]
        if car["kind"] == KIND_EHA:
            block, l = ehas[car["eha_block"][k]], car["eha_lane"][k]
            c, s = block["coef"], block["state"]
            x = s["x"]
            log[r + ROW_CURRENT, i] = x[0, l]
            log[r + ROW_VOLTAGE, i] = s["voltage"][l]
            log[r + ROW_SPEED, i] = x[1, l]
            log[r + ROW_TORQUE, i] = c["torque_constant"][l] * x[0, l]
            log[r + ROW_TORQUE_LIMIT, i] = c["torque_constant"][l] * s["i_limit"][l]
            log[r + ROW_PRESSURE, i] = x[2, l]
            log[r + ROW_PUMP_FLOW, i] = c["displacement"][l] * x[1, l]
            log[r + ROW_POWER, i] = s["voltage"][l] * x[0, l]
            log[r + ROW_TEMPERATURE, i] = s["temperature"][l]
            log[r + ROW_RELIEF, i] = s["relief_flow"][l]
            log[r + ROW_AT_CURRENT, i] = s["sat_current"][l]
            log[r + ROW_AT_SPEED, i] = 1.0 if abs(x[1, l]) >= c["speed_at_limit"][l] else 0.0
            log[r + ROW_SPEED_CLAMPED, i] = s["sat_speed"][l]
            log[r + ROW_DERATED, i] = s["derated"][l]
            log[r + ROW_BUS_VOLTAGE, i] = s["voltage_limit"][l]  # the bus voltage the drive had in its last step


@jit
def position_stage_kept(positions_fixed, warnings):
    """Whether the fleet's position stage, run once (``positions_fixed``), still holds: MuJoCo's
    reset of the data for a bad position, velocity or acceleration clears it, for good."""
    return positions_fixed and warnings[WARN_BADQPOS] + warnings[WARN_BADQVEL] + warnings[WARN_BADQACC] == 0


@jit
def warning_is_cars(w, index, car):
    """Whether MuJoCo's fleet warning ``w`` concerns this car: a bad position, velocity or
    acceleration names the first bad element (``index``: a qpos or dof index of the fleet), which
    lies in one car's block; any other warning concerns the whole fleet, so every car."""
    if w == WARN_BADQPOS:
        return car["q0"] <= index < car["q0"] + car["nq"]
    if w == WARN_BADQVEL or w == WARN_BADQACC:
        return car["v0"] <= index < car["v0"] + car["nv"]
    return True


@outlined
def diverged(qacc, car, cs, warnings, warning_index, own_warning):
    """Non-finite acceleration, a MuJoCo instability warning of this car (it resets the state), or
    a strut past its end stop by far (its peak covers every step since the last check).
    ``warnings``/``warning_index``: the fleet's warning counts and each one's last index."""
    if not math.isfinite(qacc[car["v0"] + car["v_heave"]]):
        return True
    for w in range(warnings.shape[0]):
        if warnings[w] > 0 and warning_is_cars(w, warning_index[w], car):
            return True
    for w in range(own_warning.shape[0] // 2):
        if own_warning[2 * w + 1] > 0:
            return True
    for k in range(n_corners(car)):
        if cs["travel_peak"][k] > car["travel_bound"]:
            return True
    return False


@jit
def run_fleet(mj_step1, mj_step2, memcpy, mj_check_pos, mj_check_vel, mj_fwd_velocity, positions_fixed, m_ptr, d_ptr,
              qpos, qvel, qacc, qfrc, warnings, warning_index,
              fleet_addr, cars, car_state, ehas, own_model, own_data, own_addr, own_warning, road_z, road_v, step0,
              n_block, n_log, log, full_log):
    """Advance every car of the fleet ``n_block`` physics steps in lockstep; return -1, or the step
    j at which a car diverged (its ``car_state["diverged_at"]`` says which).

    Each step: the fleet's kinematics (mj_step1; where ``positions_fixed``, the fleet's position stage
    is the same at every qpos, ``vehicle.position_stage_constant``, ran once before, and the step
    makes mj_step1's other calls: the checks and the velocity stage); per car its tyres on its roads (``road_z``,
    ``road_v``: road × step, wheel k of car n on row ``cars[n]["road"][k]``), its controller at its
    rate and its struts' inputs; every EHA of the fleet, a block of lanes at a time (``step_ehas``);
    per car its strut forces; the fleet's integration (mj_step2).
    The fleet model has no end stops: a car
    that starts a step near one is integrated on its own model instead (``impact_steps``), so a
    car's numbers do not depend on the fleet it is in. Then each car's totals (counted in the next
    step's pass where no log falls), and every ``n_log`` steps its log column and checks."""
    n_cars = cars.shape[0]
    # The caller holds every array until this returns: the loop need not count references to them.
    qpos, qvel, qacc, qfrc = borrowed(qpos), borrowed(qvel), borrowed(qacc), borrowed(qfrc)
    warnings, warning_index, fleet_addr = borrowed(warnings), borrowed(warning_index), borrowed(fleet_addr)
    cars, car_state, ehas = borrowed(cars), borrowed(car_state), borrowed(ehas)
    own_model, own_data, own_addr = borrowed(own_model), borrowed(own_data), borrowed(own_addr)
    own_warning, road_z, road_v, log = borrowed(own_warning), borrowed(road_z), borrowed(road_v), borrowed(log)
    counted = True  # the step before this block, if any, ended one and was counted there
    for j in range(n_block):
        # mj_step1 computes the kinematics only: qpos and qvel are the step's start still below
        # Where the position stage ran once (``positions_fixed``), mj_step1's checks and its velocity
        # stage (its sensors and energy: the fleet has none) — until MuJoCo resets the data for a bad
        # state, which clears the position stage too: from then on, as in a fleet that pitches.
        if position_stage_kept(positions_fixed, warnings):
            mj_check_pos(m_ptr, d_ptr)
            mj_check_vel(m_ptr, d_ptr)
        if position_stage_kept(positions_fixed, warnings):  # again: the checks may have just reset the data
            mj_fwd_velocity(m_ptr, d_ptr)
        else:
            mj_step1(m_ptr, d_ptr)
        for n in range(n_cars):
            car, cs = cars[n], car_state[n]
            if not counted:  # the last step's totals: its end state is this one's start
                count_step(qpos, qvel, car, cs)
            cs["near"] = 1 if near_end_stop(qpos, qvel, car) else 0
            cs["heave_v0"] = qvel[car["v0"] + car["v_heave"]]
            cs["pitch_v0"] = qvel[car["v0"] + car["v_pitch"]] if pitches(car) else 0.0
            cs["roll_v0"] = qvel[car["v0"] + car["v_roll"]] if rolls(car) else 0.0
            att = attitude(qpos, car)
            tyre_loads(qpos, qvel, car, cs, road_z, road_v, j, att)
            if step0 + j == cs["next_control"] and car["controller"] == FULL_CAR_LQR:
                cs["next_control"] += car["n_ctrl"]
                full_car_lqr(qpos, qvel, car, cs, att)
            elif step0 + j == cs["next_control"]:  # the controller's rate
                cs["next_control"] += car["n_ctrl"]
                for k in range(n_corners(car)):
                    travel = qpos[car["q0"] + car["q_strut"][k]]
                    travel_v = qvel[car["v0"] + car["v_strut"][k]]
                    body_v = mount_velocity(qvel, car, k, att)
                    wheel_v = wheel_velocity(qpos, qvel, car, k, att)
                    deflection = (cs["tyre_load"][k] - car["tyre_static"][k]) / car["tyre_k"][k]
                    if car["controller"] == CUSTOM:
                        cs["demand"][k] = custom_force(n, k, travel, travel_v, body_v, wheel_v, deflection)
                    else:
                        cs["demand"][k] = shipped_force(car, k, travel, travel_v, body_v, wheel_v, deflection)
            strut_inputs(qpos, qvel, qacc, car, cs, ehas)
        step_ehas(ehas)
        for n in range(n_cars):
            car, cs = cars[n], car_state[n]
            strut_forces(car, cs, ehas)
            load_forces(qpos, qfrc, car, cs, attitude(qpos, car))
            if cs["near"]:
                move_state(memcpy, own_addr[n], fleet_addr, True, car, (A_QPOS, A_QVEL, A_WARMSTART, A_QFRC))
        mj_step2(m_ptr, d_ptr)
        for n in range(n_cars):
            if car_state[n]["near"]:
                impact_steps(mj_step1, mj_step2, memcpy, own_model[n], own_data[n], own_addr[n], fleet_addr, qpos,
                             qvel, qfrc, cars[n], car_state[n], road_z, road_v, j, own_warning[n])
        log_now = (j + 1) % n_log == 0
        # A step's totals are counted in the next step's pass over the cars (one pass per step, not
        # two: 3 % of the step), except where it logs, as the checks read them, or ends the block.
        counted = log_now or j == n_block - 1
        if counted:
            for n in range(n_cars):
                car, cs = cars[n], car_state[n]
                count_step(qpos, qvel, car, cs)
                if log_now:
                    log_sample(qpos, qvel, car, cs, ehas, road_z, j, log[n], (j + 1) // n_log - 1, full_log)
                    if diverged(qacc, car, cs, warnings, warning_index, own_warning[n]):
                        cs["diverged_at"] = j
                        return j
    return -1
