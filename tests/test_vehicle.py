"""The coupled vehicle: closed-form passive response, statics, half-car geometry, scenarios, ordering."""

import math

import numpy as np
import pytest

from suspension import scenario as sc
from suspension.control import Skyhook, quarter_car_matrices
from suspension.eha import preset
from suspension.metrics import rms
from suspension.road import ISO8608, RoadProfile
from suspension.sim import SimConfig, Variant, simulate
from suspension.vehicle import VehicleParams, corner_static_loads


def _config(model="quarter_car", road=None, duration=10.0, speed=20.0, **kw):
    road = road or RoadProfile([ISO8608(road_class="C", seed=1)], -10.0, speed * duration + 10)
    return SimConfig(model=model, vehicle=VehicleParams(), controller=Skyhook(), road=road, speed_m_s=speed,
                     duration_s=duration, **kw)


def test_static_equilibrium_mid_stroke_and_weight_on_tyre():
    flat = RoadProfile([], -10, 100)
    for model in ("quarter_car", "half_car"):
        r = simulate(_config(model, flat, duration=2.0), Variant("passive", "passive"))
        assert np.max(np.abs(r["suspension_travel"])) < 1e-9
        p = VehicleParams()
        expected = sum(corner_static_loads(model, p)) + len(corner_static_loads(model, p)) * p.unsprung_mass_kg * 9.81
        np.testing.assert_allclose(r["tyre_load"], expected, rtol=1e-9)


def _spectral_rms(p: VehicleParams, road: ISO8608, speed: float) -> dict[str, float]:
    """Closed-form RMS of the linear passive quarter car on an ISO 8608 road (spectral integral)."""
    a, b, e = quarter_car_matrices(p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_n_per_m,
                                   p.damping_n_s_per_m, p.tyre_stiffness_n_per_m)
    f = np.linspace(road.n_min * speed, road.n_max * speed, 40000)
    g_time = road.psd(f / speed) / speed  # displacement PSD in time, m²/Hz
    out = {"acc": 0.0, "travel": 0.0, "tyre": 0.0}
    h = np.array([np.linalg.solve(2j * np.pi * fk * np.eye(4) - a, e[:, 0]) * (2j * np.pi * fk) for fk in f])
    acc = h @ a[1]
    df = f[1] - f[0]
    out["acc"] = math.sqrt(np.sum(np.abs(acc) ** 2 * g_time) * df)
    out["travel"] = math.sqrt(np.sum(np.abs(h[:, 0]) ** 2 * g_time) * df)
    out["tyre"] = math.sqrt(np.sum(np.abs(p.tyre_stiffness_n_per_m * h[:, 2]) ** 2 * g_time) * df)
    return out


def test_passive_quarter_car_matches_closed_form_spectral_answer():
    speed, duration = 20.0, 120.0
    iso = ISO8608(road_class="C", seed=11)
    road = RoadProfile([iso], -10, speed * duration + 10, fade_in_m=0.0)
    r = simulate(_config(road=road, duration=duration, speed=speed), Variant("passive", "passive"))
    keep = r.time > 5.0  # skip the start-up transient
    expected = _spectral_rms(VehicleParams(), iso, speed)
    assert rms(r["body_accel"][keep]) == pytest.approx(expected["acc"], rel=0.05)
    assert rms(r["suspension_travel"][keep]) == pytest.approx(expected["travel"], rel=0.05)
    dyn = r["tyre_load"][keep] - r.info["tyre_load_static_n"]
    assert rms(dyn) == pytest.approx(expected["tyre"], rel=0.05)


def test_halving_the_physics_step_changes_eha_result_under_one_percent():
    a = simulate(_config(duration=6.0, physics_dt=2e-4), Variant("baseline", "eha", preset("baseline")))
    b = simulate(_config(duration=6.0, physics_dt=1e-4), Variant("baseline", "eha", preset("baseline")))
    assert rms(b["body_accel"]) == pytest.approx(rms(a["body_accel"]), rel=0.01)
    assert a.info["eha_energy_residual_fraction"] < 1e-3


