"""Benchmark cases, each run in a fresh process so that its peak RSS is its own.

``python -m benchmarks.cases NAME DURATION_S`` prints one JSON line: wall time (s), simulated
time (s), physics steps, peak RSS (MB) and case-specific figures.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


MULTIRATE_DT_S = 1e-3  # physics step of the multirate cases: five 0.2 ms EHA steps in each
SETUP_PROBE_S = 0.01  # simulated seconds of the batch cases' second, short batch: its set-up and metrics


def _default_config(model: str, duration: float, physics_dt: float | None = None):
    from suspension import scenario as sc

    name = "iso8608_c_72kmh" if model == "quarter_car" else f"{model}_iso8608_c_72kmh"
    sets = [f"duration_s={duration}"] + ([f"physics_dt_s={physics_dt}"] if physics_dt is not None else [])
    spec, text = sc.load(name, sets)
    return spec, text, sc.build_config(spec)


def _floor_model():
    """The quarter car with a constant strut force and, on the wheel, a constant upward force equal to
    the car's weight: it rests at static equilibrium, as our runs do. (Without that support it falls
    onto its end stop and MuJoCo's constraint solver runs every step: about 1 µs more per step.)
    Returns the model, an MjData with those inputs set, and the inputs."""
    import mujoco

    from suspension.vehicle import GRAVITY, VehicleParams, build_model

    p = VehicleParams()
    model = build_model("quarter_car", p, timestep=2e-4, strut_damping=True)
    wheel = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "wheel_corner")
    xfrc = np.zeros((model.nbody, 6))
    xfrc[wheel, 2] = (p.sprung_mass_kg + p.unsprung_mass_kg) * GRAVITY
    ctrl = np.array([100.0])
    data = mujoco.MjData(model)
    data.ctrl[:] = ctrl
    data.xfrc_applied[:] = xfrc
    return model, data, ctrl, xfrc


def floor_python(duration: float) -> dict:
    """A bare Python loop of mj_step on the same quarter car at the same step, constant inputs."""
    import mujoco

    model, data, _, _ = _floor_model()
    n = int(round(duration / model.opt.timestep))
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "sim_s": duration, "steps": n, "constraints_active": int(data.nefc)}


def _mujoco_steps_alone(model, data, steps: int, threads: int = 1, positions_fixed: bool = False) -> float:
    """Wall time (s) of ``steps`` calls of ``mj_step1`` + ``mj_step2`` from a numba loop (``nogil``),
    as the compiled step calls them, and nothing else; with ``threads`` > 1, that many threads at
    once, each stepping its own copy of the data. ``positions_fixed``: mj_step1 as the step makes it
    where the position stage is the same at every qpos (``vehicle.position_stage_constant``, the
    quarter car): its checks and the velocity stage, the position stage run once before."""
    import threading

    import mujoco
    import numba

    from suspension.engine import c_calls

    mj = c_calls()

    @numba.njit(nogil=True)
    def loop(f1, f2, check_pos, check_vel, fwd_velocity, fixed, m_ptr, d_ptr, n):
        for _ in range(n):
            if fixed:
                check_pos(m_ptr, d_ptr)
                check_vel(m_ptr, d_ptr)
                fwd_velocity(m_ptr, d_ptr)
            else:
                f1(m_ptr, d_ptr)
            f2(m_ptr, d_ptr)

    calls = (mj.step1, mj.step2, mj.check_pos, mj.check_vel, mj.fwd_velocity, positions_fixed)
    copies = [data] + [mujoco.MjData(model) for _ in range(threads - 1)]
    for d in copies[1:]:
        d.xfrc_applied[:] = data.xfrc_applied
        d.qfrc_applied[:] = data.qfrc_applied
    for d in copies:
        mujoco.mj_fwdPosition(model, d)  # (where positions_fixed, the steps skip it)
    loop(*calls, model._address, data._address, 1)  # compiles; not timed
    workers = [threading.Thread(target=loop, args=(*calls, model._address, d._address, steps)) for d in copies]
    t0 = time.perf_counter()
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    return time.perf_counter() - t0


def floor_compiled(duration: float) -> dict:
    """The same model and inputs, ``mj_step1`` + ``mj_step2`` called from a numba loop as our compiled
    loop calls them, and nothing else: MuJoCo's own cost per step."""
    model, data, _, _ = _floor_model()
    n = int(round(duration / model.opt.timestep))
    wall = _mujoco_steps_alone(model, data, n)
    return {"wall_s": wall, "sim_s": duration, "steps": n, "constraints_active": int(data.nefc)}


