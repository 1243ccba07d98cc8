"""What a real drive does at its limits: thermal derating against the thermal ODE, the DC bus's sag
and energy accounts, and the vehicle's comparison with derating on."""

import dataclasses
import math

import numpy as np
import pytest

from suspension import scenario as sc
from suspension.eha import preset
from suspension.eha.bench import run_bench
from suspension.eha.params import BusParams
from suspension.sim import simulate


def _held_load(params, current_a):
    """The constant load force (N) that the bench's drive holds with ``current_a`` (A) at rest:
    torque K_t·i = D·p on the pump, p = F/A on the piston."""
    hyd, mot = params.hydraulic, params.motor
    return current_a * mot.torque_constant_nm_per_a * hyd.piston_area_m2 / hyd.displacement_m3_per_rad


def _thermal(params, derating):
    return dataclasses.replace(params, thermal=dataclasses.replace(params.thermal, derating=derating))


def _steady_rise_and_time_constant(params, current_a):
    """The thermal ODE at a constant current, C·dθ/dt = R·(1 + α·θ)·i² − θ/R_th (θ = T − T_amb), is
    linear in θ: θ_ss = R·i²·R_th / (1 − α·R·i²·R_th), τ = C·R_th / (1 − α·R·i²·R_th)."""
    th, res = params.thermal, params.motor.resistance_ohm
    gain = th.copper_coefficient_per_k * res * current_a ** 2 * th.resistance_k_per_w
    return (res * current_a ** 2 * th.resistance_k_per_w / (1.0 - gain),
            th.capacitance_j_per_k * th.resistance_k_per_w / (1.0 - gain))


@pytest.mark.parametrize("copper", [True, False])
def test_constant_current_heats_the_winding_as_the_thermal_odes_closed_form(copper):
    """Derating off, a held load at 30 A: from the moment the current is steady the winding follows
    T(t) = T_ss + (T₀ − T_ss)·exp(−t/τ), with the resistance rising as copper's (T_ss 40 + 178 °C,
    τ 105 s) or held (α = 0: T_ss = T_amb + R·i²·R_th = 148 °C, τ = C·R_th = 64 s)."""
    p = _thermal(preset("baseline", **({} if copper else {"copper_coefficient_per_k": 0.0})), False)
    r = run_bench(p, lambda t: 0.0, 60.0, dt=1e-4, load_force=lambda t: _held_load(p, 30.0))
    steady = r.time >= 3.0
    i = r.current[steady]
    assert np.ptp(i) < 1e-3 * abs(i.mean())  # the current is constant
    rise, tau = _steady_rise_and_time_constant(p, i.mean())
    assert (rise, tau) == (pytest.approx(178.0, abs=1.0), pytest.approx(105.0, abs=1.0)) if copper else \
        (pytest.approx(108.0, abs=0.5), pytest.approx(64.0))
    t_ss = p.thermal.ambient_c + rise
    t0, temp0 = r.time[steady][0], r.winding_temperature_c[steady][0]
    closed = t_ss + (temp0 - t_ss) * np.exp(-(r.time[steady] - t0) / tau)
    assert np.max(np.abs(r.winding_temperature_c[steady] - closed)) < 0.01  # °C


def test_above_the_floor_current_the_winding_settles_at_its_limit():
    """A load that needs 45 A, above the 26 A continuous current (the one whose copper loss at the
    limit's resistance holds 155 °C): derated, the winding settles at 155 °C within 1 °C and never
    passes 156 °C; without derating its rising resistance runs it away (past 1000 °C in 600 s)."""
    base = preset("baseline")
    assert base.continuous_current_a == pytest.approx(math.sqrt(115.0 / (1.5 * (1 + 115.0 / 275.0) * 0.08)))
    assert base.continuous_current_a == pytest.approx(26.0, abs=0.05)
    load = _held_load(base, 45.0)
    on = run_bench(_thermal(base, True), lambda t: 0.0, 600.0, dt=2e-4, load_force=lambda t: load)
    assert on.winding_temperature_c.max() <= base.thermal.limit_c + 1.0
    assert abs(on.winding_temperature_c[-1] - base.thermal.limit_c) <= 1.0
    assert abs(on.current[-1]) == pytest.approx(base.continuous_current_a, rel=0.02)  # held at the floor
    off = run_bench(_thermal(base, False), lambda t: 0.0, 600.0, dt=2e-4, load_force=lambda t: load)
    rise, tau = _steady_rise_and_time_constant(base, 45.0)
    assert rise > 2000.0 and tau > 500.0  # 88 % of the heat it sheds comes back as resistance
    assert off.winding_temperature_c[-1] > 1000.0


