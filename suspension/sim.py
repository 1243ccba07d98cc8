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

from .control import LQR, Controller, design_full_car_lqr, design_lqr
from .eha import EHA, EHAParams
from .eha.model import SEAL_FRICTION_FIELDS, BusAccount, check_friction_step, check_rotor_friction
from .eha.drive import CascadeDrive
from . import engine as step_engine
from .engine import CarSetup, FleetRun
from .limits import check_bytes
from .metrics import END_STOP_FRACTION, CarTotals, MetricsAccumulator, Motor, Result, StrutTotals
from .records import CAR_TOTALS, STRUT_TOTALS
from .road import RoadProfile
from .signals import BODY_SIGNALS, CORNER_SIGNALS, SUFFIXES
from .vehicle import GRAVITY, MODELS, Fleet, VehicleParams, corners


class DivergenceError(RuntimeError):
    """The simulation left the physical range (NaN or runaway); the message says when and where."""


# A strut this far past its half-stroke, and at least the margin past its stop, has gone through
# the stop: the integration has failed. The stop's give does not scale with the stroke (MuJoCo's
# soft limit compresses by about the impact speed × its time constant: 3.3 mm over the speed bump,
# about 1 mm on a 1 mm stroke), so a short stroke needs the absolute floor; a tyre too stiff for the
# step bounces its strut 70 mm past the stop, and 1.5 × the 50 mm stroke catches it (tested).
DIVERGED_TRAVEL_FACTOR = 1.5
DIVERGED_TRAVEL_MARGIN_M = 0.01


def divergence_message(name: str, time_s: float, fleet: Fleet, k: int, own_counts: np.ndarray) -> str:
    """One line: the variant, the time of the log sample that caught it, MuJoCo's warnings (the
    fleet's, and ``own_counts`` of car k's own model), the state."""
    warned = fleet.mujoco_warnings(k, own_counts)
    mujoco_part = f"MuJoCo: {'; '.join(warned)}; " if warned else ""
    return f"{name}: simulation diverged at t = {time_s:.4f} s ({mujoco_part}{fleet.state_summary(k)})"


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


# The driver's seat on the full car, from the CG (m): ahead of it toward the front axle, on the left.
DRIVER_SEAT_M = (1.2, 0.5)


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
    road_right: RoadProfile | None = None  # the full car's right track (None: ``road`` on both)
    seat_m: tuple[float, float] = DRIVER_SEAT_M  # the full car's seat point (x, y) from the CG, m


def steps_per(name: str, rate_hz: float, dt: float) -> int:
    ratio = 1.0 / (rate_hz * dt)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6 * ratio:
        raise ValueError(f"{name} = {rate_hz:g} Hz is not an integer divisor of the physics rate {1 / dt:g} Hz")
    return n


def log_samples(duration_s: float, physics_dt: float, log_hz: float) -> int:
    """The log samples of a run of ``duration_s`` (s): it must be a whole number, at least one, of
    log intervals, else ValueError (one line). The metrics' comfort channels and the traces are
    sampled at ``log_hz``; a run that ended between samples would be cut short without a word."""
    interval = steps_per("log_hz", log_hz, physics_dt) * physics_dt
    ratio = duration_s / interval
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise ValueError(f"duration_s = {duration_s:g} s is not a whole number of log intervals "
                         f"(1/log_hz = {interval:g} s); e.g. {max(n, 1) * interval:g} s")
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
        eha_dt = physics_dt / eha_substeps(eha, physics_dt)
        CascadeDrive(eha, eha_dt, "force")
        check_rotor_friction(eha, eha_dt)


# The tyre force is explicit in the state (computed from it at each step's start): its wheel-hop
# mode is integrated stably for ω·dt < 2 and accurately (phase error below 1 %) up to about 0.5.
TYRE_STEP_LIMIT = 0.5


def check_strut_friction_step(model: str, vehicle: VehicleParams, physics_dt: float, eha: EHAParams) -> None:
    """Raise ValueError (one line) when the EHA's seal friction is too steep at rest for the physics
    step (s): the strut's force is held over a step, so the friction acts between the body and the
    wheel as an explicit damping of its slope, on their reduced mass (``FRICTION_STEP_LIMIT``)."""
    m_u = vehicle.unsprung_mass_kg
    for c in corners(model, vehicle):
        m_s = c.static_load_n / GRAVITY
        reduced = m_s * m_u / (m_s + m_u)
        check_friction_step(eha.hydraulic.seal_friction, physics_dt, reduced,
                            f"the {c.name} strut's {reduced:.3g} kg (body and wheel, reduced)", SEAL_FRICTION_FIELDS)


