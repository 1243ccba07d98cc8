"""The coupled simulation: MuJoCo vehicle + road + controller + EHA, one physics step at a time.

Each physics step: MuJoCo kinematics of the current state (mj_step1); tyre forces from the road;
the controller (at its rate) from named readouts; each strut's actuator — none (``passive``), the
exact force law (``ideal``) or the EHA model stepped with the measured strut motion; then
integration (mj_step2). Controller and logging periods must be integer multiples of the physics
step.

The EHA and its drive run at their own step, never longer than the drive's current-loop period.
A physics step that is an integer multiple n of that period (multirate) advances the EHA n times
inside it, with the strut velocity extrapolated from MuJoCo's last strut acceleration, and applies
the mean rod force over the step. With n = 1 (the default 0.2 ms step) this is the plain loop.

A step that starts at or near a strut's end stop is integrated by MuJoCo in ``impact_substeps``
fine steps (strut forces held, tyres recomputed on the step's road): the stops' contact is the one
part of the car whose error is first order in the step at 0.2 ms.
"""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .control import LQR, Controller, CornerState, design_lqr
from .eha import EHA, EHAParams
from .eha.drive import CascadeDrive
from .metrics import END_STOP_FRACTION, CarTotals, MetricsAccumulator, Motor, Result, StrutTotals
from .road import RoadProfile
from .signals import EHA_CORNER_SIGNALS, VEHICLE_CORNER_SIGNALS
from .limits import check_bytes
from .vehicle import MODELS, WHEEL_DROP_M, Vehicle, VehicleParams


class DivergenceError(RuntimeError):
    """The simulation left the physical range (NaN or runaway); the message says when and where."""


# A strut this far past its half-stroke has gone through its end stop: the integration has failed.
DIVERGED_TRAVEL_FACTOR = 1.5


def divergence_message(name: str, time_s: float, veh: Vehicle) -> str:
    """One line: the variant, the time of the log sample that caught it, MuJoCo's warnings, the state."""
    warned = veh.mujoco_warnings()
    mujoco_part = f"MuJoCo: {'; '.join(warned)}; " if warned else ""
    return f"{name}: simulation diverged at t = {time_s:.4f} s ({mujoco_part}{veh.state_summary()})"


@dataclass(frozen=True)
class Variant:
    """``kind``: passive (spring + damper), ideal (damper + demand, exactly) or eha (``eha`` params)."""

    name: str
    kind: str
    eha: EHAParams | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("passive", "ideal", "eha"):
            raise ValueError(f"variant kind must be passive, ideal or eha, got {self.kind!r}")
        if (self.kind == "eha") != (self.eha is not None):
            raise ValueError("an eha variant needs EHA parameters, and only it")


@dataclass(frozen=True)
class SimConfig:
    model: str
    vehicle: VehicleParams
    controller: Controller
    road: RoadProfile
    speed_m_s: float
    duration_s: float
    physics_dt: float = 2e-4
    controller_hz: float = 1000.0
    log_hz: float = 1000.0
    size_bypass_to_damper: bool = True  # EHA bypass orifice gives the passive damping: K_b = A²/c
    impact_substeps: int = 8  # MuJoCo steps per physics step while a strut is at an end stop; 1 = off
    progress: bool = False
    extra_signals: bool = True


def steps_per(name: str, rate_hz: float, dt: float) -> int:
    ratio = 1.0 / (rate_hz * dt)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * ratio:
        raise ValueError(f"{name} = {rate_hz:g} Hz is not an integer divisor of the physics rate {1 / dt:g} Hz")
    return n


def eha_substeps(params: EHAParams, physics_dt: float) -> int:
    """EHA steps per physics step: 1 while ``physics_dt`` (s) is at most the drive's current-loop
    period, else the integer multiple of it that ``physics_dt`` must be."""
    period = 1.0 / params.drive.current_loop_hz
    ratio = physics_dt / period
    if ratio <= 1.0 + 1e-9:
        return 1
    n = round(ratio)
    if abs(ratio - n) > 1e-6 * ratio:
        raise ValueError(f"physics_dt_s = {physics_dt:g} s must be at most, or an integer multiple of, the EHA "
                         f"drive's current-loop period {period:g} s "
                         f"(current_loop_hz = {params.drive.current_loop_hz:g})")
    return n