def floor_rollout(duration: float) -> dict:
    """The same model and inputs through mujoco.rollout (C++ loop)."""
    import mujoco
    from mujoco import rollout

    model, data, ctrl, xfrc = _floor_model()
    n = int(round(duration / model.opt.timestep))
    state = np.zeros(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    spec = int(mujoco.mjtState.mjSTATE_CTRL) | int(mujoco.mjtState.mjSTATE_XFRC_APPLIED)
    control = np.concatenate([ctrl, xfrc.ravel()])[None, None, :]
    t0 = time.perf_counter()
    states, _ = rollout.rollout(model, data, state[None, :], control, control_spec=spec, nstep=n)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "sim_s": duration, "steps": n, "final_qpos": states[0, -1, 1:1 + model.nq].tolist()}


def ours(model: str, variant: str, duration: float, record: bool = False, engine: str = "auto",
         physics_dt: float | None = None) -> dict:
    """The full coupled run of the default scenario: road, controller, EHA, metrics (+ recording);
    ``physics_dt`` (s) replaces the scenario's MuJoCo step (the multirate cases).

    ``setup_s`` covers loading the scenario and, for the compiled loop, a 10 ms warm-up run that
    links the compiled step's machine code (or imports numba and loads its cached code) (``warmup_s``); ``wall_s`` is the run.
    With ``record``, the recording's child starts before the set-up, as ``suspension run --rrd``
    starts it before its own."""
    t_start = time.perf_counter()
    if record:
        from suspension.recording import RecordingWriter

        recorder = RecordingWriter()
    from suspension import scenario as sc
    from suspension.sim import simulate

    spec, text, cfg = _default_config(model, duration, physics_dt)
    v = sc.build_variant(spec, variant)
    compiled = engine in ("compiled", "auto")
    t_warm = time.perf_counter()
    if compiled:
        simulate(_default_config(model, 0.01, physics_dt)[2], v, keep_traces=False, engine="compiled")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        path, on_block = Path(d) / "bench.rrd", None
        if record:  # as `suspension run --rrd` does: the recording streams while the run goes
            recorder.begin(path, scenario_name=spec.name, scenario_text=text, model=spec.model, variants=[variant],
                           eha_variants=[variant], stroke_half_m=cfg.vehicle.stroke_half_m,
                           relief_pa=v.eha.hydraulic.relief_pressure, speed_m_s=cfg.speed_m_s,
                           wheelbase_m=cfg.vehicle.wheelbase_m, front_arm_m=cfg.vehicle.front_arm_m)

            def on_block(first, t, signals):
                recorder.block(variant, first, t, signals)
        res = simulate(cfg, v, keep_traces=False, engine=engine, on_block=on_block)
        out = {"wall_s": time.perf_counter() - t0, "setup_s": t0 - t_start, "warmup_s": t0 - t_warm,
               "engine": res.info["engine"], "sim_s": duration,
               "steps": int(round(duration / cfg.physics_dt)), "eha_substeps": res.info["eha_substeps"],
               "body_accel_rms": res.metrics["body_accel_rms"]}
        if record:
            t1 = time.perf_counter()
            recorder.end_variant(variant, res.info)
            recorder.finish({variant: res.metrics})
            out["rrd_mb"] = path.stat().st_size / 1e6
            out["record_s"] = time.perf_counter() - t1  # the wait for the file after the run
            out["wall_s"] += out["record_s"]
    return out


def peer(method: str, rtol: float, variant: str, duration: float) -> dict:
    """The usual way: one smoothed ODE of the same system through solve_ivp."""
    from suspension import scenario as sc
    from suspension.metrics import rms
    from suspension.reference import continuous_quarter_car

    spec, _, cfg = _default_config("quarter_car", duration)
    t0 = time.perf_counter()
    res, stats = continuous_quarter_car(cfg, sc.build_variant(spec, variant), method=method, rtol=rtol)
    return {"wall_s": time.perf_counter() - t0, "sim_s": duration, "body_accel_rms": rms(res["body_accel"]), **stats}