def check_tyre_step(model: str, vehicle: VehicleParams, physics_dt: float) -> None:
    """Raise ValueError (one line) when a tyre is too stiff or too damped for the physics step (s)."""
    m = vehicle.unsprung_mass_kg
    for c in corners(model, vehicle):
        name = "tyre_stiffness_n_per_m" if c.axle is None or getattr(vehicle, f"{c.axle}_tyre_stiffness_n_per_m") is None \
            else f"{c.axle}_tyre_stiffness_n_per_m"
        omega_dt = math.sqrt(c.tyre_n_per_m / m) * physics_dt
        if omega_dt > TYRE_STEP_LIMIT:
            k_max = m * (TYRE_STEP_LIMIT / physics_dt) ** 2
            raise ValueError(f"vehicle.{name} = {c.tyre_n_per_m:g} N/m on a {m:g} kg wheel is too stiff for "
                             f"physics_dt_s = {physics_dt:g} s: the explicit tyre needs sqrt(k/m)·dt <= "
                             f"{TYRE_STEP_LIMIT:g} (got {omega_dt:.3g}); allowed: k <= {k_max:.3g} N/m, or a smaller step")
    damping_dt = vehicle.tyre_damping_n_s_per_m / m * physics_dt
    if damping_dt > TYRE_STEP_LIMIT:
        raise ValueError(f"vehicle.tyre_damping_n_s_per_m = {vehicle.tyre_damping_n_s_per_m:g} N·s/m on a {m:g} kg "
                         f"wheel is too high for physics_dt_s = {physics_dt:g} s: the explicit tyre needs c·dt/m <= "
                         f"{TYRE_STEP_LIMIT:g} (got {damping_dt:.3g}); allowed: c <= "
                         f"{TYRE_STEP_LIMIT * m / physics_dt:.3g} N·s/m, or a smaller step")


def eha_for_vehicle(params: EHAParams, vehicle: VehicleParams, size_bypass: bool,
                    damping_n_s_per_m: float | None = None) -> EHAParams:
    """The strut's EHA: its stroke is the vehicle's; its bypass is sized to the passive damper
    (``damping_n_s_per_m``: the strut's, default the vehicle's common value)."""
    damping = vehicle.damping_n_s_per_m if damping_n_s_per_m is None else damping_n_s_per_m
    over: dict[str, float] = {"stroke_half_m": vehicle.stroke_half_m}
    if size_bypass and params.hydraulic.bypass_m3_per_s_pa == 0.0 and damping > 0:
        over["bypass_m3_per_s_pa"] = params.hydraulic.piston_area_m2 ** 2 / damping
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


def car_setup(cfg: SimConfig, variant: Variant) -> CarSetup:
    """The controller at each corner (LQR designed on the car's linear model: each corner's quarter
    car, or the whole full car), the fresh EHAs (the variant's parameters on each strut) and the
    step counts of one car."""
    p = cfg.vehicle
    struts = corners(cfg.model, p)
    controller = cfg.controller
    if isinstance(controller, LQR) and cfg.model == "full_car":
        laws = (design_full_car_lqr(controller, p),) * len(struts)
    elif isinstance(controller, LQR):
        laws = tuple(design_lqr(controller, p.sprung_mass_kg, p.unsprung_mass_kg, c.spring_n_per_m,
                                c.damping_n_s_per_m, c.tyre_n_per_m) for c in struts)
    else:
        laws = (controller,) * len(struts)
    ehas: tuple = ()
    c_bypass, n_sub = (0.0,) * len(struts), 1
    if variant.kind == "eha":
        params = [eha_for_vehicle(variant.eha, p, cfg.size_bypass_to_damper, c.damping_n_s_per_m) for c in struts]
        n_sub = eha_substeps(params[0], cfg.physics_dt)
        ehas = tuple(EHA(e, cfg.physics_dt / n_sub, mode="force") for e in params)
        c_bypass = tuple(e.hydraulic.piston_area_m2 ** 2 / e.hydraulic.bypass_m3_per_s_pa
                         if e.hydraulic.bypass_m3_per_s_pa > 0 else 0.0 for e in params)
    return CarSetup(variant.kind, laws, steps_per("controller_hz", cfg.controller_hz, cfg.physics_dt), ehas,
                    n_sub, c_bypass, cfg.seat_m)


