"""The coupled per-step loop compiled with numba: tyres, controller, cascade drive, EHA and the
MuJoCo step, with no interpreter in between.

It is the same arithmetic as ``sim.simulate``'s Python loop, ``Vehicle``, the controllers,
``CascadeDrive`` (force mode) and ``EHA.step`` (strut), operation for operation, so both give the
same numbers bit for bit (``tests/test_kernel.py``). MuJoCo is called through its C library
(``mj_step1``/``mj_step2`` on the raw model/data pointers); state moves between the Python objects
and the kernel's flat arrays once per call (ten simulated seconds), so everything outside the loop
— metrics, energy reports, divergence messages — is unchanged.

Importing this module needs numba (a dependency of the package); ``mujoco_steps()`` is None when
``libmujoco`` cannot be loaded. Without either, ``sim`` runs the Python loop instead. The C
functions are passed in as arguments, never baked into the compiled code, so numba's on-disk cache
stays valid across processes.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import math
import os

import numba
import numpy as np

from .eha.model import DutyAccount
from .metrics import CarTotals, StrutTotals
from .signals import BODY_SIGNALS, CORNER_SIGNALS

# Rows of the log buffer: four body signals, then CORNER_SIGNALS rows per corner (``signals``).
N_CORNER_ROWS = len(CORNER_SIGNALS)
CONTROLLER_KINDS = {"Skyhook": 0, "Groundhook": 1, "Hybrid": 2, "LQR": 3}
VARIANT_KINDS = {"passive": 0, "ideal": 1, "eha": 2}

# EHA coefficients (per corner), in this order.
_COEF = ("a00", "a01", "a02", "a10", "a11", "a12", "a20", "a21", "a22", "bu0", "bu1", "bu2", "be0", "be1", "be2",
         "R", "L", "J", "kvm", "kt", "A", "D", "C", "k_pump", "k_cyl", "k_byp", "kvp", "p_relief", "dt",
         "th_decay", "th_rth", "th_amb",
         "t_current", "t_speed", "t_outer", "kp_i", "ki_i", "kp_w", "ki_w", "kp_p", "ki_p", "ff_inertia", "ff_load",
         "d_inertia", "d_kvm", "d_kt", "kc", "i_max", "p_max", "w_max", "u_max", "d_area", "d_disp", "leak_total",
         "vp", "d_p_relief", "ratio_outer", "ratio_speed", "ratio_current", "w_at_limit")
# EHA and drive state (per corner), in this order; the energy terms end it.
_STATE = ("i", "w", "p", "voltage", "temperature", "relief_flow", "time",
          "int_i", "int_w", "int_outer", "w_ref", "w_ref_prev", "w_ref_rate", "i_ref", "i_limit", "pressure_ref",
          "sat_current", "sat_voltage", "sat_speed",
          "electrical_in", "copper_loss", "motor_viscous_loss", "pump_leakage_loss", "cylinder_leakage_loss",
          "bypass_loss", "relief_loss", "piston_damping_loss", "mechanical_work_out", "stored_final",
          "step_power", *DutyAccount.__dataclass_fields__)
_ENERGY = _STATE[_STATE.index("electrical_in"):_STATE.index("step_power")]
_DUTY = tuple(DutyAccount.__dataclass_fields__)
# Named slots of the rows added since the numbered ones above (numba folds these into constants).
W_AT_LIMIT = _COEF.index("w_at_limit")
STEP_POWER = _STATE.index("step_power")
(D_STEPS, D_CURRENT_SQ, D_CURRENT_PEAK, D_PRESSURE_PEAK, D_POWER_PEAK, D_REGENERATED, D_CURRENT_LIMIT, D_SPEED_LIMIT,
 D_SPEED_REF_CLAMPED, D_RELIEF, D_TEMPERATURE_PEAK) = (_STATE.index(n) for n in _DUTY)
# Per-corner totals of every physics step (metrics.StrutTotals) and the car's (metrics.CarTotals).
STRUT_TOTALS = tuple(StrutTotals.__dataclass_fields__)
CAR_TOTALS = tuple(CarTotals.__dataclass_fields__)
T_STEPS, T_TRAVEL_SQ, T_TRAVEL_PEAK, T_END_STOP, T_TYRE_SQ, T_LIFTOFF = range(len(STRUT_TOTALS))
C_BODY_SQ, C_BODY_PEAK, C_PITCH_SQ, C_POWER_PEAK = range(len(CAR_TOTALS))
_DRIVE_FLOATS = ("int_i", "int_w", "int_outer", "w_ref", "w_ref_prev", "w_ref_rate", "i_ref", "i_limit",
                 "pressure_ref")


@functools.lru_cache(maxsize=1)
def mujoco_steps():
    """``mj_step1`` and ``mj_step2`` of the C library the ``mujoco`` module loaded, or None (also when
    the bindings do not expose the raw ``_address`` of their structs)."""
    import mujoco

    if not (hasattr(mujoco.MjModel, "_address") and hasattr(mujoco.MjData, "_address")):
        return None
    here = os.path.dirname(mujoco.__file__)
    libs = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib"))
                  + glob.glob(os.path.join(here, "mujoco.dll")))
    if not libs:
        return None
    lib = ctypes.CDLL(libs[0])
    signature = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
    return tuple(signature(ctypes.cast(f, ctypes.c_void_p).value) for f in (lib.mj_step1, lib.mj_step2))


njit = numba.njit(cache=True, nogil=True)


@njit
def clamp(value, limit):
    return limit if value > limit else (-limit if value < -limit else value)


@njit
def eha_step(c, s, tick, command, v, x):
    """CascadeDrive.update (force mode) then EHA.step (strut); returns the rod force (N)."""
    i0, w0, p0 = s[0], s[1], s[2]
    exo = v
    # -- drive -------------------------------------------------------------------------------
    if tick % int(c[56]) == 0:  # outer (force) loop
        p_ref = clamp((command + c[54] * v) / c[51], c[55])
        s[15] = p_ref
        error = p_ref - p0
        flow = c[51] * v + c[53] * p_ref + c[39] * error + s[9]
        w_unsat = flow / c[52]
        w_ref = clamp(w_unsat, c[49])
        sat = w_ref != w_unsat
        s[18] = 1.0 if sat else 0.0
        free = not (sat and error * w_unsat > 0)
        s[9] += c[40] * error * c[34] * (1.0 if free else 0.0)
        s[11] = s[10]
        s[10] = w_ref
        s[12] = (s[10] - s[11]) / c[34]
    if tick % int(c[57]) == 0:  # speed loop
        error = s[10] - w0
        torque_ff = c[41] * c[43] * s[12] + c[42] * c[52] * p0 + c[44] * w0
        i_unsat = c[37] * error + s[8] + torque_ff / c[45]
        speed_abs = abs(w0)
        denom = c[45] * (1e-9 if 1e-9 > speed_abs else speed_abs)
        power_limit = c[48] / denom
        limit = power_limit if power_limit < c[47] else c[47]
        s[14] = limit
        i_ref = clamp(i_unsat, limit)
        sat = i_ref != i_unsat
        s[16] = 1.0 if sat else 0.0
        free = not (sat and error * i_unsat > 0)
        s[8] += c[38] * error * c[33] * (1.0 if free else 0.0)
        s[13] = i_ref
    if tick % int(c[58]) == 0:  # current loop
        error = s[13] - i0
        u_unsat = c[35] * error + s[7] + c[46] * w0
        u_new = clamp(u_unsat, c[50])
        sat = u_new != u_unsat
        s[17] = 1.0 if sat else 0.0
        free = not (sat and error * u_unsat > 0)
        s[7] += c[36] * error * c[32] * (1.0 if free else 0.0)
        s[3] = u_new
    u = s[3]
    # -- EHA: exact ZOH of the linear core, then the relief valve ------------------------------
    n0 = c[0] * i0 + c[1] * w0 + c[2] * p0 + c[9] * u + c[12] * exo
    n1 = c[3] * i0 + c[4] * w0 + c[5] * p0 + c[10] * u + c[13] * exo
    p1 = c[6] * i0 + c[7] * w0 + c[8] * p0 + c[11] * u + c[14] * exo
    p_cap = clamp(p1, c[27])
    relief_loss = 0.5 * c[22] * (p1 * p1 - p_cap * p_cap)
    s[5] = c[22] * (abs(p1) - abs(p_cap)) / c[28]
    p1 = p_cap
    i1, w1 = n0, n1
    h = 0.5 * c[28]
    pp = p0 * p0 + p1 * p1
    step_energy = h * u * (i0 + i1)
    s[19] += step_energy
    copper = h * c[15] * (i0 * i0 + i1 * i1)
    s[20] += copper
    s[21] += h * c[18] * (w0 * w0 + w1 * w1)
    s[22] += h * c[23] * pp
    s[23] += h * c[24] * pp
    s[24] += h * c[25] * pp
    s[26] += h * c[26] * (v * v + v * v)
    s[27] += h * ((c[20] * p0 - c[26] * v) * v + (c[20] * p1 - c[26] * v) * v)
    s[25] += relief_loss
    s[0], s[1], s[2] = i1, w1, p1
    s[28] = 0.5 * c[16] * i1 ** 2 + 0.5 * c[17] * w1 ** 2 + 0.5 * c[22] * p1 ** 2
    steady = c[31] + (copper / c[28]) * c[30]
    s[4] = steady + (s[4] - steady) * c[29]
    s[STEP_POWER] = step_energy / c[28]
    s[D_STEPS] += 1.0
    s[D_CURRENT_SQ] += i1 * i1
    s[D_CURRENT_PEAK] = max(s[D_CURRENT_PEAK], abs(i1))
    s[D_PRESSURE_PEAK] = max(s[D_PRESSURE_PEAK], abs(p1))
    s[D_POWER_PEAK] = max(s[D_POWER_PEAK], s[STEP_POWER])
    s[D_REGENERATED] -= min(step_energy, 0.0)
    s[D_CURRENT_LIMIT] += s[16]
    s[D_SPEED_LIMIT] += 1.0 if abs(w1) >= c[W_AT_LIMIT] else 0.0
    s[D_SPEED_REF_CLAMPED] += s[18]
    s[D_RELIEF] += 1.0 if s[5] > 0.0 else 0.0
    s[D_TEMPERATURE_PEAK] = max(s[D_TEMPERATURE_PEAK], s[4])
    s[6] += c[28]
    return c[20] * p1 - c[26] * v


@njit
def wheel_height(q, g, arm, k, wheel_drop):
    if g[2] < 0:
        return q[g[0]] - q[g[4 + 2 * k]]
    th, st = q[g[2]], q[g[4 + 2 * k]]
    return q[g[0]] - arm[k] * math.sin(th) - (wheel_drop + st) * math.cos(th) + wheel_drop


@njit
def wheel_velocity(q, v, g, arm, k, wheel_drop):
    if g[2] < 0:
        return v[g[1]] - v[g[5 + 2 * k]]
    th, w = q[g[2]], v[g[3]]
    st, sd = q[g[4 + 2 * k]], v[g[5 + 2 * k]]
    return v[g[1]] - arm[k] * math.cos(th) * w + (wheel_drop + st) * math.sin(th) * w - sd * math.cos(th)


@njit
def body_velocity(q, v, g, arm, k):
    if g[2] < 0:
        return v[g[1]]
    return v[g[1]] - arm[k] * math.cos(q[g[2]]) * v[g[3]]


@njit
def apply_tyres(qpos, qvel, xfrc, g, arm, deflection0, tyre_k, tyre_c, wheel_drop, road_z, road_v, j, tyre_load):
    for k in range(tyre_load.shape[0]):
        zw = wheel_height(qpos, g, arm, k, wheel_drop)
        vw = wheel_velocity(qpos, qvel, g, arm, k, wheel_drop)
        f = tyre_k * (deflection0[k] + road_z[k, j] - zw) + tyre_c * (road_v[k, j] - vw)
        f = f if f > 0.0 else 0.0
        tyre_load[k] = f
        xfrc[g[8 + k], 2] = f


@njit
def run_block(mj_step1, mj_step2, m_ptr, fine_ptr, d_ptr, qpos, qvel, qacc, xfrc, ctrl, g, arm, deflection0,
              tyre_static, tyre_k, tyre_c, wheel_drop, road_z, road_v, step0, n_block, n_ctrl, n_log, ctrl_kind, gains,
              kind, n_sub, impact_k, reach, stroke, c_bypass, coef, state, ticks, demand, forces, tyre_load, log,
              travel_bound, warnings, at_stop, interval, velocity, struts, car, dt):
    """Advance ``n_block`` physics steps; returns -1, or the step index j at which it diverged.

    ``impact_k`` > 1: a step starting within ``reach`` (s) of travel at present speed of a strut's
    ``stroke`` (m) is integrated on the ``fine_ptr`` model in ``impact_k`` steps. ``struts`` (rows
    of STRUT_TOTALS) and ``car`` (CAR_TOTALS) gather every step; ``velocity`` holds the heave,
    pitch and mount velocities at the last log sample, for the interval-mean accelerations."""
    nc = demand.shape[0]
    for j in range(n_block):
        near = False
        if impact_k > 1:
            for k in range(nc):
                if abs(qpos[g[4 + 2 * k]]) + reach * abs(qvel[g[5 + 2 * k]]) > stroke:
                    near = True
        heave_v0 = qvel[g[1]]
        pitch_v0 = qvel[g[3]] if g[3] >= 0 else 0.0
        mj_step1(m_ptr, d_ptr)
        apply_tyres(qpos, qvel, xfrc, g, arm, deflection0, tyre_k, tyre_c, wheel_drop, road_z, road_v, j, tyre_load)
        if (step0 + j) % n_ctrl == 0:
            for k in range(nc):
                bv = body_velocity(qpos, qvel, g, arm, k)
                wv = wheel_velocity(qpos, qvel, g, arm, k, wheel_drop)
                if ctrl_kind == 0:
                    demand[k] = -gains[0] * bv
                elif ctrl_kind == 1:
                    demand[k] = gains[0] * wv
                elif ctrl_kind == 2:
                    demand[k] = -gains[2] * gains[0] * bv + (1 - gains[2]) * gains[1] * wv
                else:
                    td = (tyre_load[k] - tyre_static[k]) / tyre_k
                    demand[k] = -(gains[0] * qpos[g[4 + 2 * k]] + gains[1] * bv - gains[2] * td + gains[3] * wv)
        if kind == 1:
            for k in range(nc):
                forces[k] = demand[k]
        elif kind == 2:
            for k in range(nc):
                forces[k] = 0.0
            for sub in range(n_sub):
                bus = 0.0
                for k in range(nc):
                    vel, x, acc = qvel[g[5 + 2 * k]], qpos[g[4 + 2 * k]], qacc[g[5 + 2 * k]]
                    ts = sub * coef[k, 28]
                    vs = vel + acc * ts
                    forces[k] += eha_step(coef[k], state[k], ticks[k], demand[k] - c_bypass * vs, vs,
                                          x + (vel + 0.5 * acc * ts) * ts)
                    ticks[k] += 1
                    bus += state[k, STEP_POWER]
                if bus > car[C_POWER_PEAK]:
                    car[C_POWER_PEAK] = bus
            for k in range(nc):
                forces[k] = forces[k] / n_sub
        for k in range(nc):
            ctrl[g[10 + k]] = forces[k]
        if near:
            mj_step2(fine_ptr, d_ptr)
            for _ in range(impact_k - 1):
                mj_step1(fine_ptr, d_ptr)
                apply_tyres(qpos, qvel, xfrc, g, arm, deflection0, tyre_k, tyre_c, wheel_drop, road_z, road_v, j,
                            tyre_load)
                mj_step2(fine_ptr, d_ptr)
        else:
            mj_step2(m_ptr, d_ptr)
        heave = (qvel[g[1]] - heave_v0) / dt  # the step's mean acceleration
        car[C_BODY_SQ] += heave * heave
        heave = abs(heave)
        if heave > car[C_BODY_PEAK]:
            car[C_BODY_PEAK] = heave
        if g[3] >= 0:
            pitch = (qvel[g[3]] - pitch_v0) / dt
            car[C_PITCH_SQ] += pitch * pitch
        for k in range(nc):
            t = struts[k]
            x = qpos[g[4 + 2 * k]]
            t[T_STEPS] += 1.0
            t[T_TRAVEL_SQ] += x * x
            x = abs(x)
            if x > t[T_TRAVEL_PEAK]:
                t[T_TRAVEL_PEAK] = x
            if x >= at_stop:
                t[T_END_STOP] += 1.0
            dyn = tyre_load[k] - tyre_static[k]
            t[T_TYRE_SQ] += dyn * dyn
            if tyre_load[k] <= 0.0:
                t[T_LIFTOFF] += 1.0
        if (j + 1) % n_log == 0:
            i = (j + 1) // n_log - 1
            th = qpos[g[2]] if g[2] >= 0 else 0.0
            heave_v = qvel[g[1]]
            pitch_v = qvel[g[3]] if g[3] >= 0 else 0.0
            log[0, i] = (heave_v - velocity[0]) / interval
            log[1, i] = qpos[g[0]]
            log[2, i] = (pitch_v - velocity[1]) / interval if g[3] >= 0 else 0.0
            log[3, i] = th
            velocity[0] = heave_v
            velocity[1] = pitch_v
            diverged = not math.isfinite(qacc[g[1]])
            for w in range(warnings.shape[0]):  # MuJoCo's own instability warnings (it resets the state)
                if warnings[w] > 0:
                    diverged = True
            for k in range(nc):
                r = 4 + N_CORNER_ROWS * k
                travel = qpos[g[4 + 2 * k]]
                mount_v = body_velocity(qpos, qvel, g, arm, k)
                log[r, i] = road_z[k, j]
                log[r + 1, i] = travel
                log[r + 2, i] = qvel[g[5 + 2 * k]]
                log[r + 3, i] = tyre_load[k]
                log[r + 4, i] = wheel_height(qpos, g, arm, k, wheel_drop)
                log[r + 5, i] = (mount_v - velocity[2 + k]) / interval
                velocity[2 + k] = mount_v
                log[r + 6, i] = demand[k]
                log[r + 7, i] = forces[k]
                if kind == 2:
                    c, s = coef[k], state[k]
                    log[r + 8, i] = s[0]
                    log[r + 9, i] = s[3]
                    log[r + 10, i] = s[1]
                    log[r + 11, i] = c[19] * s[0]
                    log[r + 12, i] = c[19] * s[14]
                    log[r + 13, i] = s[2]
                    log[r + 14, i] = c[21] * s[1]
                    log[r + 15, i] = s[3] * s[0]
                    log[r + 16, i] = s[4]
                    log[r + 17, i] = s[5]
                    log[r + 18, i] = s[16]
                    log[r + 19, i] = 1.0 if abs(s[1]) >= c[W_AT_LIMIT] else 0.0
                    log[r + 20, i] = s[18]
                if struts[k, T_TRAVEL_PEAK] > travel_bound:  # the peak covers every step since the last sample
                    diverged = True
            if diverged:
                return j
    return -1


def eha_coefficients(eha) -> np.ndarray:
    """An ``EHA``'s (strut, force mode) constant coefficients, in the order of ``_COEF``."""
    d = eha.drive
    ad, bu, be = eha._ad_rows, eha._bd_u, eha._bd_exo
    return np.array([*ad[0], *ad[1], *ad[2], *bu, *be, eha._R, eha._L, eha._J, eha._kvm, eha._kt, eha._A, eha._D,
                     eha._C, eha._k_pump, eha._k_cyl, eha._k_byp, eha._kvp, eha._p_relief, eha.dt, eha._th_decay,
                     eha._th_rth, eha._th_amb, d.t_current, d.t_speed, d.t_outer, d.kp_i, d.ki_i, d.kp_w, d.ki_w,
                     d.kp_p, d.ki_p, d.ff_inertia, d.ff_load, d.inertia, d.kvm, d.kt, d.kc, d.i_max, d.p_max, d.w_max,
                     d.u_max, d.area, d.disp, d.leak_total, d.vp, d.p_relief, d.ratio_outer, d.ratio_speed,
                     d.ratio_current, eha._w_at_limit], float)


