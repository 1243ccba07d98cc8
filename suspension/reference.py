"""An independent reference for the coupled quarter car: one ODE, integrated by SciPy.

The vehicle (sprung and unsprung mass, preloaded spring, damper, lift-off tyre) and the EHA's
continuous equations (Eq. 2, 3, 7-9, with the bypass orifice) and its winding's heat (its
resistance rising with its temperature, ``ThermalParams``) form a single state vector
y = [z_s, ż_s, z_w, ż_w, i, ω, p, θ] (z from static equilibrium, + up; θ the winding above
ambient). The discrete parts — the suspension controller and the EHA drive — run at their own
ticks exactly as in ``sim``; between
drive ticks ``solve_ivp`` integrates the ODE with the phase voltage held, at a tight tolerance.
Used to validate the MuJoCo coupling (tests) and as the "usual way" in the benchmarks.
Relief valve and end stops are not modelled here: runs that reach them are refused.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .control import LQR, CornerState, Skyhook, design_lqr
from .eha import EHA
from .metrics import Result
from .sim import SimConfig, Variant, eha_for_vehicle, steps_per


def monolithic_quarter_car(cfg: SimConfig, variant: Variant, *, rtol: float = 1e-9, atol: float = 1e-12,
                           method: str = "RK45") -> Result:
    """Body acceleration (m/s²), suspension travel (m) and, for an EHA, the winding's temperature
    (°C) at the log rate, by one SciPy ODE; the acceleration is the mean over each log interval (its
    velocity change over it), as ours."""
    if cfg.model != "quarter_car":
        raise ValueError("the monolithic reference covers the quarter car only")
    p = cfg.vehicle
    dt = cfg.physics_dt
    n_ctrl = steps_per("controller_hz", cfg.controller_hz, dt)
    n_log = steps_per("log_hz", cfg.log_hz, dt)
    n_steps = int(round(cfg.duration_s / dt))
    ms, mu, ks, kt, ct = (p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_n_per_m, p.tyre_stiffness_n_per_m,
                          p.tyre_damping_n_s_per_m)
    g = 9.81
    static_tyre = (ms + mu) * g
    defl0 = static_tyre / kt
    controller = cfg.controller
    if isinstance(controller, LQR):
        controller = design_lqr(controller, ms, mu, ks, p.damping_n_s_per_m, kt)
    eha = None
    c_damper = p.damping_n_s_per_m
    if variant.kind == "eha":
        eha = EHA(eha_for_vehicle(variant.eha, p, cfg.size_bypass_to_damper), dt, mode="force")
        h, m = eha.params.hydraulic, eha.params.motor
        seal, rotor = _frictions(h, m)
        area, disp, cap = h.piston_area_m2, h.displacement_m3_per_rad, h.oil_capacitance
        k_flow = h.total_leakage + h.bypass_m3_per_s_pa
        c_bypass = area ** 2 / h.bypass_m3_per_s_pa
        c_damper = 0.0
        R, L, kc, ktq, J, kvm, kvp = (m.resistance_ohm, m.inductance_h, m.back_emf_v_s_per_rad,
                                      m.torque_constant_nm_per_a, m.inertia, m.viscous_nm_s_per_rad,
                                      h.piston_damping_n_s_per_m)
        th = eha.params.thermal
        alpha, r_th, c_th = th.copper_coefficient_per_k, th.resistance_k_per_w, th.capacitance_j_per_k
        p_relief = h.relief_pressure
    road = cfg.road
    speed = cfg.speed_m_s

    def rhs(t, y, u_volt, f_ideal):
        zs, vs, zw, vw = y[0], y[1], y[2], y[3]
        zr, sr = road.height_slope(speed * t)
        vr = sr * speed
        tyre = kt * (defl0 + zr - zw) + ct * (vr - vw)
        tyre = tyre if tyre > 0 else 0.0
        ext, ext_v = zs - zw, vs - vw  # strut extension and its rate
        strut = -ks * ext - c_damper * ext_v  # spring about the preload, + = extension
        dy = np.zeros_like(y)
        if eha is not None:
            i, w, pl, heat = y[4], y[5], y[6], y[7]
            r_now = R * (1.0 + alpha * heat)
            strut += area * pl - kvp * ext_v - seal(ext_v)
            dy[4] = (u_volt - r_now * i - kc * w) / L
            dy[5] = (ktq * i - kvm * w - disp * pl - rotor(w)) / J
            dy[6] = (disp * w - area * ext_v - k_flow * pl) / cap
            dy[7] = (r_now * i * i - heat / r_th) / c_th
        else:
            strut += f_ideal
        dy[0], dy[2] = vs, vw
        dy[1] = strut / ms
        dy[3] = (-strut + tyre - static_tyre) / mu  # gravity and the spring preload cancel the static load
        return dy

    y = np.zeros(8)
    n_out = n_steps // n_log
    acc, travel, winding = np.zeros(n_out), np.zeros(n_out), np.zeros(n_out)
    demand, u_volt, f_ideal = 0.0, 0.0, 0.0
    v_logged = 0.0  # the body's velocity at the last log sample
    for step in range(n_steps):
        t0 = step * dt
        zs, vs, zw, vw = y[:4]
        if step % n_ctrl == 0:
            tyre_now = kt * (defl0 + road.height(speed * t0) - zw)
            demand = controller.force(CornerState(zs - zw, vs - vw, vs, vw, (tyre_now - (ms + mu) * g) / kt))
        if eha is not None:
            u_volt = eha.drive_voltage(demand - c_bypass * (vs - vw), y[4], y[5], y[6], zs - zw, vs - vw)
        elif variant.kind == "ideal":
            f_ideal = demand
        sol = solve_ivp(rhs, (t0, t0 + dt), y, method=method, rtol=rtol, atol=atol, args=(u_volt, f_ideal))
        y = sol.y[:, -1]
        if eha is not None and abs(y[6]) > p_relief:
            raise ValueError("the reference does not model the relief valve; this run reaches it")
        if abs(y[0] - y[2]) > p.stroke_half_m:
            raise ValueError("the reference does not model the end stops; this run reaches them")
        if (step + 1) % n_log == 0 and (step + 1) // n_log <= n_out:
            k = (step + 1) // n_log - 1
            acc[k] = (y[1] - v_logged) / (n_log * dt)
            v_logged = y[1]
            travel[k] = y[0] - y[2]
            winding[k] = y[7] + (eha.params.thermal.ambient_c if eha is not None else 0.0)
        if not math.isfinite(y[1]):
            raise ValueError(f"reference diverged at t = {t0:.4f} s")
    time = (np.arange(n_out) + 1) * n_log * dt
    signals = {"body_accel": acc, "suspension_travel": travel}
    if eha is not None:
        signals["winding_temperature"] = winding
    return Result(time=time, signals=signals, info={})


def _dry_friction(f_c: float, breakaway_ratio: float, v_brk: float, v: float) -> float:
    """Simscape's Translational (Rotational) Friction without its viscous part (K_vp, K_vm), + for
    v > 0: √(2e)(F_brk − F_C)·exp(−(v/v_St)²)·v/v_St + F_C·tanh(v/v_Coul), v_St = √2·v_brk,
    v_Coul = v_brk/10 (written here from its definition, apart from ``step``)."""
    f_brk = breakaway_ratio * f_c
    v_st = math.sqrt(2.0) * v_brk
    return (math.sqrt(2.0 * math.e) * (f_brk - f_c) * math.exp(-(v / v_st) ** 2) * v / v_st
            + f_c * math.tanh(v / (v_brk / 10.0)))


def _frictions(h, m):
    """The seals' friction (N) over the piston's velocity and the rotor's (N·m) over its speed."""
    return (lambda v: _dry_friction(h.seal_coulomb_friction_n, h.seal_breakaway_ratio,
                                    h.seal_breakaway_velocity_m_s, v),
            lambda w: _dry_friction(m.rotor_coulomb_friction_nm, m.rotor_breakaway_ratio,
                                    m.rotor_breakaway_velocity_rad_s, w))