def simulate(cfg: SimConfig, variant: Variant, *, keep_traces: bool = True, engine: str = "auto",
             on_block: Callable[[int, np.ndarray, dict[str, np.ndarray]], None] | None = None) -> Result:
    """Run one variant. The result holds the metrics, accumulated as the run goes, and — with
    ``keep_traces`` — time (s) and named signals at ``log_hz``, SI units. ``on_block(first, time,
    signals)`` receives the traces as the run goes, a simulated second at a time (samples ``first``
    …; the arrays are reused afterwards), so a consumer such as a recording needs no ``keep_traces``.

    ``engine``: ``"compiled"`` (``step`` compiled by numba), ``"python"`` (the same source
    interpreted: same numbers bit for bit, about 60× slower) or ``"auto"`` (compiled when numba
    is installed and the controller is a shipped one; a user's force law runs interpreted, with
    the reason in ``info["engine_note"]`` and a warning)."""
    return simulate_fleet([cfg], [variant], keep_traces=keep_traces, engine=engine, on_block=on_block,
                          full_log=True)[0]


def fleet_key(cfg: SimConfig) -> tuple:
    """What the cars of one fleet must share: model, physics step, duration, log rate, impact sub-steps."""
    return cfg.model, cfg.physics_dt, cfg.duration_s, cfg.log_hz, cfg.impact_substeps


def simulate_fleet(cfgs: list[SimConfig], variants: list[Variant], *, keep_traces: bool = False,
                   engine: str = "auto", on_block=None, full_log: bool = False) -> list[Result]:
    """Run N cars in lockstep in one MuJoCo model; car k is ``cfgs[k]`` with ``variants[k]`` (its own
    vehicle, controller, actuator, road and speed; ``fleet_key`` shared). Each car's result equals
    its run alone. ``full_log`` False logs only the body rows the comfort metrics need."""
    return run_to_end(fleet_chunks(cfgs, variants, keep_traces=keep_traces, engine=engine, on_block=on_block,
                                   full_log=full_log))


def run_to_end(chunks):
    """Advance a generator of chunks (``fleet_chunks``) to its end; returns what it returns."""
    while True:
        try:
            next(chunks)
        except StopIteration as done:
            return done.value