def check_rates(physics_dt: float, controller_hz: float, log_hz: float, eha: EHAParams | None = None) -> None:
    """Raise ValueError (one line, naming the rate) unless the rates fit the physics step (s)."""
    steps_per("controller_hz", controller_hz, physics_dt)
    steps_per("log_hz", log_hz, physics_dt)
    if eha is not None:
        CascadeDrive(eha, physics_dt / eha_substeps(eha, physics_dt), "force")


# The tyre force is explicit in the state (computed from it at each step's start): its wheel-hop
# mode is integrated stably for ω·dt < 2 and accurately (phase error below 1 %) up to about 0.5.
TYRE_STEP_LIMIT = 0.5


def check_tyre_step(vehicle: VehicleParams, physics_dt: float) -> None:
    """Raise ValueError (one line) when the tyre is too stiff or too damped for the physics step (s)."""
    m = vehicle.unsprung_mass_kg
    omega_dt = math.sqrt(vehicle.tyre_stiffness_n_per_m / m) * physics_dt
    if omega_dt > TYRE_STEP_LIMIT:
        k_max = m * (TYRE_STEP_LIMIT / physics_dt) ** 2
        raise ValueError(f"vehicle.tyre_stiffness_n_per_m = {vehicle.tyre_stiffness_n_per_m:g} N/m on a {m:g} kg "
                         f"wheel is too stiff for physics_dt_s = {physics_dt:g} s: the explicit tyre needs "
                         f"sqrt(k/m)·dt <= {TYRE_STEP_LIMIT:g} (got {omega_dt:.3g}); allowed: k <= {k_max:.3g} N/m, "
                         f"or a smaller step")
    damping_dt = vehicle.tyre_damping_n_s_per_m / m * physics_dt
    if damping_dt > TYRE_STEP_LIMIT:
        raise ValueError(f"vehicle.tyre_damping_n_s_per_m = {vehicle.tyre_damping_n_s_per_m:g} N·s/m on a {m:g} kg "
                         f"wheel is too high for physics_dt_s = {physics_dt:g} s: the explicit tyre needs c·dt/m <= "
                         f"{TYRE_STEP_LIMIT:g} (got {damping_dt:.3g}); allowed: c <= "
                         f"{TYRE_STEP_LIMIT * m / physics_dt:.3g} N·s/m, or a smaller step")


def eha_for_vehicle(params: EHAParams, vehicle: VehicleParams, size_bypass: bool) -> EHAParams:
    """The strut's EHA: its stroke is the vehicle's; its bypass is sized to the passive damper."""
    over: dict[str, float] = {"stroke_half_m": vehicle.stroke_half_m}
    if size_bypass and params.hydraulic.bypass_m3_per_s_pa == 0.0 and vehicle.damping_n_s_per_m > 0:
        over["bypass_m3_per_s_pa"] = params.hydraulic.piston_area_m2 ** 2 / vehicle.damping_n_s_per_m
    return params.with_overrides(**over)


def check_memory(cfg: SimConfig, variant: Variant, *, keep_traces: bool) -> None:
    """Refuse (MemoryBudgetError, naming the fields) a run whose arrays would exceed the budget:
    the road samples and log buffers of one chunk, and with ``keep_traces`` every trace."""
    nc = len(MODELS[cfg.model])
    n_log = steps_per("log_hz", cfg.log_hz, cfg.physics_dt)
    n_signals = 8 + (32 if variant.kind == "eha" else 12) * nc  # the log's traces, car totals included
    chunk_samples = int(round(cfg.log_hz)) * COMPILED_CHUNK_BLOCKS
    chunk_bytes = 8 * chunk_samples * (n_log * (1 + 2 * nc) + n_signals)
    check_bytes(chunk_bytes, f"physics_dt_s = {cfg.physics_dt:g} s with log_hz = {cfg.log_hz:g}",
                "use a longer physics step or a lower log_hz")
    if keep_traces:
        samples = int(round(cfg.duration_s / cfg.physics_dt)) // n_log
        check_bytes(2 * 8 * samples * n_signals + chunk_bytes,
                    f"the traces of duration_s = {cfg.duration_s:g} s at log_hz = {cfg.log_hz:g}",
                    "shorten the run or lower log_hz (or run without --rrd: the metrics need no traces)")