def _smooth_clamp(x: float, limit: float) -> float:
    """clamp(x, ±limit) with its corners rounded over ±2 % of the limit (C∞, slope 1 inside)."""
    w = SMOOTH_CORNER * limit
    return 0.5 * (math.sqrt((x + limit) ** 2 + w * w) - math.sqrt((x - limit) ** 2 + w * w))


def _smooth_min(a: float, b: float, width: float) -> float:
    return 0.5 * (a + b - math.sqrt((a - b) ** 2 + width * width))


SMOOTH_CORNER = 0.02  # rounding of every limit in the continuous peer, as a fraction of the limit


def continuous_quarter_car(cfg: SimConfig, variant: Variant, *, method: str = "LSODA", rtol: float = 1e-6,
                           atol: float | None = None) -> tuple[Result, dict[str, float]]:
    """The usual way: the quarter car, the EHA and a *continuous* skyhook + cascade drive as one ODE,
    integrated end to end by ``solve_ivp``.

    An adaptive solver cannot step through hard clamps, so every limit (pressure reference, speed,
    current, power, voltage) has its corners rounded over ±2 % and the PI integrators use
    back-calculation anti-windup. The inertia feed-forward takes the speed reference's rate from a
    first-order filter with the outer loop's period, as the discrete drive's backward difference
    does. Returns the body-acceleration trace at
    the log rate and the solver's statistics (``nfev``, ``njev``, ``status``).
    """
    if cfg.model != "quarter_car" or variant.kind != "eha":
        raise ValueError("the continuous peer covers the EHA quarter car")
    if not isinstance(cfg.controller, Skyhook):
        raise ValueError("the continuous peer implements the skyhook controller")
    p = cfg.vehicle
    ms, mu, ks, kt, ct = (p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_n_per_m, p.tyre_stiffness_n_per_m,
                          p.tyre_damping_n_s_per_m)
    static_tyre = (ms + mu) * 9.81
    defl0 = static_tyre / kt
    params = eha_for_vehicle(variant.eha, p, cfg.size_bypass_to_damper)
    drive = EHA(params, cfg.physics_dt, mode="force").drive  # the same gains and limits as the discrete drive
    h, m = params.hydraulic, params.motor
    seal, rotor = _frictions(h, m)
    area, disp, cap = h.piston_area_m2, h.displacement_m3_per_rad, h.oil_capacitance
    k_flow = h.total_leakage + h.bypass_m3_per_s_pa
    c_bypass = area ** 2 / h.bypass_m3_per_s_pa
    R, L, kc, ktq, J, kvm, kvp = (m.resistance_ohm, m.inductance_h, m.back_emf_v_s_per_rad, m.torque_constant_nm_per_a,
                                  m.inertia, m.viscous_nm_s_per_rad, h.piston_damping_n_s_per_m)
    th = params.thermal
    alpha, r_th, c_th = th.copper_coefficient_per_k, th.resistance_k_per_w, th.capacitance_j_per_k
    c_sky = cfg.controller.sky_damping_n_s_per_m
    speed = cfg.speed_m_s
    road = cfg.road
    # back-calculation time constants: one per loop, its own crossover
    t_i, t_w, t_p = 1 / (2 * math.pi * params.drive.current_bandwidth_hz), 1 / (2 * math.pi * params.drive.speed_bandwidth_hz), \
        1 / (2 * math.pi * params.drive.pressure_bandwidth_hz)
    t_rate = drive.t_outer
    ff_j = drive.ff_inertia * drive.inertia

    def rhs(t, y):
        zs, vs, zw, vw, i, w, pl, int_i, int_w, int_p, w_ref_lag, heat = y
        zr, sr = road.height_slope(speed * t)
        vr = sr * speed
        tyre = kt * (defl0 + zr - zw) + ct * (vr - vw)
        tyre = tyre if tyre > 0 else 0.0
        ext, ext_v = zs - zw, vs - vw
        # skyhook + the damper's law, tracked as a load pressure with flow feed-forward
        command = -c_sky * vs - c_bypass * ext_v
        p_ref = _smooth_clamp((command + kvp * ext_v + params.drive.seal_friction_feedforward * seal(ext_v)) / area,
                              drive.p_relief)
        e_p = p_ref - pl
        flow = area * ext_v + k_flow * p_ref + drive.kp_p * e_p + int_p
        w_unsat = flow / disp
        w_ref = _smooth_clamp(w_unsat, drive.w_max)
        w_ref_rate = (w_ref - w_ref_lag) / t_rate
        e_w = w_ref - w
        i_unsat = drive.kp_w * e_w + int_w + (ff_j * w_ref_rate + kvm * w) / ktq
        i_power = drive.p_max / (ktq * math.sqrt(w * w + 1.0))
        i_lim = _smooth_min(drive.i_max, i_power, SMOOTH_CORNER * drive.i_max)
        i_ref = _smooth_clamp(i_unsat, i_lim)
        e_i = i_ref - i
        u_unsat = drive.kp_i * e_i + int_i + kc * w
        u = _smooth_clamp(u_unsat, drive.u_max)
        strut = -ks * ext + area * pl - kvp * ext_v - seal(ext_v)
        r_now = R * (1.0 + alpha * heat)  # the winding's resistance at its temperature
        return [vs, strut / ms, vw, (-strut + tyre - static_tyre) / mu,
                (u - r_now * i - kc * w) / L, (ktq * i - kvm * w - disp * pl - rotor(w)) / J,
                (disp * w - area * ext_v - k_flow * pl) / cap,
                drive.ki_i * e_i + (u - u_unsat) / (t_i * drive.kp_i),
                drive.ki_w * e_w + (i_ref - i_unsat) / (t_w * drive.kp_w),
                drive.ki_p * e_p + (w_ref - w_unsat) * disp / t_p,
                w_ref_rate, (r_now * i * i - heat / r_th) / c_th]

    n_log = steps_per("log_hz", cfg.log_hz, cfg.physics_dt)
    n_out = int(round(cfg.duration_s / cfg.physics_dt)) // n_log
    t_eval = (np.arange(n_out) + 1) * n_log * cfg.physics_dt
    scale = np.array([1e-3, 1e-2, 1e-3, 1e-2, 1.0, 10.0, 1e5, 1.0, 1.0, 1e-5, 10.0, 1.0])
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), np.zeros(12), method=method, t_eval=t_eval, rtol=rtol,
                    atol=scale * rtol if atol is None else atol)
    if sol.status != 0:
        raise RuntimeError(f"solve_ivp({method}) failed: {sol.message}")
    acc = np.array([rhs(t, yk)[1] for t, yk in zip(sol.t, sol.y.T)])
    stats = {"nfev": int(sol.nfev), "njev": int(sol.njev), "status": int(sol.status)}
    return Result(time=sol.t, signals={"body_accel": acc, "suspension_travel": sol.y[0] - sol.y[2]}, info={}), stats
