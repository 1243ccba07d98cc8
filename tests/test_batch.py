"""A fleet of cars in lockstep gives each car exactly the result of its own run, and the compiled
and interpreted runs of the one step source agree to the last bit."""

from dataclasses import replace

import numpy as np
import pytest

from suspension import engine, scenario as sc
from suspension.batch import simulate_batch
from suspension.control import Groundhook, Hybrid, LQR, Skyhook
from suspension.eha import preset
from suspension.sim import Variant, simulate, simulate_fleet
from suspension.vehicle import Fleet, position_stage_constant


def _floats(metrics):
    return {k: v for k, v in metrics.items() if isinstance(v, float)}


def _mixed_fleet(name, sets):
    """Cars that differ in every per-car input: vehicle, controller type and gains, actuator (one with dry
    friction and an inverter), road, speed."""
    spec, _ = sc.load(name, sets)
    cfg = sc.build_config(spec)
    other_road = sc.build_road(sc.load(name, [*sets, "road.seed=9"])[0]) if spec.road.type != "bump" else cfg.road
    p = cfg.vehicle
    cars = [
        (cfg, Variant("baseline", "eha", preset("baseline"))),
        (replace(cfg, road=other_road, controller=Groundhook(7e3)), Variant("improved", "eha", preset("improved"))),
        (replace(cfg, vehicle=replace(p, sprung_mass_kg=1600.0, spring_stiffness_n_per_m=1.3e5),
                 controller=Hybrid(1.5e4, 8e3, 0.6)),
         Variant("mid", "eha", preset("baseline", inertia_scale=0.7, peak_torque_nm=15.0, seal_coulomb_friction_n=200.0,
                                      rotor_coulomb_friction_nm=0.05, inverter_threshold_v=1.2))),
        (replace(cfg, controller=LQR(), speed_m_s=cfg.speed_m_s * 0.8), Variant("ideal", "ideal")),
        (replace(cfg, vehicle=replace(p, damping_n_s_per_m=6e3), controller=Skyhook(1e4)),
         Variant("passive", "passive")),
    ]
    return [c for c, _ in cars], [v for _, v in cars]


FLEETS = [("iso8608_c_72kmh", ["duration_s=1.5"]),
          ("iso8608_c_72kmh", ["duration_s=1.5", "physics_dt_s=1e-3"]),  # five EHA steps per physics step
          ("speed_bump_20kmh", ["road.x_m=5", "duration_s=2", "log_hz=1000"]),  # end-stop impacts, sub-stepped
          ("half_car_iso8608_c_72kmh", ["duration_s=1.2"]),
          ("half_car_speed_bump_20kmh", ["road.x_m=5", "duration_s=2", "log_hz=1000"]),
          ("full_car_pothole_left_40kmh", ["road.events.0.x_m=8", "duration_s=1.5", "expect=[]"])]


@pytest.mark.parametrize("name,sets", FLEETS, ids=lambda x: x if isinstance(x, str) else "-".join(x))
def test_each_car_of_a_mixed_fleet_gets_its_own_run(name, sets):
    cfgs, variants = _mixed_fleet(name, sets)
    fleet = simulate_fleet(cfgs, variants)
    hits = 0
    for cfg, v, got in zip(cfgs, variants, fleet):
        alone = simulate(cfg, v, keep_traces=False)
        assert _floats(got.metrics) == _floats(alone.metrics), v.name  # exactly, not merely to 1e-9
        assert got.info == alone.info
        hits += alone.metrics["end_stop_time_fraction"] > 0
    if "bump" in name:
        assert hits > 0  # some car does go through the sub-stepped end stops


@pytest.mark.parametrize("name,sets", [FLEETS[0], FLEETS[3], FLEETS[5]], ids=["quarter", "half", "full"])
def test_a_fleets_comfort_channels_in_one_call_equal_each_channel_fed_alone(name, sets):
    """A fleet that keeps only metrics feeds every car's comfort channels (body; pitch through Wd and
    We; roll, seat) in one compiled call per block (``metrics.ComfortBank``); a fleet that keeps traces
    feeds each channel alone. 1.5 s: the MTVV's 1 s windows span the blocks."""
    cfgs, variants = _mixed_fleet(name, sets)
    banked = simulate_fleet(cfgs, variants)
    alone = simulate_fleet(cfgs, variants, keep_traces=True)
    for v, a, b in zip(variants, banked, alone):
        assert _floats(a.metrics) == _floats(b.metrics), v.name
        assert a.metrics["body_accel_mtvv"] > a.metrics["body_accel_wk_rms"] > 0
    if "full" in name:
        assert banked[0].metrics["seat_accel_vdv"] > 0 and banked[0].metrics["roll_accel_we_rms"] > 0