def test_a_current_step_sags_the_bus_by_i_times_r():
    """Every step: V = V_s − R·I with I = P/V the bus current of the step's power."""
    p = dataclasses.replace(preset("improved"), bus=BusParams(source_resistance_ohm=0.5))
    r = run_bench(p, lambda t: 0.02, 0.5, dt=1e-4)
    v, power = r.bus_voltage, r.electrical_power
    assert v.min() < 299.0  # the step's current draws the bus down
    assert np.allclose(v, 300.0 - 0.5 * power / v, rtol=0, atol=1e-9)
    assert r.bus.voltage_min == pytest.approx(v.min())
    assert r.bus.residual_fraction < 1e-5 and abs(r.energy["residual_fraction"]) < 1e-5


def test_a_draw_past_the_sources_maximum_power_is_counted_and_said():
    """A source V_s behind R delivers at most V_s²/(4R) (at V_s/2); past it no bus voltage holds the
    load's power, and the model's V_s/2 books energy no such source gives. Each such step is
    counted (``bus_overload_fraction``), and a run with any gets a note: on 5 Ω (4.5 kW) the
    baseline's drive overloads it, on the ideal bus never."""
    from suspension import step
    from suspension.eha import EHA

    p = dataclasses.replace(preset("baseline"), bus=BusParams(source_resistance_ohm=5.0))
    eha = EHA(p, 2e-4)  # its record holds its bus (one car of one EHA)
    c, s = eha.coef[0], eha.record[0]
    p_max = 300.0 ** 2 / (4 * 5.0)
    step.bus_step(c, s, 0, 0.9 * p_max)
    assert s["bus_voltage"][0] == pytest.approx(150.0 * (1 + math.sqrt(0.1)), rel=1e-12)
    assert s["bus_overload_steps"][0] == 0
    step.bus_step(c, s, 0, 1.1 * p_max)
    assert s["bus_voltage"][0] == 150.0 and s["bus_overload_steps"][0] == 1 and s["bus_steps"][0] == 2
    for resistance, overloaded in ((5.0, True), (0.0, False)):
        spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=3", "variants=[baseline]", "expect=[]",
                                              f"bus.source_resistance_ohm={resistance}"])
        m = simulate(sc.build_config(spec), sc.build_variant(spec, "baseline"), keep_traces=False).metrics
        notes = sc.result_notes(spec, {"baseline": m})
        assert (m["bus_overload_fraction"] > 0.01) == overloaded
        assert any("the motors drew more than the bus's source can deliver (V_s²/4R = 4.5 kW" in n
                   for n in notes) == overloaded


@pytest.mark.parametrize("bus", [{}, {"source_resistance_ohm": 0.3, "battery_efficiency": 0.9},
                                 {"source_resistance_ohm": 0.3, "regen": "resistor"}])
@pytest.mark.parametrize("name", ["iso8608_c_72kmh", "half_car_pothole_40kmh", "full_car_speed_bump_20kmh"])
def test_the_energy_balance_with_the_bus_closes_in_every_vehicle_run(name, bus):
    sets = ["duration_s=2", "variants=[improved]", "expect=[]", *(f"bus.{k}={v}" for k, v in bus.items())]
    if "bump" in name:
        sets += ["road.x_m=5", "physics_dt_s=2e-4"]
    spec, _ = sc.load(name, sets)
    m = simulate(sc.build_config(spec), sc.build_variant(spec, "improved"), keep_traces=False).metrics
    assert m["bus_energy_residual_fraction"] < 1e-3 and m["eha_energy_residual_fraction"] < 1e-3
    losses = m["bus_source_loss_j"] + m["battery_loss_j"] + m["braking_resistor_energy_j"]
    assert m["bus_energy_j"] == pytest.approx(m["energy_electrical_j"] + losses, rel=1e-9)
    if not bus:  # the ideal bus: no sag, no loss
        assert m["bus_voltage_min_v"] == 300.0 and losses == 0.0
    else:
        assert m["bus_voltage_min_v"] < 300.0 and m["bus_source_loss_j"] > 0.0
    if bus.get("regen") == "resistor" and name == "iso8608_c_72kmh":  # one motor: it burns all it returns
        assert m["braking_resistor_energy_j"] == pytest.approx(m["energy_regenerated_j"], rel=1e-9)