@pytest.mark.parametrize("name", ["baseline", "improved"])
def test_multirate_physics_step_of_five_eha_steps_stays_within_0p2_percent(name):
    """A 1 ms MuJoCo step with the EHA and drive at their own 0.2 ms inside it (velocity extrapolated,
    mean force applied) gives the 0.2 ms run's comfort figures on an ISO road (measured: 0.04 %)."""
    v = Variant(name, "eha", preset(name))
    fine = simulate(_config(duration=6.0, physics_dt=2e-4), v)
    coarse = simulate(_config(duration=6.0, physics_dt=1e-3), v)
    assert (fine.info["eha_substeps"], coarse.info["eha_substeps"]) == (1, 5)
    for key in ("body_accel_rms", "body_accel_wk_rms", "suspension_travel_rms", "tyre_load_rms", "power_mean_w"):
        assert coarse.metrics[key] == pytest.approx(fine.metrics[key], rel=2e-3), key
    assert coarse.info["eha_energy_residual_fraction"] < 1e-3


@pytest.mark.parametrize("name", ["passive", "baseline"])
def test_end_stop_impacts_substepped_match_a_25us_run(name):
    """Striking the end stops: MuJoCo's stop contact (5 ms time constant) converges at first order in
    the step. The unweighted body-acceleration RMS (per-step means) is 5-7 % off at 1 ms and 1 % at
    0.2 ms; with the impact steps taken in 8 fine steps, 2-3 % and 0.5 %. The Wk-weighted RMS is
    within 0.5 % at either step (measured 0.1 %)."""
    def metrics_at(dt, k):
        spec, _ = sc.load("speed_bump_20kmh", ["road.x_m=5", "duration_s=3", f"physics_dt_s={dt}",
                                               f"impact_substeps={k}"])
        r = simulate(sc.build_config(spec), sc.build_variant(spec, name), keep_traces=False)
        assert r.metrics["end_stop_time_fraction"] > 0.005
        return r.metrics

    fine = metrics_at(2.5e-5, 1)

    def error(m, key="body_accel_rms"):
        return abs(m[key] / fine[key] - 1)

    coarse_plain, coarse, default = metrics_at(1e-3, 1), metrics_at(1e-3, 8), metrics_at(2e-4, 8)
    assert error(coarse_plain) > 0.04 and error(coarse) < 0.035 and error(coarse) < 0.6 * error(coarse_plain)
    assert error(default) < 0.01
    for m in (coarse, default):
        assert error(m, "body_accel_wk_rms") < 0.005


def test_rates_must_divide_the_physics_step():
    with pytest.raises(ValueError, match="not an integer divisor"):
        simulate(_config(duration=0.1, controller_hz=3000.0), Variant("passive", "passive"))


def test_unpowered_eha_bypass_gives_the_passive_damping():
    from suspension.sim import eha_for_vehicle

    p = eha_for_vehicle(preset("baseline"), VehicleParams(), size_bypass=True)
    h = p.hydraulic
    assert h.piston_area_m2 ** 2 / h.bypass_m3_per_s_pa == pytest.approx(8.8e3)
    assert h.bypass_m3_per_s_pa == pytest.approx(5.73e-9, rel=1e-3)


def test_half_car_rear_wheel_sees_front_road_delayed():
    speed = 20.0
    cfg = _config("half_car", duration=4.0, speed=speed)
    r = simulate(cfg, Variant("passive", "passive"))
    lag = int(round(3.8 / speed / r.dt))
    np.testing.assert_allclose(r["road_height_rear"][lag:], r["road_height_front"][:-lag], atol=1e-9)
    m = r.metrics
    assert math.isfinite(m["pitch_accel_rms"]) and m["pitch_accel_rms"] > 0
    r2 = simulate(cfg, Variant("passive", "passive"))
    assert np.array_equal(r["pitch_accel"], r2["pitch_accel"])


@pytest.fixture(scope="module")
def default_scenario_metrics():
    spec, _ = sc.load("iso8608_c_72kmh")
    cfg = sc.build_config(spec)

    out = {}
    for name in spec.variants:
        r = simulate(cfg, sc.build_variant(spec, name))
        out[name] = r.metrics
    return spec, out