def hybrid_peer(variant: str, duration: float) -> dict:
    """solve_ivp between the discrete drive's ticks: the same discrete controller, an exact plant."""
    from suspension import scenario as sc
    from suspension.metrics import rms
    from suspension.reference import monolithic_quarter_car

    spec, _, cfg = _default_config("quarter_car", duration)
    t0 = time.perf_counter()
    res = monolithic_quarter_car(cfg, sc.build_variant(spec, variant), rtol=1e-8, atol=1e-10)
    return {"wall_s": time.perf_counter() - t0, "sim_s": duration, "body_accel_rms": rms(res["body_accel"])}


def _batch_variants(n: int) -> list:
    """The batch cases' N EHA cars: baseline designs from the paper's rotor inertia down to 46 % of it,
    peak torque 10 to 20 N·m."""
    from suspension.eha import preset
    from suspension.sim import Variant

    return [Variant(f"v{k}", "eha", preset("baseline", inertia_scale=1.0 - 0.54 * k / max(n - 1, 1),
                                           peak_torque_nm=10.0 + 10.0 * k / max(n - 1, 1))) for k in range(n)]


class _Batch:
    """The batch cases' fleet of ``_batch_variants(n)`` on the default road for ``duration``, and the
    same batch of ``SETUP_PROBE_S``, after a warm-up (one car, one log interval: linking the machine code, or numba's import and its
    cached code, which the ``ours`` cases leave out too; its wall is ``warmup_s``)."""

    def __init__(self, n: int, duration: float) -> None:
        from suspension.batch import simulate_batch

        self.simulate, self.n = simulate_batch, n
        _, _, self.cfg = _default_config("quarter_car", duration)
        _, _, self.short = _default_config("quarter_car", SETUP_PROBE_S)
        self.variants = _batch_variants(n)
        t0 = time.perf_counter()
        simulate_batch(replace(self.short, duration_s=1.0 / self.short.log_hz), self.variants[:1])
        self.warmup_s = time.perf_counter() - t0
        self.steps, self.short_steps = (int(round(c.duration_s / c.physics_dt)) for c in (self.cfg, self.short))

    def walls(self) -> tuple[float, float]:
        """The wall (s) of the whole batch, then of the same batch of ``SETUP_PROBE_S``: its set-up's
        and its metrics' fixed cost."""
        t0 = time.perf_counter()
        self.simulate(self.cfg, self.variants)
        wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        self.simulate(self.short, self.variants)
        return wall, time.perf_counter() - t0

    def stepping_us(self, wall: float, setup: float) -> float:
        """The batch's cost per car-step alone (µs): the two walls' difference over their difference in
        car-steps, timed as the floor's and the single runs' walls are."""
        return (wall - setup) / ((self.steps - self.short_steps) * self.n) * 1e6


def batch(n: int, duration: float) -> dict:
    """N baseline-to-improved EHA quarter cars stepped in lockstep as one fleet (``simulate_batch``),
    timed whole (set-up, steps, metrics) after a warm-up, and its steps alone (``us_per_step_stepping``,
    ``_Batch.stepping_us``)."""
    run = _Batch(n, duration)
    wall, setup = run.walls()
    return {"wall_s": wall, "sim_s": duration * n, "steps": run.steps * n, "vehicles": n, "warmup_s": run.warmup_s,
            "setup_s": setup, "setup_steps": run.short_steps * n, "us_per_step_stepping": run.stepping_us(wall, setup)}


PAIRED_ROUNDS = 9  # rounds of ``batch_floor_paired``; each ratio is of two walls a second or two apart


