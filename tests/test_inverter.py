"""The inverter's losses and drop (``DriveParams.inverter_*``): between the bus and the motor's
terminals, none by default (the paper's figures are the motor's)."""

import math

import numpy as np
import pytest

from suspension import scenario as sc
from suspension.eha import EHA, preset
from suspension.eha.bench import run_bench
from suspension.eha.params import ParameterError
from suspension.sim import simulate

DT = 2e-4
DEVICES = dict(inverter_threshold_v=1.2, inverter_resistance_ohm=0.015, inverter_switching_time_s=3e-7)


def test_the_loss_is_two_devices_conducting_and_one_switching():
    """Held at rest under a steady force, the current is steady: the step's loss is
    2·V_0·|i| + 2·r·i² + ½·(t_r + t_f)·f_PWM·V_bus·|i| (BLDC: two of the six devices carry the
    current, one of them switches), and nothing else moves."""
    plain, inverted = (EHA(preset("improved", **extra), DT, mode="force") for extra in ({}, DEVICES))
    for eha in (plain, inverted):
        for _ in range(int(round(2.0 / DT))):
            eha.step(5000.0, piston_velocity=0.0)
    i0 = inverted.current
    inverted.step(5000.0, piston_velocity=0.0)
    i1 = inverted.current
    assert i1 == pytest.approx(i0, rel=1e-6) and abs(i1) > 3.0
    i_mean, i_sq = 0.5 * (abs(i0) + abs(i1)), 0.5 * (i0 * i0 + i1 * i1)
    expected = 2 * 1.2 * i_mean + 2 * 0.015 * i_sq + 0.5 * 3e-7 * 20e3 * 300.0 * i_mean
    assert inverted.record[0]["inverter_power"][0] == pytest.approx(expected, rel=1e-12)
    assert inverted.current == pytest.approx(plain.current, rel=1e-6)  # far from its voltage limit
    assert plain.record[0]["inverter_power"][0] == 0.0 and plain.duty.inverter_loss == 0.0


def test_the_bus_pays_the_motor_and_the_inverter_and_regeneration_returns_less():
    """In the car the bus's source delivers the motors' terminal energy plus the inverters' loss, to
    the rounding; the inverter costs on the way back too."""
    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=4", *(f"eha.{k}={v}" for k, v in DEVICES.items())])
    cfg = sc.build_config(spec)
    with_inverter = simulate(cfg, sc.build_variant(spec, "improved"), keep_traces=False).metrics
    m = with_inverter
    assert m["inverter_loss_j"] > 0.01 * m["energy_electrical_j"]
    assert m["bus_energy_j"] == pytest.approx(m["energy_electrical_j"] + m["inverter_loss_j"], rel=1e-12)
    assert m["energy_regenerated_j"] > 0 and m["bus_energy_residual_fraction"] < 1e-9


def test_the_phase_voltage_stops_the_inverters_drop_short_of_the_bus():
    """A drive that saturates its voltage (the improved EHA's 40 mm step) gets the bus voltage less the
    two conducting devices' drop at the current of its loop's tick, never more, and reaches it."""
    drop = dict(inverter_threshold_v=20.0, inverter_resistance_ohm=0.2)
    command = lambda t: 0.04 if t > 0.05 else 0.0  # noqa: E731
    plain = run_bench(preset("improved"), command, 0.3)
    dropped = run_bench(preset("improved", **drop), command, 0.3)
    assert plain.voltage.max() == pytest.approx(300.0, rel=1e-12)  # the step saturates the plain drive
    # the voltage of step k was set at the current loop's last tick (every second 0.1 ms bench step),
    # from the current at that step's start: the end of step k − 1 or k − 2
    current = abs(dropped.current)
    low, high = np.minimum(current[1:-1], current[:-2]), np.maximum(current[1:-1], current[:-2])
    voltage = abs(dropped.voltage[2:])
    assert (voltage <= 300.0 - 2 * 20.0 - 2 * 0.2 * low + 1e-9).all()
    assert (voltage >= 300.0 - 2 * 20.0 - 2 * 0.2 * high - 1e-9).any()
    assert dropped.bus.energy_source == pytest.approx(dropped.bus.energy_load, rel=1e-12)


@pytest.mark.parametrize("key, value, needle", [
    ("inverter_threshold_v", -0.1, ">= 0"), ("inverter_resistance_ohm", math.nan, "finite"),
    ("inverter_switching_time_s", 6e-5, "shorter than a PWM period"), ("pwm_hz", 0.0, "> 0"),
    ("current_loop_delay_periods", 0.5, "0 or 1"), ("current_loop_delay_periods", 2, "0 or 1")])
def test_bad_inverter_parameters_are_refused_naming_the_field(key, value, needle):
    with pytest.raises(ParameterError, match=needle):
        preset("improved", **{key: value})


def test_the_comparison_table_shows_the_inverter_only_where_it_is_set(capsys):
    from suspension.cli import main

    base = ["compare", "iso8608_c_72kmh", "--variants", "passive,improved", "--set", "duration_s=0.5",
            "--set", "expect=[]"]  # the scenario's expect: block is written for 60 s
    assert main(base) == 0
    assert "inverter loss" not in capsys.readouterr().out
    assert main([*base, "--set", "eha.inverter_threshold_v=1.2"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("inverter loss"))
    assert float(row.split()[-1]) > 0.0