def test_default_scenario_ordering_ideal_improved_baseline(default_scenario_metrics):
    _, m = default_scenario_metrics
    acc = {k: v["body_accel_rms"] for k, v in m.items()}
    assert acc["ideal"] <= acc["improved"] < acc["baseline"] < acc["passive"]
    assert m["improved"]["power_mean_w"] < m["baseline"]["power_mean_w"]
    assert m["improved"]["current_limit_time_fraction"] < m["baseline"]["current_limit_time_fraction"]


def test_default_scenario_expect_block_passes(default_scenario_metrics):
    spec, m = default_scenario_metrics
    results = sc.check_expectations(spec, m)
    assert results and all(e["passed"] for e in results), [e["message"] for e in results]


SCENARIOS = sorted(p.stem for p in sc.scenario_dir().glob("*.yaml"))


@pytest.mark.parametrize("name", SCENARIOS)
def test_every_scenario_runs_finite_and_deterministic(name):
    spec, _ = sc.load(name, ["duration_s=1.5"])
    cfg = sc.build_config(spec)
    for v in spec.variants:
        r = simulate(cfg, sc.build_variant(spec, v))
        m = r.metrics
        assert all(math.isfinite(x) for x in m.values() if isinstance(x, float)), (v, m)
    again = simulate(cfg, sc.build_variant(spec, spec.variants[-1]))
    assert np.array_equal(again["body_accel"], r["body_accel"])


@pytest.mark.parametrize("model, variant", [("quarter_car", "improved"), ("full_car", "improved"),
                                            ("half_car", "passive")])
def test_a_run_is_the_start_of_a_longer_run_to_the_bit(model, variant):
    """Causality: what a car does in its first second does not depend on how long the run lasts
    (the road, its fade-in, the blocks and the drive's state are all laid out from the start)."""
    import warnings

    import suspension

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the notes of a short run (a --set no variant reads, …)
        short, long_ = (suspension.simulate(suspension.load_scenario(
            "iso8608_c_72kmh", {"model": model, "expect": [], "duration_s": d}), variant) for d in (1.0, 2.5))
    n = len(short.time)
    assert np.array_equal(short.time, long_.time[:n])
    for name, trace in short.traces.items():
        assert np.array_equal(trace, long_.traces[name][:n]), name


def test_metrics_equal_the_statistics_of_per_step_traces():
    """Logged at the physics rate, every trace is a per-step value: each metric is its statistic."""
    for model in ("quarter_car", "half_car"):
        cfg = _config(model, duration=3.5, log_hz=5000.0)
        r = simulate(cfg, Variant("improved", "eha", preset("improved")))
        m = r.metrics
        assert m["body_accel_rms"] == pytest.approx(rms(r["body_accel"]), rel=1e-12)
        suffixes = ["_front", "_rear"] if model == "half_car" else [""]
        w_max = preset("improved").motor.max_speed_rad_s
        for s in suffixes:
            assert m["suspension_travel_rms" + s] == pytest.approx(rms(r["suspension_travel" + s]), rel=1e-12)
            assert m["motor_current_rms_a" + s] == pytest.approx(rms(r["eha_current" + s]), rel=1e-12)
            assert m["motor_torque_peak_nm" + s] == pytest.approx(np.max(np.abs(r["eha_torque" + s])), rel=1e-12)
            assert m["speed_limit_time_fraction" + s] == pytest.approx(
                np.mean(np.abs(r["eha_speed" + s]) >= 0.99 * w_max), abs=1e-12)
            assert m["current_limit_time_fraction" + s] == pytest.approx(
                np.mean(r["eha_at_current_limit" + s]), abs=1e-12)
        assert m["speed_limit_time_fraction"] > 0.01 and m["current_limit_time_fraction"] > 0.001  # both counted
        if model == "half_car":  # the car-level figure is the worse corner's; energies add up
            for key in ("suspension_travel_rms", "motor_torque_rms_nm", "current_limit_time_fraction"):
                assert m[key] == max(m[key + "_front"], m[key + "_rear"])
            assert m["energy_electrical_j"] == m["energy_electrical_j_front"] + m["energy_electrical_j_rear"]


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_default_scenario_metrics_are_pinned(engine):
    """Optimisations must not change results: 5 s of the default scenario against stored numbers.

    Re-pinned once on 2026-12-13, when metrics moved to every physics/EHA step and interval-mean
    accelerations (no longer log samples), and the ISO road became independent of the run's length
    (a new realisation of each seed). Re-pinned on 2026-12-14, when the ISO road's fade-in was
    anchored where the front wheel starts (x = 0), not 5 m behind the rear wheel: every run had
    started with the front tyre on half the random height, a jolt in every figure (up to 24 % in
    these 5 s). Nothing else may move them: with ``derating: off``, the ideal bus and a winding
    resistance that does not rise with temperature (``copper_coefficient_per_k`` 0), the drive
    limits of 2026-12-13 (thermal derating, the bus, the saturation-aware force loop) and the
    copper winding of 2026-12-14 leave them to 1e-9."""
    import json
    from pathlib import Path

    pinned = json.loads((Path(__file__).parent / "data" / "default_scenario_5s_metrics.json").read_text())
    # Derating off, the ideal bus (the default bus) and a constant winding resistance: the drive as
    # it was when they were pinned.
    spec, _ = sc.load(pinned["scenario"], [f"duration_s={pinned['duration_s']}", "derating=off",
                                           "eha.copper_coefficient_per_k=0"])
    assert spec.bus == sc.BusSpec()
    cfg = sc.build_config(spec)
    for name, expected in pinned["variants"].items():
        got = simulate(cfg, sc.build_variant(spec, name), keep_traces=False, engine=engine).metrics
        for key, value in expected.items():
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (name, key)


