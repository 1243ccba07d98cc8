"""Lockstep batches give each vehicle exactly the result of its own run."""

import pytest

from suspension import scenario as sc
from suspension.batch import simulate_batch
from suspension.eha import preset
from suspension.sim import Variant, simulate


@pytest.mark.parametrize("physics_dt_s", [2e-4, 1e-3])  # single-rate, and five EHA steps per physics step
def test_batch_equals_single_runs_with_different_actuators_and_roads(physics_dt_s):
    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=1.5", f"physics_dt_s={physics_dt_s}"])
    cfg = sc.build_config(spec)
    other_road = sc.build_road(sc.load("iso8608_c_72kmh", ["duration_s=1.5", "road.seed=9"])[0])
    assert simulate(cfg, Variant("improved", "eha", preset("improved")), keep_traces=False).info["eha_substeps"] == (
        1 if physics_dt_s == 2e-4 else 5)
    variants = [Variant("baseline", "eha", preset("baseline")), Variant("improved", "eha", preset("improved")),
                Variant("mid", "eha", preset("baseline", inertia_scale=0.7, peak_torque_nm=15.0))]
    roads = [cfg.road, cfg.road, other_road]
    batch = simulate_batch(cfg, variants, roads)
    for v, road, got in zip(variants, roads, batch):
        alone = simulate(type(cfg)(**{**cfg.__dict__, "road": road}), v, keep_traces=False).metrics
        for key, value in alone.items():
            if isinstance(value, float):
                assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (v.name, key)
    assert batch[1]["body_accel_rms"] < batch[0]["body_accel_rms"]


def test_batch_substeps_end_stop_impacts_as_a_single_run_does():
    spec, _ = sc.load("speed_bump_20kmh", ["road.x_m=5", "duration_s=2", "physics_dt_s=2e-4", "log_hz=1000"])
    cfg = sc.build_config(spec)
    v = Variant("baseline", "eha", preset("baseline"))
    alone = simulate(cfg, v, keep_traces=False).metrics
    assert alone["end_stop_time_fraction"] > 0
    (got,) = simulate_batch(cfg, [v])
    for key, value in alone.items():
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_batch_refuses_what_it_does_not_cover():
    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=0.1"])
    cfg = sc.build_config(spec)
    with pytest.raises(ValueError, match="EHA variants"):
        simulate_batch(cfg, [Variant("passive", "passive")])
    half, _ = sc.load("half_car_iso8608_c_72kmh", ["duration_s=0.1"])
    with pytest.raises(ValueError, match="quarter car"):
        simulate_batch(sc.build_config(half), [Variant("baseline", "eha", preset("baseline"))])