def batch_floor_paired(n: int, duration: float) -> dict:
    """The batch of ``batch`` against MuJoCo's own floor of ``fleet_floor``, timed in one process in
    ``PAIRED_ROUNDS`` rounds, each round the floor's ``duration`` and the batch's steps alone, the
    two in turn and their order swapped each round. This VM's speed drifts by 10-40 % over minutes,
    and two cases timed in fresh processes minutes apart carry that drift into their ratio; each
    round's ratio here is of walls seconds apart. Reports every round's ratio and their median, and
    the ratio of the best rounds: another process on the VM only ever adds time, so each wall's
    fastest round is the nearest to its cost alone, as ``timeit`` takes it (the batch's steps from
    its whole wall's and its short batch's fastest rounds: the least of the rounds' differences
    would pick the round whose short batch was slowed the most)."""
    fleet = _resting_fleet(n, 2e-4)
    floor_steps = int(round(duration / 2e-4))
    _mujoco_steps_alone(fleet.model, fleet.data, 1)  # compiles the floor's loop; not timed
    run = _Batch(n, duration)

    def floor_us(positions_fixed: bool = False) -> float:
        return (_mujoco_steps_alone(fleet.model, fleet.data, floor_steps, positions_fixed=positions_fixed)
                / (floor_steps * n) * 1e6)

    walls = []

    def batch_us() -> float:
        walls.append(run.walls())
        return run.stepping_us(*walls[-1])

    floors, fixed, batches = [], [], []
    t_start = time.perf_counter()
    for r in range(PAIRED_ROUNDS):
        if r % 2 == 0:
            floors.append(floor_us())
            fixed.append(floor_us(True))
            batches.append(batch_us())
        else:
            batches.append(batch_us())
            fixed.append(floor_us(True))
            floors.append(floor_us())
    ratios = [b / f for b, f in zip(batches, floors)]
    ratios_fixed = [b / f for b, f in zip(batches, fixed)]
    best_batch = run.stepping_us(*np.min(walls, axis=0))
    return {"wall_s": time.perf_counter() - t_start, "sim_s": 3.0 * duration * n * PAIRED_ROUNDS,
            "vehicles": n, "rounds": PAIRED_ROUNDS, "floor_us_per_step_rounds": floors,
            "batch_us_per_step_stepping_rounds": batches, "ratio_rounds": ratios,
            "ratio_median": float(np.median(ratios)), "ratio_best": best_batch / min(floors),
            # against MuJoCo's cost of the calls the batch makes (its cars' position stage run once)
            "positions_fixed_us_per_step_rounds": fixed, "ratio_rounds_positions_fixed": ratios_fixed,
            "ratio_median_positions_fixed": float(np.median(ratios_fixed)),
            "ratio_best_positions_fixed": best_batch / min(fixed),
            "floor_us_per_step_median": float(np.median(floors)),
            "batch_us_per_step_stepping_median": float(np.median(batches))}


def _resting_fleet(n: int, physics_dt: float):
    """N quarter cars in one model (``vehicle.Fleet``), resting at mid-stroke on a constant wheel
    force equal to their weight, given as our step gives the tyres' (generalized forces: up on the
    heave, down on the strut)."""
    from suspension.vehicle import GRAVITY, Fleet, VehicleParams

    p = VehicleParams()
    fleet = Fleet("quarter_car", [p] * n, timestep=physics_dt, strut_damping=[False] * n)
    weight = (p.sprung_mass_kg + p.unsprung_mass_kg) * GRAVITY
    for k in range(n):
        layout = fleet.layout(k)
        fleet.data.qfrc_applied[layout["v0"] + layout["v_heave"]] = weight
        fleet.data.qfrc_applied[layout["v0"] + layout["v_strut"][0]] = -weight
    return fleet


def fleet_floor(n: int, duration: float, physics_dt: float = 2e-4, threads: int = 1,
                positions_fixed: bool = False) -> dict:
    """MuJoCo's own floor for a fleet: N quarter cars at rest (``_resting_fleet``), stepped by
    ``mj_step1`` + ``mj_step2`` from a numba loop and nothing else; ``threads`` such fleets at once
    (every core busy, as in a sweep), counted together. ``positions_fixed``: the calls our step makes
    for these cars instead of ``mj_step1`` (``_mujoco_steps_alone``)."""
    fleet = _resting_fleet(n, physics_dt)
    data = fleet.data
    steps = int(round(duration / physics_dt))
    wall = _mujoco_steps_alone(fleet.model, data, steps, threads, positions_fixed)
    return {"wall_s": wall, "sim_s": duration * n * threads, "steps": steps * n * threads, "vehicles": n * threads,
            "threads": threads, "positions_fixed": positions_fixed, "constraints_active": int(data.nefc)}


def _command_wall_s(*args: str) -> float:
    """Wall time (s) of ``python -m suspension ARGS`` in a fresh process, run from the checkout."""
    import subprocess

    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "suspension", *args], check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - t0