@pytest.mark.parametrize("model", ["quarter_car", "half_car", "full_car"])
def test_a_car_without_its_visuals_has_the_same_dynamics_bit_for_bit(model):
    """Fleets and own models drop the geoms, sites and lights (``vehicle.without_visuals``): through
    a run with strut forces, wheel forces and an end stop engaged, the state is that of the MJCF's
    model to the last bit."""
    import mujoco

    from suspension.vehicle import VehicleError, _parsed_spec, compiled_model, without_visuals

    p = VehicleParams()
    drawn, bare = (compiled_model(model, p, 2e-4, True, visuals=v) for v in (True, False))
    assert drawn.ngeom > 0 and bare.ngeom == bare.nsite == bare.nlight == 0
    data = [mujoco.MjData(m) for m in (drawn, bare)]
    rng = np.random.default_rng(3)
    engaged = 0
    for step in range(400):
        ctrl = rng.normal(0.0, 4e3, drawn.nu)
        push = rng.normal(0.0, 2e3, drawn.nbody)
        for m, d in zip((drawn, bare), data):
            d.ctrl[:] = ctrl
            d.xfrc_applied[:, 2] = push
            if step == 0:
                d.qvel[-1] = 3.0  # the last strut driven into its stop
            mujoco.mj_step(m, d)
            engaged = max(engaged, d.nefc)
    assert engaged > 0  # the end stop's constraint was in the run
    for field in ("qpos", "qvel", "qacc"):
        assert np.array_equal(getattr(data[0], field), getattr(data[1], field)), field
    spec = _parsed_spec(model).copy()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
    with pytest.raises(VehicleError, match="inertiafromgeom"):
        without_visuals(spec)


@pytest.mark.parametrize("name", ["iso8608_c_72kmh", "half_car_speed_bump_20kmh", "full_car_pothole_left_40kmh"])
def test_a_fleet_with_no_damping_in_mujoco_steps_by_euler_with_the_same_numbers(name):
    """EHA cars leave MuJoCo no velocity-dependent force, so their fleet integrates by semi-implicit
    Euler; beside a passive car (a damper in MuJoCo) the fleet keeps the implicit integrator. The
    EHA car's numbers are the same to the bit either way, end-stop impacts included."""
    import mujoco

    from suspension.sim import simulate_fleet
    from suspension.vehicle import Fleet, euler_is_exact

    spec, _ = sc.load(name, ["duration_s=1.2", "expect=[]", *(["road.x_m=5"] if "bump" in name else [])])
    cfg = sc.build_config(spec)
    eha, passive = sc.build_variant(spec, "improved"), Variant("passive", "passive")
    p = cfg.vehicle
    fleets = [Fleet(cfg.model, [p] * 2, timestep=cfg.physics_dt, strut_damping=damped)
              for damped in ([False, False], [False, True])]
    assert [f.model.opt.integrator for f in fleets] == [mujoco.mjtIntegrator.mjINT_EULER,
                                                        mujoco.mjtIntegrator.mjINT_IMPLICITFAST]
    assert not euler_is_exact(fleets[0].own_models[0])  # its end stops are constraints: it stays implicit
    alone = simulate(cfg, eha, keep_traces=False)
    beside = simulate_fleet([cfg, cfg], [eha, passive])[0]
    assert beside.metrics == alone.metrics
    if "bump" in name:
        assert alone.metrics["end_stop_time_fraction"] > 0  # stepped on its own model at the stops