def simulate(cfg: SimConfig, variant: Variant, *, keep_traces: bool = True, engine: str = "auto",
             on_block: Callable[[int, np.ndarray, dict[str, np.ndarray]], None] | None = None) -> Result:
    """Run one variant. The result holds the metrics, accumulated as the run goes, and — with
    ``keep_traces`` — time (s) and named signals at ``log_hz``, SI units. ``on_block(first, time,
    signals)`` receives the traces as the run goes, a simulated second at a time (samples ``first``
    …; the arrays are reused afterwards), so a consumer such as a recording needs no ``keep_traces``.

    ``engine``: ``"python"`` (the loop below), ``"compiled"`` (the same loop in ``kernel``, same
    numbers bit for bit) or ``"auto"`` (compiled when numba is installed and the run is at least
    ``COMPILED_MIN_STEPS`` EHA steps long, so short runs do not pay numba's import)."""
    if engine not in ("auto", "python", "compiled"):
        raise ValueError(f"engine must be 'auto', 'python' or 'compiled', got {engine!r}")
    check_memory(cfg, variant, keep_traces=keep_traces)
    dt = cfg.physics_dt
    n_ctrl = steps_per("controller_hz", cfg.controller_hz, dt)
    n_log = steps_per("log_hz", cfg.log_hz, dt)
    if cfg.log_hz < 1000.0:
        raise ValueError(f"log_hz must be at least 1000 Hz for the ISO 2631-1 filters, got {cfg.log_hz:g}")
    n_steps = int(round(cfg.duration_s / dt))
    p = cfg.vehicle
    veh = Vehicle(cfg.model, p, timestep=dt, strut_damping=variant.kind != "eha", impact_substeps=cfg.impact_substeps)
    nc = len(veh.corners)
    controller = cfg.controller
    if isinstance(controller, LQR):
        controller = design_lqr(controller, p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_n_per_m,
                                p.damping_n_s_per_m, p.tyre_stiffness_n_per_m)
    ehas: list[EHA] = []
    c_bypass = 0.0
    n_sub = 1
    if variant.kind == "eha":
        eha_params = eha_for_vehicle(variant.eha, p, cfg.size_bypass_to_damper)
        n_sub = eha_substeps(eha_params, dt)
        ehas = [EHA(eha_params, dt / n_sub, mode="force") for _ in range(nc)]
        h = eha_params.hydraulic
        c_bypass = h.piston_area_m2 ** 2 / h.bypass_m3_per_s_pa if h.bypass_m3_per_s_pa > 0 else 0.0

    offsets = [0.0] if nc == 1 else [0.0, p.wheelbase_m]
    n_log_samples = n_steps // n_log
    info = {"tyre_load_static_n": float(sum(veh.tyre_static)), "stroke_half_m": p.stroke_half_m,
            "physics_dt_s": dt, "duration_s": n_log_samples * n_log * dt, "eha_substeps": n_sub}
    block = max(1, int(round(cfg.log_hz)))  # metrics are fed one simulated second at a time
    kernel = None
    if engine == "compiled" or (engine == "auto" and auto_compiles(cfg, variant)):
        kernel = _kernel()
        if kernel is None and engine == "compiled":
            raise RuntimeError("the compiled engine needs numba (pip install numba) and a loadable libmujoco")
        if kernel is not None and not kernel.compiles(controller):
            note = (f"the compiled loop runs the shipped controllers only; {type(controller).__name__} runs on the "
                    f"interpreted loop (same numbers, about 10× slower)")
            if engine == "compiled":
                raise ValueError(note)
            info["engine_note"] = note
            warnings.warn(note, stacklevel=2)
            kernel = None
    # The compiled loop hands back to the interpreter every COMPILED_CHUNK_BLOCKS seconds rather than
    # every second: fewer waits for the GIL while a recording's Rerun import runs. Memory stays flat.
    chunk = block * (COMPILED_CHUNK_BLOCKS if kernel is not None else 1)
    log = _Log(chunk, nc, variant.kind == "eha", half=nc == 2, interval_s=n_log * dt)
    for suffix, load in zip(log.suffix, veh.tyre_static):
        info["tyre_load_static_corner_n" + suffix] = float(load)
    accumulator = MetricsAccumulator(cfg.log_hz)
    struts = [StrutTotals() for _ in range(nc)]
    car = CarTotals()
    kept: list[dict[str, np.ndarray]] = []
    demand = [0.0] * nc
    forces = [0.0] * nc
    bar = progress_bar(cfg.progress, n_log_samples * n_log, variant.name)
    stroke = p.stroke_half_m
    fast = (_CompiledLoop(kernel, veh, controller, variant, ehas, n_sub, c_bypass, n_ctrl, n_log, chunk, stroke)
            if kernel is not None else None)
    info["engine"] = "compiled" if fast is not None else "python"
    step0 = 0
    for chunk0 in range(0, n_log_samples, chunk):
        m_chunk = min(chunk, n_log_samples - chunk0)
        n_chunk = m_chunk * n_log
        # The road under each wheel for this chunk (the rear wheel runs the wheelbase behind).
        t_chunk = (step0 + np.arange(n_chunk)) * dt
        road = [cfg.road.sample(t_chunk, cfg.speed_m_s, offset_m=o) for o in offsets]
        if fast is not None:
            fast.run(road, step0, n_chunk, m_chunk, log, variant.name, struts, car)
        else:
            _python_block(veh, road, step0, n_chunk, n_ctrl, n_log, controller, variant, ehas, n_sub, c_bypass,
                          demand, forces, log, stroke, struts, car)
        for sub0 in range(0, m_chunk, block):
            m_block = min(block, m_chunk - sub0)
            signals = log.signals(sub0, m_block)
            accumulator.update(signals)
            signals["body_accel_wk"] = accumulator.body.last_weighted
            if keep_traces:
                kept.append({k: v.copy() for k, v in signals.items()})
            if on_block is not None:
                first = chunk0 + sub0
                on_block(first, (first + np.arange(m_block) + 1) * n_log * dt, signals)
        step0 += n_chunk
        if bar is not None:
            bar.update(n_chunk)
    if bar is not None:
        bar.close()
    if ehas:
        info["eha_energy_residual_fraction"] = max(e.energy.residual_fraction for e in ehas)
        info["eha_bypass_m3_per_s_pa"] = ehas[0].params.hydraulic.bypass_m3_per_s_pa
        for key in ehas[0].energy.as_dict():
            if key != "residual_fraction":
                info[f"eha_energy_{key}"] = float(sum(e.energy.as_dict()[key] for e in ehas))
    motors = [Motor(e.duty, e.energy, e.params.motor.torque_constant_nm_per_a) for e in ehas]
    metrics = accumulator.finish(struts, veh.tyre_static, car, info["duration_s"], motors, log.suffix)
    time = (np.arange(n_log_samples) + 1) * n_log * dt if keep_traces else np.zeros(0)
    traces = {k: np.concatenate([b[k] for b in kept]) for k in kept[0]} if kept else {}
    return Result(time=time, signals=traces, info=info, metrics=metrics)