@pytest.mark.parametrize("name,sets", FLEETS[:3], ids=["default-step", "multirate", "end-stops"])
def test_a_quarter_car_fleet_that_skips_its_position_stage_steps_as_with_it(name, sets, monkeypatch):
    """The quarter car's position stage gives the same numbers at every qpos, so its steps skip it
    (``vehicle.position_stage_constant``): every metric and every logged sample as with mj_step1's
    position stage at every step, through end-stop impacts and multirate steps."""
    cfgs, variants = _mixed_fleet(name, sets)
    assert position_stage_constant(Fleet("quarter_car", [cfgs[0].vehicle], timestep=2e-4, strut_damping=[True]).model)
    skipping = simulate_fleet(cfgs, variants, keep_traces=True, full_log=True)
    monkeypatch.setattr(engine, "position_stage_constant", lambda model: False)
    every_step = simulate_fleet(cfgs, variants, keep_traces=True, full_log=True)
    for v, a, b in zip(variants, skipping, every_step):
        assert _floats(a.metrics) == _floats(b.metrics), v.name
        assert a.signals.keys() == b.signals.keys()
        for key in a.signals:
            assert np.array_equal(a.signals[key], b.signals[key]), (v.name, key)


@pytest.mark.parametrize("name", ["half_car_iso8608_c_72kmh", "full_car_pothole_left_40kmh"])
def test_a_car_that_pitches_runs_its_position_stage_every_step(name):
    spec, _ = sc.load(name, [])
    vehicle = sc.build_config(spec).vehicle
    assert not position_stage_constant(Fleet(spec.model, [vehicle], timestep=2e-4, strut_damping=[False]).model)


def test_fleet_compiled_equals_interpreted_bit_for_bit():
    """A mixed half-car fleet over a bump, every car's front strut into its end stop (the impact
    sub-steps): the compiled run equals the interpreted one, metrics and every logged sample."""
    cfgs, variants = _mixed_fleet("half_car_speed_bump_20kmh", ["road.x_m=2", "duration_s=0.6", "log_hz=1000"])
    fast = simulate_fleet(cfgs, variants, engine="compiled", full_log=True, keep_traces=True)
    slow = simulate_fleet(cfgs, variants, engine="python", full_log=True, keep_traces=True)
    assert all(run.metrics["end_stop_time_fraction_front"] > 0.05 for run in fast)
    for a, b in zip(fast, slow):
        assert a.metrics == b.metrics
        assert a.signals.keys() == b.signals.keys()
        for key in a.signals:
            assert np.array_equal(a.signals[key], b.signals[key]), key


def test_batch_of_variants_orders_the_actuators_as_their_own_runs_do():
    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=1.5"])
    cfg = sc.build_config(spec)
    batch = simulate_batch(cfg, [Variant("baseline", "eha", preset("baseline")),
                                 Variant("improved", "eha", preset("improved"))])
    assert batch[1]["body_accel_rms"] < batch[0]["body_accel_rms"]
    assert batch[1]["energy_electrical_j"] < batch[0]["energy_electrical_j"]


def test_a_fleet_refuses_cars_that_cannot_share_a_model_step():
    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=0.1"])
    cfg = sc.build_config(spec)
    with pytest.raises(ValueError, match="must share model, physics_dt_s"):
        simulate_fleet([cfg, replace(cfg, physics_dt=1e-4)], [Variant("ideal", "ideal")] * 2)
    with pytest.raises(ValueError, match="one variant per car"):
        simulate_fleet([cfg, cfg], [Variant("ideal", "ideal")])