def test_fleets_built_by_several_threads_at_once_do_not_deadlock():
    """Each sweep worker builds fleets, and each fleet first keeps MuJoCo's warnings quiet. MuJoCo's
    callback setter deadlocks two threads that call it at once (it waits for the GIL under a lock of
    its own); forced GIL switches made that happen in 7 of 10 processes. Five processes of eight
    threads each must all finish."""
    import subprocess
    import sys
    from pathlib import Path

    script = ("import sys, threading\n"
              "sys.setswitchinterval(1e-6)\n"
              "from suspension import vehicle\n"
              "barrier = threading.Barrier(8)\n"
              "def build():\n"
              "    barrier.wait()\n"
              "    vehicle.silence_mujoco_warnings()\n"
              "threads = [threading.Thread(target=build) for _ in range(8)]\n"
              "[t.start() for t in threads]\n"
              "[t.join() for t in threads]\n")
    root = Path(__file__).resolve().parent.parent
    for _ in range(5):
        done = subprocess.run([sys.executable, "-c", script], cwd=root, timeout=60, capture_output=True)
        assert done.returncode == 0, done.stderr.decode()[-500:]


@pytest.mark.parametrize("name", ["iso8608_c_72kmh", "half_car_speed_bump_20kmh", "full_car_pothole_left_40kmh"])
def test_the_generalized_forces_are_mujocos_own_wheel_forces_and_strut_motors(name):
    """The fleet's models have no motors and take the tyres' and struts' forces as generalized forces
    (``step.load_forces``, through ``wheel_jacobian``). At a pitched, rolled, off-centre state they
    must give the accelerations that MuJoCo itself gives for the same vertical forces on the wheels'
    centres of mass (``xfrc_applied``) and the same forces on the MJCF's strut motors (``ctrl``); and
    ``wheel_velocity`` must be MuJoCo's vertical velocity of the wheel."""
    import mujoco

    from suspension import engine
    from suspension.metrics import END_STOP_FRACTION
    from suspension.sim import DIVERGED_TRAVEL_FACTOR, DIVERGED_TRAVEL_MARGIN_M, car_setup
    from suspension.vehicle import Fleet, compiled_model

    spec, _ = sc.load(name, ["expect=[]"])
    cfg = sc.build_config(spec)
    fleet = Fleet(cfg.model, [cfg.vehicle], timestep=cfg.physics_dt, strut_damping=[False])
    assert fleet.model.nu == 0
    nc = len(fleet.corners)
    step = engine.interpreted()
    run = engine.FleetRun(step, fleet, [car_setup(cfg, sc.build_variant(spec, "improved"))], road_rows=[[0] * nc],
                          n_log=5, chunk_samples=4, full_log=False, travel_bound_factor=DIVERGED_TRAVEL_FACTOR,
                          travel_bound_margin_m=DIVERGED_TRAVEL_MARGIN_M,
                          end_stop_fraction=END_STOP_FRACTION)
    car, cs = run.cars[0], run.state[0]
    motors = compiled_model(cfg.model, cfg.vehicle, cfg.physics_dt, False)
    ours, theirs = fleet.data, mujoco.MjData(motors)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = rng.uniform(-0.04, 0.04, fleet.model.nq)  # travels within the stops, heave (m), angles (rad)
        v = rng.normal(0.0, 0.5, fleet.model.nv)
        cs["tyre_load"][:nc] = rng.uniform(0.0, 3e4, nc)
        cs["forces"][:nc] = rng.normal(0.0, 5e3, nc)
        for d in (ours, theirs):
            d.qpos[:], d.qvel[:] = q, v
        att = step.attitude(ours.qpos, car)
        ours.qfrc_applied[:] = np.nan  # every entry of the car's block must be written
        step.load_forces(ours.qpos, ours.qfrc_applied, car, cs, att)
        layout = fleet.layout(0)
        for k, c in enumerate(fleet.corners):
            wheel = mujoco.mj_name2id(motors, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{c}")
            theirs.xfrc_applied[wheel] = [0.0, 0.0, cs["tyre_load"][k], 0.0, 0.0, 0.0]
            theirs.ctrl[mujoco.mj_name2id(motors, mujoco.mjtObj.mjOBJ_ACTUATOR, f"eha_{c}")] = cs["forces"][k]
        mujoco.mj_forward(fleet.model, ours)
        mujoco.mj_forward(motors, theirs)
        assert theirs.nefc == 0  # no end stop engaged: the models differ only in how the forces enter
        assert np.all(np.isfinite(ours.qfrc_applied))
        np.testing.assert_allclose(ours.qacc, theirs.qacc, rtol=1e-11, atol=1e-9)
        for k, c in enumerate(fleet.corners):
            velocity = np.zeros(6)
            wheel = mujoco.mj_name2id(motors, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{c}")
            mujoco.mj_objectVelocity(motors, theirs, mujoco.mjtObj.mjOBJ_BODY, wheel, velocity, 0)
            assert step.wheel_velocity(ours.qpos, ours.qvel, car, k, att) == pytest.approx(velocity[5], rel=1e-12,
                                                                                          abs=1e-12)
        assert layout["q0"] == 0 and layout["v0"] == 0


def test_only_plain_strut_motors_may_be_replaced_by_generalized_forces():
    """``without_motors`` deletes a motor only where its force enters as it is (gear 1, no gain, bias,
    dynamics or limits, on a strut joint); any other actuator in the MJCF is an error, not dropped."""
    from suspension.vehicle import VehicleError, _parsed_spec, without_motors

    for change in (lambda a: setattr(a, "gear", [2.0, 0, 0, 0, 0, 0]),
                   lambda a: setattr(a, "ctrlrange", [-1e4, 1e4]),
                   lambda a: setattr(a, "target", "body_z")):
        spec = _parsed_spec("quarter_car").copy()
        change(spec.actuators[0])
        with pytest.raises(VehicleError, match="must be a plain motor of gear 1 on a strut joint"):
            without_motors(spec)
    spec = _parsed_spec("quarter_car").copy()
    without_motors(spec)
    assert spec.compile().nu == 0 and _parsed_spec("quarter_car").compile().nu == 1


@pytest.mark.parametrize("name", ["iso8608_c_72kmh", "half_car_iso8608_c_72kmh", "speed_bump_20kmh"])
def test_the_passive_car_scaled_in_mass_and_stiffness_moves_the_same(name):
    """Masses, inertias, springs, dampers and tyres all doubled: the same natural frequencies and
    damping ratios, so the same accelerations and travels, and twice the tyre load (the end stops'
    give is set by a time constant, not a stiffness, so they scale too). A constant left out of the
    scaling (a mass or stiffness fixed in the model) would show here."""
    keys = ["sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_per_m", "damping_n_s_per_m",
            "tyre_stiffness_n_per_m"] + (["pitch_inertia_kg_m2"] if name.startswith("half") else [])
    base = ["duration_s=4", "variants=[passive]", "expect=[]"]
    spec, _ = sc.load(name, base)
    runs = []
    for scale in (1.0, 2.0):
        sets = base + [f"vehicle.{k}={(getattr(spec.vehicle, k) or 1.2e4) * scale!r}" for k in keys]
        s, _ = sc.load(name, sets)
        runs.append(simulate(sc.build_config(s), sc.build_variant(s, "passive"), keep_traces=False).metrics)
    one, two = runs
    for key in ("body_accel_rms", "body_accel_wk_rms", "suspension_travel_rms", "suspension_travel_max"):
        assert two[key] == pytest.approx(one[key], rel=1e-9), key
    assert two["tyre_load_rms"] == pytest.approx(2 * one["tyre_load_rms"], rel=1e-9)
    if name.startswith("speed_bump"):
        assert one["end_stop_time_fraction"] > 0  # through the stops