def sweep_throughput(duration: float, physics_dt: float, workers: int | None = None) -> dict:
    """``suspension sweep throughput_256`` (256 EHA quarter cars, batched into fleets, on local
    worker threads: every core, or ``workers``), the whole command in a fresh process; the cases'
    duration is ``duration``."""
    with tempfile.TemporaryDirectory() as d:
        wall = _command_wall_s("sweep", "throughput_256", "--out", str(Path(d) / "t.parquet"),
                               "--set", f"duration_s={duration}", "--set", f"physics_dt_s={physics_dt}",
                               *(["--workers", str(workers)] if workers else []))
    return {"wall_s": wall, "sim_s": 256 * duration, "vehicles": 256, "workers": workers or os.cpu_count() or 1,
            "car_s_per_wall_s": 256 * duration / wall}


def command_run(duration: float, record: bool) -> dict:
    """``suspension run`` of the default scenario's improved variant for ``duration`` s, the whole
    command in a fresh process, with ``--rrd`` or without: what a user waits for. The recording's
    child starts before the command's own imports and set-up, so its Rerun import overlaps them."""
    with tempfile.TemporaryDirectory() as d:
        wall = _command_wall_s("run", "iso8608_c_72kmh", "--variant", "improved", "--duration", str(duration),
                               "--skip-expect", *(["--rrd", str(Path(d) / "run.rrd")] if record else []))
    return {"wall_s": wall, "sim_s": duration}


def _tiny_sweep(folder: Path) -> Path:
    """A sweep file of two cases of 10 ms (``duration`` 0.01 s each), nearly all fixed cost."""
    sweep = folder / "tiny.yaml"
    sweep.write_text(f"base: {ROOT / 'roads' / 'iso8608_c_72kmh.yaml'}\nvariants: [baseline]\n"
                     "set: {duration_s: 0.01}\naxes:\n  eha.inertia_scale: [1.0, 0.5]\n")
    return sweep


def sweep_fixed_cost(duration: float, bytecode: bool = True) -> dict:
    """The tiny sweep, the whole command in a fresh process: start-up, imports, the local workers
    and the compiled code's load — what every sweep from the command line pays before its cases.

    ``bytecode``: our package byte-compiled first, as ``pip install`` does and as any Python writes
    on the first import; without it, every source is compiled again in the command, as on a
    machine that sets ``PYTHONDONTWRITEBYTECODE`` (this one) and runs from a checkout."""
    import subprocess

    package = ROOT / "suspension"
    if bytecode:
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True, capture_output=True)
    else:
        for compiled in package.rglob("*.pyc"):
            compiled.unlink()
    with tempfile.TemporaryDirectory() as d:
        wall = _command_wall_s("sweep", str(_tiny_sweep(Path(d))), "--out", str(Path(d) / "t.parquet"))
    return {"wall_s": wall, "sim_s": 0.02}


def sweep_fixed_cost_warm(duration: float) -> dict:
    """The tiny sweep from Python (``sweep.run_sweep``) in a process that has run one before (a
    notebook, a service, a warm worker): what a sweep costs beyond its cases once the imports, the
    worker threads' code and numba's compiled step are loaded."""
    from suspension.sweep import run_sweep

    with tempfile.TemporaryDirectory() as d:
        sweep = _tiny_sweep(Path(d))
        run_sweep(sweep, Path(d) / "first.parquet", progress=False, log=lambda *a: None)
        t0 = time.perf_counter()
        run_sweep(sweep, Path(d) / "second.parquet", progress=False, log=lambda *a: None)
        wall = time.perf_counter() - t0
    return {"wall_s": wall, "sim_s": 0.02}


def dependency_floor(duration: float) -> dict:
    """What any process of ours pays besides its own work: importing the core dependencies a sweep
    needs (numpy, scipy.linalg, mujoco, pydantic's ``BaseModel``, pyyaml, pyarrow; pydantic loads its
    models' machinery only when that is first asked for), and llvmlite's native target (its set-up
    before it links the step's machine code, ``suspension.machine_code``), and an exit like our
    command line's (objects frozen, so no final garbage collections), in a fresh process (the second
    of two). numba is not among them: a process that has the step's object files never imports it."""
    import subprocess

    code = ("import gc, os, time\nt0 = time.perf_counter()\n"
            "os.environ.setdefault('MUJOCO_GL', 'disable')  # as our command line sets it: no GLFW\n"
            "import numpy, scipy.linalg, mujoco, yaml, pyarrow.parquet\nfrom pydantic import BaseModel\n"
            "t1 = time.perf_counter()\nimport llvmlite.binding as llvm\n"
            "llvm.initialize_native_target()\nllvm.initialize_native_asmprinter()\nllvm.create_lljit_compiler()\n"
            "print(t1 - t0, time.perf_counter() - t1)\n"
            "gc.freeze()  # the exit of our command line (suspension.__main__): no final collections\n")
    with tempfile.TemporaryDirectory() as d:
        script = Path(d) / "floor.py"
        script.write_text(code)
        subprocess.run([sys.executable, str(script)], check=True, capture_output=True)  # the files read once, as a command's are
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, str(script)], check=True, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    imports, llvmlite_setup = map(float, out.stdout.split())
    return {"wall_s": wall, "sim_s": 0.0, "imports_s": imports, "llvmlite_setup_s": llvmlite_setup}