@pytest.mark.slow
def test_lqr_on_class_c_with_derating_keeps_every_winding_at_its_limit_and_costs_comfort():
    spec, _ = sc.load("iso8608_c_72kmh_lqr", ["variants=[baseline,improved]", "expect=[]"])
    off_spec, _ = sc.load("iso8608_c_72kmh_lqr", ["variants=[baseline,improved]", "expect=[]", "derating=off"])
    for name in ("baseline", "improved"):
        on = simulate(sc.build_config(spec), sc.build_variant(spec, name), keep_traces=False).metrics
        off = simulate(sc.build_config(off_spec), sc.build_variant(off_spec, name), keep_traces=False).metrics
        assert off["winding_temperature_peak_c"] > 180.0  # what the drive would do without derating
        assert on["winding_temperature_peak_c"] <= 155.0 + 1.0
        # the run without derating says its winding passed the limit; the one with derating does not
        assert any(n.startswith(f"the winding passed its insulation class's limit (155 °C): {name} ")
                   and n.endswith("(derating: on models it): these figures are of a motor run past its rating")
                   for n in sc.result_notes(off_spec, {name: off}))
        assert not any("insulation" in n for n in sc.result_notes(spec, {name: on}))
        assert on["derated_time_fraction"] > 0.05
        assert on["body_accel_rms"] > off["body_accel_rms"]  # the comfort it could not keep


@pytest.mark.parametrize("setting, field", [("derating=maybe", "derating"), ("bus.regen=capacitor", "bus.regen"),
                                            ("bus.battery_efficiency=1.5", "bus.battery_efficiency"),
                                            ("bus.chopper_threshold_v=250", "chopper_threshold_v"),
                                            ("bus.source_resistance_ohm=.nan", "bus.source_resistance_ohm"),
                                            ("eha.derating_start_c=160", "derating_start_c")])
def test_bad_drive_limit_input_is_one_line_naming_the_field(setting, field, capsys):
    from suspension.cli import main

    assert main(["compare", "iso8608_c_72kmh", "--set", setting]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err and "Traceback" not in err


@pytest.mark.parametrize("delay", [0, 1])
def test_the_current_loop_with_and_without_its_computation_delay_is_the_discrete_pi_loop(delay):
    """A rotor held still (its inertia 1e5×) under a force demand: the current loop alone acts on the
    winding, L·di/dt = U − R·i. Its response to the speed loop's current references is the discrete
    loop's, written here apart: the winding's exact ZOH over each 0.2 ms tick, the PI (K_p = L·ω_c,
    K_i = R·ω_c) and, with the drive's computation delay, the voltage of tick k applied at tick
    k + 1. The delay costs phase: to the same 50 A reference the loop overshoots 2.7 % with it and
    0.4 % without (its forward-Euler integral does not cancel the winding's pole exactly)."""
    from suspension.eha import EHA, preset

    dt = 2e-4
    params = preset("baseline", inertia_scale=1e5, copper_coefficient_per_k=0.0, current_loop_delay_periods=delay)
    eha = EHA(params, dt, mode="force")
    ours, references = [], []
    for _ in range(30):
        eha.step(5000.0, piston_velocity=0.0)
        ours.append(eha.current)
        references.append(float(eha.record[0]["i_ref"][0]))
    m, d = params.motor, eha.drive
    a = math.exp(-m.resistance_ohm * dt / m.inductance_h)
    b = (1.0 - a) / m.resistance_ohm
    i, integral, pending, loop = 0.0, 0.0, 0.0, []
    for i_ref in references:
        error = i_ref - i
        u = d.kp_i * error + integral
        integral += d.ki_i * error * dt
        applied, pending = (pending, u) if delay else (u, u)
        i = a * i + b * applied
        loop.append(i)
    assert np.allclose(ours, loop, rtol=1e-6, atol=1e-6)
    assert references[:15] == [d.i_max] * 15  # held at the peak current while the rise lasts
    overshoot = max(ours[:15]) / d.i_max - 1
    assert (0.02 < overshoot < 0.035) if delay else (0.0 < overshoot < 0.006)
    assert (ours[0] == 0.0) == bool(delay)