def fleet_chunks(cfgs: list[SimConfig], variants: list[Variant], *, keep_traces: bool = False,
                 engine: str = "auto", on_block=None, full_log: bool = False):
    """``simulate_fleet`` as a generator: it yields after each chunk of the run (a simulated second
    of a fleet) the fraction of the run done, and returns the results, so that a scheduler can
    interleave fleets on a few threads (any thread may advance it, one at a time). The set-up and
    its checks run at the first ``next``."""
    if engine not in ("auto", "python", "compiled"):
        raise ValueError(f"engine must be 'auto', 'python' or 'compiled', got {engine!r}")
    if not cfgs or len(cfgs) != len(variants):
        raise ValueError(f"a fleet needs one variant per car, got {len(cfgs)} configs and {len(variants)} variants")
    if len({fleet_key(c) for c in cfgs}) != 1:
        raise ValueError("the cars of one fleet must share model, physics_dt_s, duration_s, log_hz and "
                         "impact_substeps")
    cfg = cfgs[0]
    for c, v in zip(cfgs, variants):
        check_memory(c, v, keep_traces=keep_traces)
    dt = cfg.physics_dt
    n_log = steps_per("log_hz", cfg.log_hz, dt)
    if cfg.log_hz < 1000.0:
        raise ValueError(f"log_hz must be at least 1000 Hz for the ISO 2631-1 filters, got {cfg.log_hz:g}")
    n_log_samples = log_samples(cfg.duration_s, dt, cfg.log_hz)
    setups = [car_setup(c, v) for c, v in zip(cfgs, variants)]
    functions, note = _functions(engine, [s.controller for s in setups])
    fleet = Fleet(cfg.model, [c.vehicle for c in cfgs], timestep=dt, strut_damping=[v.kind != "eha" for v in variants],
                  impact_substeps=cfg.impact_substeps)
    n_cars, nc = len(cfgs), len(fleet.corners)
    suffixes = list(SUFFIXES[cfg.model])
    block = max(1, int(round(cfg.log_hz)))  # metrics are fed one simulated second at a time
    # A single compiled run hands back every COMPILED_CHUNK_BLOCKS seconds (fewer waits for the GIL
    # while a recording's sender runs); a fleet every second, so its road and log arrays stay small.
    chunk = block * (COMPILED_CHUNK_BLOCKS if n_cars == 1 and functions is step_engine.compiled() else 1)
    # Each wheel's road (its track's) and how far behind the front axle it runs (m); wheels on the
    # same road at the same speed and offset read one row of the chunk's road arrays (the cars of a
    # sweep often share a road).
    rows: dict[tuple, int] = {}
    row_roads: list[tuple] = []  # (road, speed m/s, offset m) of each row
    road_rows: list[list[int]] = []
    for k, c in enumerate(cfgs):
        road_rows.append([])
        for strut in fleet.corners_of(k):
            road = c.road_right if strut.track == "right" and c.road_right is not None else c.road
            wheel = (road, c.speed_m_s, c.vehicle.wheelbase_m if strut.axle == "rear" else 0.0)
            key = (id(road), *wheel[1:])
            if key not in rows:
                rows[key] = len(row_roads)
                row_roads.append(wheel)
            road_rows[-1].append(rows[key])
    check_bytes(8 * chunk * (2 * n_log * len(row_roads) + n_cars * (len(BODY_SIGNALS) + len(CORNER_SIGNALS) * nc)),
                f"a fleet of {n_cars} cars at physics_dt_s = {dt:g} s", "run fewer cars at once")
    run = FleetRun(functions, fleet, setups, road_rows=road_rows, n_log=n_log, chunk_samples=chunk, full_log=full_log,
                   travel_bound_factor=DIVERGED_TRAVEL_FACTOR, travel_bound_margin_m=DIVERGED_TRAVEL_MARGIN_M,
                   end_stop_fraction=END_STOP_FRACTION)
    accumulators = [MetricsAccumulator(cfg.log_hz) for _ in range(n_cars)]
    kept: list[list[dict[str, np.ndarray]]] = [[] for _ in range(n_cars)]
    # Metrics only (a sweep's cars): every car's comfort channels in one compiled call per block.
    bank = None if keep_traces or on_block or full_log else run.comfort_bank(accumulators, cfg.model)
    bar = progress_bar(cfg.progress, n_log_samples * n_log, variants[0].name)
    step0 = 0
    for chunk0 in range(0, n_log_samples, chunk):
        m_chunk = min(chunk, n_log_samples - chunk0)
        n_chunk = m_chunk * n_log
        # Each road row for this chunk: its track's, the rear wheels the wheelbase behind.
        t_chunk = (step0 + np.arange(n_chunk)) * dt
        road_z = np.zeros((len(row_roads), n_chunk))
        road_v = np.zeros((len(row_roads), n_chunk))
        for row, (road, speed, offset) in enumerate(row_roads):
            road_z[row], road_v[row] = road.sample(t_chunk, speed, offset_m=offset)
        stop = run.run(road_z, road_v, step0, n_chunk)
        if stop >= 0:
            k = run.diverged_car()
            raise DivergenceError(divergence_message(variants[k].name, (step0 + stop + 1) * dt, fleet, k,
                                                     run.own_warning_counts(k)))
        for sub0 in range(0, m_chunk, block):
            m_block = min(block, m_chunk - sub0)
            if bank is not None:
                bank.update(run.log, sub0, m_block)
                continue
            first = chunk0 + sub0
            for k in range(n_cars):
                signals = whole_vehicle_signals(run.signals(k, sub0, m_block, suffixes, variants[k].kind == "eha"),
                                                cfg.model)
                accumulators[k].update(signals)
                signals["body_accel_wk"] = accumulators[k].body.last_weighted
                if keep_traces:
                    kept[k].append({name: v.copy() for name, v in signals.items()})
                if on_block is not None:
                    on_block(first, (first + np.arange(m_block) + 1) * n_log * dt, signals)
        step0 += n_chunk
        if bar is not None:
            bar.update(n_chunk)
        yield (chunk0 + m_chunk) / n_log_samples
    if bar is not None:
        bar.close()
    run.write_back()
    duration = n_log_samples * n_log * dt
    results = []
    for k, (c, v, setup) in enumerate(zip(cfgs, variants, setups)):
        tyre_static = fleet.tyre_static(k)
        info: dict = {"tyre_load_static_n": float(sum(tyre_static)), "stroke_half_m": c.vehicle.stroke_half_m,
                      "physics_dt_s": dt, "duration_s": duration, "eha_substeps": setup.n_sub}
        for suffix, load in zip(suffixes, tyre_static):
            info["tyre_load_static_corner_n" + suffix] = float(load)
        info["engine"] = "compiled" if functions is step_engine.compiled() else "python"
        if note:
            info["engine_note"] = note
        ehas = setup.ehas
        if ehas:
            accounts = [e.energy.as_dict() for e in ehas]
            info["eha_energy_residual_fraction"] = max(a["residual_fraction"] for a in accounts)
            info["eha_bypass_m3_per_s_pa"] = ehas[0].params.hydraulic.bypass_m3_per_s_pa
            for key in accounts[0]:
                if key != "residual_fraction":
                    info[f"eha_energy_{key}"] = float(sum(a[key] for a in accounts))
        cs = run.state[k]
        struts = [StrutTotals(*(float(cs[f][corner]) for f in STRUT_TOTALS)) for corner in range(nc)]
        car = CarTotals(*(float(cs[f]) for f in CAR_TOTALS))
        motors = [Motor(e.duty, e.energy, e.params.motor.torque_constant_nm_per_a) for e in ehas]
        bus = BusAccount.of(ehas[0].record[0]) if ehas else None  # the car's bus, in its first EHA's record
        if bus is not None:
            info["bus_energy_residual_fraction"] = bus.residual_fraction
        metrics = accumulators[k].finish(struts, tyre_static, car, duration, motors, suffixes, bus)
        time = (np.arange(n_log_samples) + 1) * n_log * dt if keep_traces else np.zeros(0)
        traces = {name: np.concatenate([b[name] for b in kept[k]]) for name in kept[k][0]} if kept[k] else {}
        results.append(Result(time=time, signals=traces, info=info, metrics=metrics))
    return results