def test_cars_whose_ehas_share_blocks_of_lanes_get_their_own_runs():
    """From eight EHAs on, a fleet steps its EHAs in blocks of ``records.LANES`` lanes (vector
    instructions), a block per run of cars with one number of EHA steps per physics step, its idle
    lanes padded: eleven quarter cars (nine EHAs, five and ten EHA steps per 1 ms step, one with both
    frictions and an inverter, a passive and an ideal car among them) each get exactly their own run,
    and the fleet's compiled run equals its interpreted one."""
    from suspension import engine, records

    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=0.3", "physics_dt_s=1e-3"])
    cfg = sc.build_config(spec)
    variants = [Variant(f"b{k}", "eha", preset("baseline", inertia_scale=1.0 - 0.05 * k)) for k in range(5)]
    variants += [Variant("fast_loop", "eha", preset("improved", current_loop_hz=1e4)), Variant("ideal", "ideal"),
                 Variant("rough", "eha", preset("baseline", seal_coulomb_friction_n=200.0,
                                                rotor_coulomb_friction_nm=0.05, inverter_threshold_v=1.2)),
                 Variant("passive", "passive"), Variant("i0", "eha", preset("improved")),
                 Variant("fast_loop_2", "eha", preset("baseline", current_loop_hz=1e4))]
    cfgs = [replace(cfg, controller=Skyhook(5e3 + 1e3 * k)) for k in range(len(variants))]
    runs = []
    original = engine.FleetRun._pack_ehas

    def spy(self, n_corners):
        original(self, n_corners)
        runs.append(self)
    engine.FleetRun._pack_ehas = spy
    try:
        fleet = simulate_fleet(cfgs, variants)
        slow = simulate_fleet(cfgs, variants, engine="python")
    finally:
        engine.FleetRun._pack_ehas = original
    lanes = runs[0].ehas["coef"]
    assert lanes["n_sub"].shape[1] == records.LANES
    assert {int(lanes["n_sub"][b, 0]) for b in range(lanes.shape[0])} == {5, 10}
    used = np.arange(records.LANES) < lanes["block_lanes"][:, :1]  # each block's lanes that hold EHAs
    assert used.sum() == 9  # nine EHAs
    for b in range(lanes.shape[0]):  # one n_sub per block
        assert len(set(lanes["n_sub"][b][used[b]].tolist())) == 1
    assert not used.all()  # idle lanes
    # each lane field of every block is one whole cache line (a vector load never spans two)
    assert runs[0].ehas.ctypes.data % records.CACHE_LINE == 0
    assert records.EHA_BLOCK.itemsize % records.CACHE_LINE == 0
    for half in ("coef", "state"):
        block = records.EHA_BLOCK[half]
        assert all((records.EHA_BLOCK.fields[half][1] + block.fields[f][1]) % records.CACHE_LINE == 0
                   for f in block.names)
    for cfg_k, v, got, interpreted in zip(cfgs, variants, fleet, slow):
        alone = simulate(cfg_k, v, keep_traces=False)
        assert _floats(got.metrics) == _floats(alone.metrics), v.name
        assert got.metrics == interpreted.metrics, v.name


@pytest.mark.parametrize("model, corners, pitches, rolls", [("quarter_car", 1, False, False),
                                                             ("half_car", 2, True, False), ("full_car", 4, True, True)])
def test_a_cars_record_is_sized_for_its_model(model, corners, pitches, rolls):
    """The step knows a car's corners from its record's type (``records.car_dtype``: a constant of
    the compiled code) and whether its body pitches and rolls from them (``step.pitches``,
    ``step.rolls``): each model's joints in MuJoCo say the same."""
    from suspension import engine, records
    from suspension.vehicle import Fleet, VehicleParams

    fleet = Fleet(model, [VehicleParams()], timestep=2e-4, strut_damping=[False])
    layout = fleet.layout(0)
    assert len(fleet.corners) == corners
    assert (layout["q_pitch"] >= 0, layout["q_roll"] >= 0) == (pitches, rolls)
    car = np.zeros(1, records.car_dtype(corners))[0]
    step = engine.interpreted()
    assert (step.n_corners(car), step.pitches(car), step.rolls(car)) == (corners, pitches, rolls)
    assert records.car_state_dtype(corners)["tyre_load"].shape == (corners,)
    assert records.car_dtype(corners)["gain_matrix"].shape == (corners, records.lqr_measures(corners))
    with pytest.raises(ValueError, match="1, 2 or 4 corners"):
        records.car_dtype(3)