def _python_block(veh: Vehicle, road, step0: int, n_block: int, n_ctrl: int, n_log: int, controller, variant: Variant,
                  ehas: list[EHA], n_sub: int, c_bypass: float, demand: list[float], forces: list[float], log: "_Log",
                  stroke: float, struts: list[StrutTotals], car: CarTotals) -> None:
    """``n_block`` physics steps of the coupled loop; ``demand``, ``forces`` and the totals carry over
    (updated in place)."""
    nc = len(veh.corners)
    kt = veh.params.tyre_stiffness_n_per_m
    road_z = [z.tolist() for z, _ in road]
    road_v = [v.tolist() for _, v in road]
    h = ehas[0].dt if ehas else 0.0  # the EHA step: physics_dt / n_sub
    at_stop = END_STOP_FRACTION * stroke
    diverged_travel = DIVERGED_TRAVEL_FACTOR * stroke
    dt = veh.timestep
    for j in range(n_block):
        near = veh.near_end_stop()  # decided on the state at the step's start, as in the kernel
        heave_v, pitch_v = veh.body_velocity_at_cg(), veh.pitch_rate()
        veh.begin_step()
        zr = [road_z[k][j] for k in range(nc)]
        vr = [road_v[k][j] for k in range(nc)]
        veh.apply_tyres(zr, vr)
        if (step0 + j) % n_ctrl == 0:
            for k in range(nc):
                state = CornerState(veh.suspension_travel(k), veh.suspension_velocity(k), veh.body_velocity(k),
                                    veh.wheel_velocity(k), (veh.tyre_load[k] - veh.tyre_static[k]) / kt)
                demand[k] = controller.force(state)
        if variant.kind == "ideal":
            forces[:] = demand
        elif variant.kind == "eha":
            motion = [(veh.suspension_velocity(k), veh.suspension_travel(k), veh.suspension_acceleration(k))
                      for k in range(nc)]
            totals = [0.0] * nc
            for sub in range(n_sub):  # one pass unless multirate; then the rod force is the step's mean
                ts = sub * h
                bus = 0.0
                for k in range(nc):
                    v, x, a = motion[k]
                    vs = v + a * ts
                    # The drive tracks the damper's law plus the demand; the bypass supplies −c_b·v itself.
                    totals[k] += ehas[k].step(demand[k] - c_bypass * vs, piston_velocity=vs,
                                              piston_position=x + (v + 0.5 * a * ts) * ts)
                    bus += ehas[k].step_power
                if bus > car.power_peak:
                    car.power_peak = bus
            for k in range(nc):
                forces[k] = totals[k] / n_sub
        veh.set_strut_forces(forces)
        veh.end_step(fine=near)
        if near:
            for _ in range(veh.impact_substeps - 1):
                veh.impact_substep(zr, vr)
        heave = (veh.body_velocity_at_cg() - heave_v) / dt  # the step's mean acceleration
        car.body_accel_sq += heave * heave
        heave = abs(heave)
        if heave > car.body_accel_peak:
            car.body_accel_peak = heave
        if nc > 1:
            pitch = (veh.pitch_rate() - pitch_v) / dt
            car.pitch_accel_sq += pitch * pitch
        for k in range(nc):
            t = struts[k]
            x = veh.suspension_travel(k)
            t.steps += 1.0
            t.travel_sq += x * x
            x = abs(x)
            if x > t.travel_peak:
                t.travel_peak = x
            if x >= at_stop:
                t.end_stop_steps += 1.0
            load = veh.tyre_load[k]
            dyn = load - veh.tyre_static[k]
            t.tyre_dynamic_sq += dyn * dyn
            if load <= 0.0:
                t.liftoff_steps += 1.0
        if (j + 1) % n_log == 0:
            log.record((j + 1) // n_log - 1, veh, zr, demand, forces, ehas)
            # The peaks cover every step since the last sample; MuJoCo's warnings (and its reset of
            # an unstable state) are counted in data.warning.
            if not math.isfinite(veh.heave_acceleration()) or veh.mujoco_warnings() or any(
                    t.travel_peak > diverged_travel for t in struts):
                raise DivergenceError(divergence_message(variant.name, (step0 + j + 1) * dt, veh))


COMPILED_MIN_STEPS = 50_000  # 10 s at the default step: below this numba's import costs more than it saves
COMPILED_CHUNK_BLOCKS = 10  # seconds of simulated time per call of the compiled loop


def auto_compiles(cfg: SimConfig, variant: Variant) -> bool:
    """Whether ``engine="auto"`` takes the compiled loop: the run's EHA steps (physics steps when
    there is no EHA) reach ``COMPILED_MIN_STEPS``."""
    steps = int(round(cfg.duration_s / cfg.physics_dt))
    if variant.kind == "eha":
        steps *= eha_substeps(variant.eha, cfg.physics_dt)
    return steps >= COMPILED_MIN_STEPS


def _kernel():
    """The compiled loop's module, or None without numba or a loadable libmujoco."""
    try:
        from . import kernel
    except ImportError:
        return None
    return kernel if kernel.mujoco_steps() is not None else None


class _CompiledLoop:
    """Runs blocks of the loop above in ``kernel``; state goes back to the Python objects after each."""

    def __init__(self, kernel, veh: Vehicle, controller, variant: Variant, ehas: list[EHA], n_sub: int,
                 c_bypass: float, n_ctrl: int, n_log: int, block: int, stroke: float) -> None:
        self.kernel, self.veh, self.ehas = kernel, veh, ehas
        self.steps = kernel.mujoco_steps()
        nc = len(veh.corners)
        self.geometry = np.array(veh.layout(), np.int64)
        self.arm = np.array(veh.arm + [0.0] * (2 - nc), float)
        self.deflection0 = np.array(veh.tyre_static_deflection, float)
        self.tyre_static = np.array(veh.tyre_static, float)
        self.ctrl_kind, self.gains = kernel.controller_gains(controller)
        self.kind = kernel.VARIANT_KINDS[variant.kind]
        self.c_bypass, self.n_sub = c_bypass, n_sub
        self.n_ctrl, self.n_log, self.stroke = n_ctrl, n_log, stroke
        self.demand, self.forces = np.zeros(nc), np.zeros(nc)
        self.tyre_load = np.array(veh.tyre_load, float)
        self.buffer = np.zeros((4 + kernel.N_CORNER_ROWS * nc, block))
        self.coef = (np.array([kernel.eha_coefficients(e) for e in ehas]) if ehas
                     else np.zeros((nc, len(kernel._COEF))))

    def run(self, road, step0: int, n_block: int, m: int, log: "_Log", name: str, struts: list[StrutTotals],
            car: CarTotals) -> None:
        k, veh, d = self.kernel, self.veh, self.veh.data
        if self.ehas:
            packed = [k.pack_eha(e) for e in self.ehas]
            state = np.array([s for s, _ in packed])
            ticks = np.array([t for _, t in packed], np.int64)
        else:
            state, ticks = np.zeros((len(veh.corners), len(k._STATE))), np.zeros(len(veh.corners), np.int64)
        road_z = np.array([z for z, _ in road])
        road_v = np.array([v for _, v in road])
        p = veh.params
        strut_rows = np.array([[getattr(t, f) for f in k.STRUT_TOTALS] for t in struts])
        car_row = np.array([getattr(car, f) for f in k.CAR_TOTALS])
        velocity = np.array(log.velocity)
        stop = k.run_block(*self.steps, veh.model._address, veh.fine_model._address, d._address, d.qpos, d.qvel,
                           d.qacc, d.xfrc_applied, d.ctrl, self.geometry, self.arm, self.deflection0, self.tyre_static,
                           p.tyre_stiffness_n_per_m, p.tyre_damping_n_s_per_m, WHEEL_DROP_M, road_z, road_v, step0,
                           n_block, self.n_ctrl, self.n_log, self.ctrl_kind, self.gains, self.kind, self.n_sub,
                           veh.impact_substeps, 2.0 * veh.timestep, p.stroke_half_m, self.c_bypass, self.coef, state,
                           ticks, self.demand, self.forces, self.tyre_load, self.buffer,
                           DIVERGED_TRAVEL_FACTOR * self.stroke, d.warning.number,
                           END_STOP_FRACTION * self.stroke, log.interval_s, velocity, strut_rows, car_row,
                           veh.timestep)
        for t, row in zip(struts, strut_rows.tolist()):
            for f, value in zip(k.STRUT_TOTALS, row):
                setattr(t, f, value)
        for f, value in zip(k.CAR_TOTALS, car_row.tolist()):
            setattr(car, f, value)
        log.velocity = velocity.tolist()
        for e, s, t in zip(self.ehas, state, ticks):
            k.unpack_eha(e, s, int(t))
        veh.tyre_load = self.tyre_load.tolist()
        veh.refresh()
        buf, a = self.buffer, log.arrays
        for row, name_ in enumerate(k.BODY_SIGNALS):
            if name_ in a:
                a[name_][:m] = buf[row, :m]
        for corner, suffix in enumerate(log.suffix):
            for row, name_ in enumerate(k.CORNER_SIGNALS):
                if name_ + suffix in a:
                    a[name_ + suffix][:m] = buf[4 + k.N_CORNER_ROWS * corner + row, :m]
        if stop >= 0:
            raise DivergenceError(divergence_message(name, (step0 + stop + 1) * veh.timestep, veh))


class _Log:
    """Preallocated traces; corner signals carry a ``_front``/``_rear`` suffix on the half car.

    Accelerations are the mean over each log interval (velocity change over the interval divided by
    its length ``interval_s``): anti-aliased and exact, so comfort figures do not depend on where
    the samples fall. The other traces are point samples at the end of each interval."""

    def __init__(self, n: int, nc: int, eha: bool, half: bool, interval_s: float) -> None:
        self.n, self.nc, self.eha, self.half = n, nc, eha, half
        self.interval_s = interval_s
        # Heave velocity, pitch rate and each mount's vertical velocity at the last sample (at rest at t = 0).
        self.velocity = [0.0] * (2 + nc)
        self.suffix = ["_front", "_rear"] if half else [""]
        names = ["body_accel", "heave_accel", "body_height"]
        if half:
            names += ["pitch_accel", "pitch"]
        corner = list(VEHICLE_CORNER_SIGNALS + (EHA_CORNER_SIGNALS if eha else ()))
        self.arrays = {k: np.zeros(n) for k in names}
        for c in corner:
            for s in self.suffix:
                self.arrays[c + s] = np.zeros(n)
        self.corner_names = corner

    def record(self, i: int, veh: Vehicle, zr: list[float], demand: list[float], forces: list[float],
               ehas: list[EHA]) -> None:
        a, last, span = self.arrays, self.velocity, self.interval_s
        heave_v, pitch_v = veh.body_velocity_at_cg(), veh.pitch_rate()
        a["heave_accel"][i] = (heave_v - last[0]) / span
        a["body_height"][i] = veh.body_height()
        last[0] = heave_v
        if self.half:
            a["pitch_accel"][i] = (pitch_v - last[1]) / span
            a["pitch"][i] = veh.pitch()
            last[1] = pitch_v
        for k, s in enumerate(self.suffix):
            mount_v = veh.body_velocity(k)
            a["road_height" + s][i] = zr[k]
            a["suspension_travel" + s][i] = veh.suspension_travel(k)
            a["suspension_velocity" + s][i] = veh.suspension_velocity(k)
            a["tyre_load" + s][i] = veh.tyre_load[k]
            a["wheel_height" + s][i] = veh.wheel_height(k)
            a["body_accel_corner" + s][i] = (mount_v - last[2 + k]) / span
            last[2 + k] = mount_v
            a["force_demand" + s][i] = demand[k]
            a["force_delivered" + s][i] = forces[k]
            if self.eha:
                e = ehas[k]
                a["eha_current" + s][i] = e.current
                a["eha_voltage" + s][i] = e.voltage
                a["eha_speed" + s][i] = e.speed
                a["eha_torque" + s][i] = e.motor_torque
                a["eha_torque_limit" + s][i] = e.torque_limit
                a["eha_pressure" + s][i] = e.pressure
                a["eha_pump_flow" + s][i] = e.pump_flow
                a["eha_power" + s][i] = e.electrical_power
                a["eha_temperature" + s][i] = e.winding_temperature_c
                a["eha_relief_flow" + s][i] = e.relief_flow
                a["eha_at_current_limit" + s][i] = e.drive.saturated_current
                a["eha_at_speed_limit" + s][i] = e.at_speed_limit
                a["eha_speed_reference_clamped" + s][i] = e.drive.saturated_speed

    def signals(self, start: int, m: int) -> dict[str, np.ndarray]:
        """Samples ``start`` to ``start + m`` of every trace (views), plus the whole-vehicle signals."""
        a = {k: v[start:start + m] for k, v in self.arrays.items()}
        # The comfort signal is the body's vertical acceleration: at the CG for the half car.
        a["body_accel"] = a["heave_accel"]
        if self.half:
            # Whole-vehicle figures from the two corners: summed tyre load and power, front travel.
            for name in ("tyre_load", "eha_power"):
                if name + "_front" in a:
                    a[name] = a[name + "_front"] + a[name + "_rear"]
            a["suspension_travel"] = np.where(np.abs(a["suspension_travel_front"]) >= np.abs(a["suspension_travel_rear"]),
                                              a["suspension_travel_front"], a["suspension_travel_rear"])
            for name in ("eha_torque", "eha_current", "eha_pressure", "eha_temperature", "eha_relief_flow",
                         "eha_at_current_limit", "eha_at_speed_limit", "eha_speed_reference_clamped"):
                if name + "_front" in a:
                    pick = np.maximum if name.startswith("eha_at") or name == "eha_temperature" else _absmax
                    a[name] = pick(a[name + "_front"], a[name + "_rear"])
        return a


def _absmax(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.where(np.abs(x) >= np.abs(y), x, y)


def progress_bar(enabled: bool, total: int, name: str, unit: str = "step"):
    """A tqdm bar on stderr when it is a terminal (and ``enabled``), else None."""
    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm  # imported only when a bar is shown

    return tqdm(total=total, desc=name, unit=unit, unit_scale=unit == "step", leave=False)