def _functions(engine: str, laws: list) -> tuple[object, str]:
    """The ``step`` module to run (compiled or interpreted) and a note when a law forces the latter."""
    custom = [law for law in laws if step_engine.shipped_gains(law) is None]
    note = ""
    if custom:
        note = (f"the compiled loop runs the shipped controllers only; {type(custom[0]).__name__} runs on the "
                f"interpreted loop (same source, about 60× slower)")
        if engine == "compiled":
            raise ValueError(note)
        if engine == "auto":
            warnings.warn(note, stacklevel=4)
        return step_engine.interpreted_with_laws(laws), note
    if engine == "python":
        return step_engine.interpreted(), note
    functions = step_engine.compiled()
    if functions is None:
        if engine == "compiled":
            raise RuntimeError("the compiled engine needs numba (pip install numba) and a loadable libmujoco")
        return step_engine.interpreted(), note
    return functions, note


COMPILED_CHUNK_BLOCKS = 10  # seconds of simulated time per call of a single compiled run


def whole_vehicle_signals(a: dict[str, np.ndarray], model: str) -> dict[str, np.ndarray]:
    """The logged traces plus the whole-vehicle ones: ``body_accel`` (the body's vertical
    acceleration at the CG) and, on a car of several corners, the corners' totals (tyre load, power)
    and worst values; the rows a model does not have (pitch, roll, seat) are dropped."""
    a["body_accel"] = a["heave_accel"]
    suffixes = SUFFIXES[model]
    if model != "full_car":
        for name in ("roll_accel", "roll", "seat_accel"):
            a.pop(name, None)
    if model == "quarter_car":
        for name in ("pitch_accel", "pitch"):
            a.pop(name, None)
        return a
    for name in ("tyre_load", "eha_power"):
        if name + suffixes[0] in a:
            a[name] = sum(a[name + c] for c in suffixes)
    if "suspension_travel" + suffixes[0] in a:
        a["suspension_travel"] = _absmax(*(a["suspension_travel" + c] for c in suffixes))
    for name in ("eha_torque", "eha_current", "eha_pressure", "eha_temperature", "eha_relief_flow",
                 "eha_at_current_limit", "eha_at_speed_limit", "eha_speed_reference_clamped"):
        if name + suffixes[0] in a:
            traces = [a[name + c] for c in suffixes]
            a[name] = (np.maximum.reduce(traces) if name.startswith("eha_at") or name == "eha_temperature"
                       else _absmax(*traces))
    return a


def _absmax(*traces: np.ndarray) -> np.ndarray:
    """Sample by sample, the trace of largest magnitude (the first on a tie)."""
    out = traces[0]
    for x in traces[1:]:
        out = np.where(np.abs(out) >= np.abs(x), out, x)
    return out


def progress_bar(enabled: bool, total: int, name: str, unit: str = "step"):
    """A tqdm bar on stderr when it is a terminal (and ``enabled``), else None."""
    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm  # imported only when a bar is shown

    return tqdm(total=total, desc=name, unit=unit, unit_scale=unit == "step", leave=False)

