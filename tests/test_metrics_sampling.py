"""Metrics are what the model did, not what the log happened to sample: they do not move with log_hz."""

import pytest

from suspension import scenario as sc
from suspension.sim import simulate

RANDOM_ROADS = sorted(p.stem for p in sc.scenario_dir().glob("*.yaml") if "iso8608" in p.stem)

RELATIVE = {"power_mean_w": 0.01, "energy_electrical_j": 0.01, "energy_regenerated_j": 0.01,
            "motor_torque_rms_nm": 0.01, "body_accel_rms": 0.003, "body_accel_wk_rms": 0.003,
            "suspension_travel_rms": 0.003, "tyre_load_rms": 0.003}


def _metrics(name, sets, log_hz):
    spec, _ = sc.load(name, [*sets, f"log_hz={log_hz}"])
    cfg = sc.build_config(spec)
    return {v: simulate(cfg, sc.build_variant(spec, v), keep_traces=False) for v in spec.variants}


def _assert_close(a, b, what):
    for key, tol in RELATIVE.items():
        if a.get(key):
            assert b[key] == pytest.approx(a[key], rel=tol), (what, key)
    for key in (k for k in a if k.endswith("_fraction")):
        assert abs(b[key] - a[key]) <= 0.005, (what, key)


@pytest.mark.parametrize("name", RANDOM_ROADS)
def test_metrics_do_not_depend_on_the_log_rate(name):
    slow, fast = _metrics(name, ["duration_s=2"], 1000), _metrics(name, ["duration_s=2"], 5000)
    for variant, run in slow.items():
        _assert_close(run.metrics, fast[variant].metrics, variant)
        if "eha_energy_electrical_in_j" in run.info:  # an EHA variant: power is its energy account over the run
            assert run.metrics["power_mean_w"] == pytest.approx(
                run.info["eha_energy_electrical_in_j"] / run.info["duration_s"], rel=1e-9)


@pytest.mark.parametrize("name", ["iso8608_c_72kmh", "half_car_iso8608_c_72kmh"])
def test_multirate_step_counts_every_eha_step(name):
    """At 1 ms (the log cannot be faster than the physics step) the EHA runs five steps per physics
    step, and its figures are counted at each of them: they match a 0.2 ms run logged at 5 kHz."""
    multirate, reference = _metrics(name, ["duration_s=2", "physics_dt_s=1e-3"], 1000), _metrics(
        name, ["duration_s=2"], 5000)
    for variant in ("baseline", "improved"):
        run = multirate[variant]
        assert run.info["eha_substeps"] == 5
        assert run.metrics["power_mean_w"] == pytest.approx(
            run.info["eha_energy_electrical_in_j"] / run.info["duration_s"], rel=1e-9)
        _assert_close(reference[variant].metrics, run.metrics, variant)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["speed_bump_20kmh", "half_car_speed_bump_20kmh"])
def test_end_stop_impacts_give_the_same_comfort_at_a_1khz_and_a_20khz_log(name):
    """Interval-mean acceleration integrates the impact spikes instead of point-sampling them."""
    sets = ["duration_s=4"]
    slow, fast = _metrics(name, sets, 1000), _metrics(name, sets, 20000)
    assert slow["passive"].metrics["end_stop_time_fraction"] > 0.005
    for variant, run in slow.items():
        for key in ("body_accel_rms", "body_accel_wk_rms"):
            assert fast[variant].metrics[key] == pytest.approx(run.metrics[key], rel=0.01), (variant, key)