def pack_eha(eha) -> tuple[np.ndarray, int]:
    """An ``EHA``'s state and its drive's as the kernel's state row (order of ``_STATE``) and tick."""
    d, e = eha.drive, eha.energy
    state = [*eha.state, eha.voltage, eha.winding_temperature_c, eha.relief_flow, eha.time,
             *(getattr(d, n) for n in _DRIVE_FLOATS),
             float(d.saturated_current), float(d.saturated_voltage), float(d.saturated_speed),
             *(getattr(e, n) for n in _ENERGY), eha.step_power, *(getattr(eha.duty, n) for n in _DUTY)]
    return np.array(state, float), d.tick


def unpack_eha(eha, state: np.ndarray, tick: int) -> None:
    """Write the kernel's state row back into the ``EHA`` and its drive."""
    s = state.tolist()
    d, e = eha.drive, eha.energy
    eha.state = s[0:3]
    eha.voltage, eha.winding_temperature_c, eha.relief_flow, eha.time = s[3:7]
    for n, value in zip(_DRIVE_FLOATS, s[7:16]):
        setattr(d, n, value)
    d.saturated_current, d.saturated_voltage, d.saturated_speed = (bool(v) for v in s[16:19])
    d.voltage = eha.voltage
    d.tick = tick
    for n, value in zip(_ENERGY, s[19:STEP_POWER]):
        setattr(e, n, value)
    eha.step_power = s[STEP_POWER]
    for n, value in zip(_DUTY, s[STEP_POWER + 1:]):
        setattr(eha.duty, n, value)


def compiles(controller) -> bool:
    """Whether the compiled loop runs ``controller``: one of the shipped laws, by exact class (a
    subclass may have changed ``force``)."""
    from . import control

    return type(controller) in (control.Skyhook, control.Groundhook, control.Hybrid, control.LQR)


def controller_gains(controller) -> tuple[int, np.ndarray]:
    name = type(controller).__name__
    if name == "Skyhook":
        g = [controller.sky_damping_n_s_per_m]
    elif name == "Groundhook":
        g = [controller.ground_damping_n_s_per_m]
    elif name == "Hybrid":
        g = [controller.sky_damping_n_s_per_m, controller.ground_damping_n_s_per_m, controller.alpha]
    else:
        g = list(controller.gain)
    return CONTROLLER_KINDS[name], np.array(g + [0.0] * (4 - len(g)), float)