CASES = {
    **{f"fleet_floor_{n}": (lambda d, n=n: fleet_floor(n, d)) for n in (1, 256)},
    "fleet_floor_256_all_cores": lambda d: fleet_floor(256, d, threads=os.cpu_count() or 1),
    # MuJoCo's cost of the calls our step makes for these cars (their position stage run once)
    "fleet_floor_256_positions_fixed": lambda d: fleet_floor(256, d, positions_fixed=True),
    "fleet_floor_256_positions_fixed_all_cores": lambda d: fleet_floor(256, d, threads=os.cpu_count() or 1,
                                                                       positions_fixed=True),
    "sweep_throughput_multirate": lambda d: sweep_throughput(d, MULTIRATE_DT_S),
    "sweep_throughput_multirate_one_worker": lambda d: sweep_throughput(d, MULTIRATE_DT_S, workers=1),
    "sweep_throughput_default_step": lambda d: sweep_throughput(d, 2e-4),
    "sweep_fixed_cost": lambda d: sweep_fixed_cost(d),
    "sweep_fixed_cost_no_bytecode": lambda d: sweep_fixed_cost(d, bytecode=False),
    "sweep_fixed_cost_warm": lambda d: sweep_fixed_cost_warm(d),
    "dependency_floor": lambda d: dependency_floor(d),
    **{f"batch_{n}": (lambda d, n=n: batch(n, d)) for n in (1, 16, 256)},
    "batch_floor_paired_256": lambda d: batch_floor_paired(256, d),
    "floor_python": lambda d: floor_python(d),
    "floor_rollout": lambda d: floor_rollout(d),
    "floor_compiled": lambda d: floor_compiled(d),
    "ours_quarter_baseline": lambda d: ours("quarter_car", "baseline", d),
    "ours_quarter_improved": lambda d: ours("quarter_car", "improved", d),
    "ours_half_baseline": lambda d: ours("half_car", "baseline", d),
    "ours_half_improved": lambda d: ours("half_car", "improved", d),
    "ours_full_improved": lambda d: ours("full_car", "improved", d),
    "ours_quarter_passive": lambda d: ours("quarter_car", "passive", d),
    "ours_multirate_quarter_improved": lambda d: ours("quarter_car", "improved", d, physics_dt=MULTIRATE_DT_S),
    "ours_multirate_half_improved": lambda d: ours("half_car", "improved", d, physics_dt=MULTIRATE_DT_S),
    "ours_python_quarter_improved": lambda d: ours("quarter_car", "improved", d, engine="python"),
    "ours_python_half_improved": lambda d: ours("half_car", "improved", d, engine="python"),
    "recording_quarter_improved": lambda d: ours("quarter_car", "improved", d, record=True),
    # the recording's twin in the benchmark's rounds (the same run as ``ours_quarter_improved``)
    "ours_quarter_improved_unrecorded": lambda d: ours("quarter_car", "improved", d),
    "command_run": lambda d: command_run(d, record=False),
    "command_run_rrd": lambda d: command_run(d, record=True),
    "hybrid_peer_improved": lambda d: hybrid_peer("improved", d),
    **{f"peer_{m.lower()}_{r:.0e}_improved": (lambda d, m=m, r=r: peer(m, r, "improved", d))
       for m in ("LSODA", "Radau") for r in (1e-2, 1e-3, 1e-6)},
}


if __name__ == "__main__":
    name, duration = sys.argv[1], float(sys.argv[2])
    result = CASES[name](duration)
    result["peak_rss_mb"] = _rss_mb()
    print(json.dumps(result))
