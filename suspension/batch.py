"""N EHA quarter cars in lockstep: one MjData, one stacked (numpy) EHA, one numpy controller call.

For sweeps over actuator parameters (inertia, torque, drive gains …) on one vehicle and scenario:
the per-step Python work is paid once for all N vehicles, so the cost per vehicle-step falls with
N. Each vehicle's metrics equal those of ``sim.simulate`` for it alone (tested to 1e-9); roads may
differ per vehicle (e.g. a seed axis).
"""

from __future__ import annotations

import mujoco
import numpy as np

from .control import LQR, CornerState, design_lqr
from .eha import EHA
from .metrics import END_STOP_FRACTION, CarTotals, MetricsAccumulator, Motor, StrutTotals
from .road import RoadProfile
from .sim import DIVERGED_TRAVEL_FACTOR, DivergenceError, SimConfig, Variant, eha_for_vehicle, eha_substeps, steps_per
from .vehicle import GRAVITY, build_fleet


def simulate_batch(cfg: SimConfig, variants: list[Variant], roads: list[RoadProfile] | None = None
                   ) -> list[dict[str, float]]:
    """Metrics of each EHA variant on the quarter car of ``cfg`` (road ``roads[k]`` or ``cfg.road``)."""
    if cfg.model != "quarter_car":
        raise ValueError("batched runs cover the quarter car")
    if not variants or any(v.kind != "eha" for v in variants):
        raise ValueError("batched runs need one or more EHA variants")
    n = len(variants)
    roads = roads or [cfg.road] * n
    if len(roads) != n:
        raise ValueError(f"{n} variants need {n} roads, got {len(roads)}")
    dt = cfg.physics_dt
    n_ctrl = steps_per("controller_hz", cfg.controller_hz, dt)
    n_log = steps_per("log_hz", cfg.log_hz, dt)
    p = cfg.vehicle
    model = build_fleet(p, n, timestep=dt, strut_damping=False)
    k_impact = cfg.impact_substeps
    fine = build_fleet(p, n, timestep=dt / k_impact, strut_damping=False) if k_impact > 1 else model
    data = mujoco.MjData(model)
    name = lambda kind, s, k: mujoco.mj_name2id(model, kind, f"v{k}_{s}")  # noqa: E731
    jnt = mujoco.mjtObj.mjOBJ_JOINT
    qz = np.array([model.jnt_qposadr[name(jnt, "body_z", k)] for k in range(n)])
    vz = np.array([model.jnt_dofadr[name(jnt, "body_z", k)] for k in range(n)])
    qs = np.array([model.jnt_qposadr[name(jnt, "strut_corner", k)] for k in range(n)])
    vs = np.array([model.jnt_dofadr[name(jnt, "strut_corner", k)] for k in range(n)])
    wheels = np.array([name(mujoco.mjtObj.mjOBJ_BODY, "wheel_corner", k) for k in range(n)])
    acts = np.array([name(mujoco.mjtObj.mjOBJ_ACTUATOR, "eha_corner", k) for k in range(n)])
    controller = cfg.controller
    if isinstance(controller, LQR):
        controller = design_lqr(controller, p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_n_per_m,
                                p.damping_n_s_per_m, p.tyre_stiffness_n_per_m)
    params = [eha_for_vehicle(v.eha, p, cfg.size_bypass_to_damper) for v in variants]
    n_sub = {eha_substeps(e, dt) for e in params}
    if len(n_sub) != 1:
        raise ValueError("batched EHA variants need one common current-loop rate")
    n_sub = n_sub.pop()
    h = dt / n_sub
    singles = [EHA(e, h, mode="force") for e in params]
    eha = EHA.stacked(singles)
    byp = np.array([e.params.hydraulic.bypass_m3_per_s_pa for e in singles])
    area = np.array([e.params.hydraulic.piston_area_m2 for e in singles])
    c_bypass = np.where(byp > 0, area ** 2 / np.where(byp > 0, byp, 1.0), 0.0)
    static = (p.sprung_mass_kg + p.unsprung_mass_kg) * GRAVITY
    defl0 = static / p.tyre_stiffness_n_per_m
    kt, ct = p.tyre_stiffness_n_per_m, p.tyre_damping_n_s_per_m
    n_samples = int(round(cfg.duration_s / dt)) // n_log
    accs = [MetricsAccumulator(cfg.log_hz) for _ in range(n)]
    block = max(1, int(round(cfg.log_hz)))
    body_accel = np.zeros((n, block))  # mean over each log interval, as in sim.simulate
    interval = n_log * dt
    last_velocity = np.zeros(n)
    at_stop = END_STOP_FRACTION * p.stroke_half_m
    # Per-step totals of each car, as metrics.StrutTotals / CarTotals fields.
    steps = travel_sq = travel_peak = end_stop = tyre_sq = liftoff = body_sq = body_peak = np.zeros(n)
    power_peak = np.full(n, -np.inf)
    demand = np.zeros(n)
    xfrc = data.xfrc_applied

    def tyres(j: int) -> np.ndarray:
        q, v = data.qpos, data.qvel
        wheel_z, wheel_v = q[qz] - q[qs], v[vz] - v[vs]
        tyre = np.maximum(kt * (defl0 + zr_all[:, j] - wheel_z) + ct * (vr_all[:, j] - wheel_v), 0.0)
        xfrc[wheels, 2] = tyre
        return tyre

    step0 = 0
    for sample0 in range(0, n_samples, block):
        m = min(block, n_samples - sample0)
        n_block = m * n_log
        t_block = (step0 + np.arange(n_block)) * dt
        road = [r.sample(t_block, cfg.speed_m_s) for r in roads]
        zr_all = np.array([z for z, _ in road])
        vr_all = np.array([v for _, v in road])
        finite = np.ones(n, bool)
        for j in range(n_block):
            # One MjData: while any car is at an end stop, the whole fleet takes the fine steps.
            near = k_impact > 1 and bool(np.any(np.abs(data.qpos[qs]) + 2.0 * dt * np.abs(data.qvel[vs])
                                                > p.stroke_half_m))
            mujoco.mj_step1(model, data)
            q, v = data.qpos, data.qvel
            travel, travel_v = q[qs], v[vs]
            body_v = v[vz]
            wheel_v = body_v - travel_v
            tyre = tyres(j)
            if (step0 + j) % n_ctrl == 0:
                demand = controller.force(CornerState(travel, travel_v, body_v, wheel_v, (tyre - static) / kt))
            travel_a = data.qacc[vs]  # the last step's, as in sim.simulate
            total = 0.0
            for sub in range(n_sub):
                ts = sub * h
                sub_v = travel_v + travel_a * ts
                total = total + eha.step(demand - c_bypass * sub_v, piston_velocity=sub_v,
                                         piston_position=travel + (travel_v + 0.5 * travel_a * ts) * ts)
                power_peak = np.maximum(power_peak, eha.step_power)  # one motor per car: its power is the car's
            data.ctrl[acts] = total / n_sub
            mujoco.mj_step2(fine if near else model, data)
            for _ in range(k_impact - 1 if near else 0):
                mujoco.mj_step1(fine, data)
                tyre = tyres(j)
                mujoco.mj_step2(fine, data)
            heave = (data.qvel[vz] - body_v) / dt  # the step's mean acceleration
            body_sq = body_sq + heave * heave
            body_peak = np.maximum(body_peak, np.abs(heave))
            x = data.qpos[qs]
            steps = steps + 1.0
            travel_sq = travel_sq + x * x
            x = np.abs(x)
            travel_peak = np.maximum(travel_peak, x)
            end_stop = end_stop + (x >= at_stop)
            dyn = tyre - static
            tyre_sq = tyre_sq + dyn * dyn
            liftoff = liftoff + (tyre <= 0.0)
            if (j + 1) % n_log == 0:
                i = (j + 1) // n_log - 1
                velocity = data.qvel[vz]
                body_accel[:, i] = (velocity - last_velocity) / interval
                last_velocity = velocity.copy()
                finite &= np.isfinite(data.qacc[vz])
        bad = ~finite | (travel_peak > DIVERGED_TRAVEL_FACTOR * p.stroke_half_m)
        if bad.any() or data.warning.number.any():
            k = int(np.argmax(bad))
            raise DivergenceError(f"{variants[k].name}: batched run diverged before t = {(step0 + n_block) * dt:.3f} s")
        for k in range(n):
            accs[k].update({"body_accel": body_accel[k, :m]})
        step0 += n_block
    out = []
    duration = n_samples * n_log * dt
    for k in range(n):
        strut = StrutTotals(steps[k], travel_sq[k], travel_peak[k], end_stop[k], tyre_sq[k], liftoff[k])
        car = CarTotals(body_sq[k], body_peak[k], 0.0, power_peak[k])
        motor = Motor(eha.duty_of(k), eha.energy_of(k), singles[k].params.motor.torque_constant_nm_per_a)
        out.append(accs[k].finish([strut], [static], car, duration, [motor]))
    return out


__all__ = ["simulate_batch"]
