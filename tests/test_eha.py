"""EHA model: the paper's analytic figures, limits, energy balance, convergence, variant ordering."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from suspension.eha import EHA, ParameterError, preset
from suspension.eha.analysis import analyze, power_demand
from suspension.eha.bench import bandwidths, frequency_response, sine_test, step_test
from suspension.eha.model import continuous_matrices, zoh
from suspension.eha.params import HydraulicParams, MotorParams


def test_paper_section_2_3_figures():
    out = analyze(preset("baseline"))
    assert out["motor_natural_frequency_hz"] == pytest.approx(19.3, abs=0.05)
    assert out["motor_only_natural_frequency_hz"] == pytest.approx(22.6, abs=0.05)
    assert out["open_loop_gain_m_per_rad"] == pytest.approx(2.11e-4, rel=2e-3)
    # Eq. 5 honestly from Table 1 (M = 2000 kg): about 30 Hz, not the paper's "above 250 Hz".
    h = preset("baseline").hydraulic
    stiffness = h.bulk_modulus_pa * (h.piston_area_m2 ** 2 + h.piston_damping_n_s_per_m * h.total_leakage)
    expected = math.sqrt(stiffness / (2000 * h.cylinder_volume_m3)) / (2 * math.pi)
    assert out["hydraulic_natural_frequency_hz"] == pytest.approx(expected, rel=1e-6)
    assert 29 < out["hydraulic_natural_frequency_hz"] < 32
    pd = out["power_demand"]
    assert pd["motor_speed_rpm"] == pytest.approx(1898.4, abs=0.5)
    assert pd["motor_torque_nm"] == pytest.approx(15.0, abs=0.05)
    assert pd["actuator_torque_nm"] == pytest.approx(1.115, abs=0.005)
    assert pd["motor_power_w"] == pytest.approx(1490, rel=1e-3)
    assert pd["actuator_power_w"] == pytest.approx(110.8, rel=1e-3)


def test_power_demand_scales_with_frequency_powers():
    p = preset("baseline")
    a, b = power_demand(p, 5.0), power_demand(p, 10.0)
    assert b["motor_speed_rpm"] / a["motor_speed_rpm"] == pytest.approx(2.0)
    assert b["motor_torque_nm"] / a["motor_torque_nm"] == pytest.approx(4.0)
    assert b["motor_power_w"] / a["motor_power_w"] == pytest.approx(8.0)


def test_presets_apply_the_papers_changes():
    base, imp = preset("baseline"), preset("improved")
    assert imp.motor.inertia == pytest.approx(0.46 * base.motor.inertia)
    assert imp.motor.peak_torque_nm == 20.0 and base.motor.peak_torque_nm == 10.0
    assert preset("inertia_30").motor.inertia == pytest.approx(0.7 * 1.2e-3)
    assert preset("baseline", peak_torque_nm=15.0).motor.current_limit_a == pytest.approx(75.0)


@pytest.mark.parametrize("make, match", [
    (lambda: MotorParams(motor_inertia_kg_m2=-1e-3), "motor_inertia_kg_m2 must be a finite number > 0"),
    (lambda: HydraulicParams(piston_area_m2=0.0), "piston_area_m2 must be a finite number > 0"),
    (lambda: preset("turbo"), "unknown EHA preset 'turbo'; allowed: baseline, improved"),
    (lambda: preset("baseline", inertia=2), "unknown EHA parameter 'inertia'"),
    (lambda: HydraulicParams(reservoir_pressure_pa=1e3), "must exceed vapour_pressure_pa"),
])
def test_bad_parameters_fail_clearly(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_zoh_core_matches_continuous_ode():
    """With the inputs held, the discrete core equals the ODE's exact solution."""
    p = preset("baseline")
    a, b = continuous_matrices(p, load_mass_kg=2000.0)
    dt = 2e-4
    ad, bd = zoh(a, b, dt)
    u = np.array([40.0, 3000.0])
    x = np.zeros(5)
    for _ in range(200):
        x = ad @ x + bd @ u
    sol = solve_ivp(lambda t, s: a @ s + b @ u, (0, 200 * dt), np.zeros(5), rtol=1e-11, atol=1e-14, method="Radau")
    np.testing.assert_allclose(x, sol.y[:, -1], rtol=1e-6, atol=1e-9)


def test_rate_not_multiple_of_step_is_refused():
    with pytest.raises(ValueError, match="integer multiple"):
        EHA(preset("baseline"), 3e-4)


def test_thermal_model_reaches_closed_form_steady_state():
    p = preset("baseline")
    eha = EHA(p, 2e-4, mode="force", load_mass_kg=2000.0)
    # Hold the piston at a wall of load force: a constant force demand means a constant current.
    for _ in range(int(2.0 / 2e-4)):
        eha.step(2.0e4, load_force=2.0e4)
    i = eha.current
    tau = p.thermal.resistance_k_per_w * p.thermal.capacitance_j_per_k
    steady = p.thermal.ambient_c + p.motor.resistance_ohm * i ** 2 * p.thermal.resistance_k_per_w
    # After 2 s of a 64 s time constant with nearly constant copper loss:
    expected = steady + (p.thermal.ambient_c - steady) * math.exp(-2.0 / tau)
    assert eha.winding_temperature_c == pytest.approx(expected, rel=0.02)
    assert eha.winding_temperature_c > p.thermal.ambient_c


def test_relief_valve_caps_pressure_and_books_its_loss():
    """A strut pushed in at 0.2 m/s with the pump stopped: pressure stops at relief, energy balances."""
    p = preset("baseline", speed_bandwidth_hz=25.0)
    eha = EHA(p, 1e-4, mode="force")
    peak = 0.0
    for _ in range(2000):
        eha.step(0.0, piston_velocity=-0.2)  # the drive asks for zero force, but the rotor lags
        peak = max(peak, abs(eha.pressure))
    assert peak <= p.hydraulic.relief_pressure * (1 + 1e-12)
    assert eha.energy.relief_loss > 0
    # The relief valve's kink is the worst case for the trapezoidal power integrals.
    assert eha.energy.residual_fraction < 2e-3


@pytest.fixture(scope="module")
def step_kpis():
    return {(name, a): step_test(preset(name), a) for name in ("baseline", "improved") for a in (0.02, 0.04)}


def test_step_improved_settles_faster_without_more_overshoot(step_kpis):
    for a in (0.02, 0.04):
        (_, base), (_, imp) = step_kpis[("baseline", a)], step_kpis[("improved", a)]
        assert imp["settling_time_s"] < 0.9 * base["settling_time_s"]
        assert imp["overshoot_pct"] <= base["overshoot_pct"]
        assert base["rise_time_s"] > 0 and imp["rise_time_s"] > 0
        assert 0 < imp["disturbance_peak_m"] < 1e-3


def test_energy_balance_closes_on_the_bench(step_kpis):
    for result, _ in step_kpis.values():
        assert result.energy["residual_fraction"] < 1e-3
        assert result.energy["electrical_in_j"] > result.energy["copper_loss_j"] > 0


def test_sine_improved_has_less_lag_and_error():
    _, base = sine_test(preset("baseline"), 0.01, 2.0)
    _, imp = sine_test(preset("improved"), 0.01, 2.0)
    assert imp["phase_lag_deg"] < base["phase_lag_deg"]
    assert imp["max_tracking_error_m"] < 0.9 * base["max_tracking_error_m"]
    assert imp["rms_tracking_error_m"] <= base["rms_tracking_error_m"]


def test_halving_the_step_changes_kpis_well_under_one_percent():
    p = preset("baseline")
    _, k1 = step_test(p, 0.02, duration_s=3.0, dt=1e-4)
    _, k2 = step_test(p, 0.02, duration_s=3.0, dt=5e-5)
    for key in ("rise_time_s", "settling_time_s", "disturbance_peak_m"):
        assert k2[key] == pytest.approx(k1[key], rel=5e-3), key
    assert k2["overshoot_pct"] == pytest.approx(k1["overshoot_pct"], abs=0.05)


def test_large_signal_phase_bandwidth_is_clearly_wider_for_improved():
    f = np.array([4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0])
    base = bandwidths(frequency_response(preset("baseline"), 0.75e-3, f, cycles=6, min_duration_s=0.8))
    imp = bandwidths(frequency_response(preset("improved"), 0.75e-3, f, cycles=6, min_duration_s=0.8))
    assert imp["phase_90_hz"] > 1.5 * base["phase_90_hz"]


def test_the_stepped_sine_reports_each_frequency_as_it_goes():
    """`eha bode` draws its progress bar from this callback."""
    import numpy as np

    from suspension.eha.bench import frequency_response

    seen = []
    out = frequency_response(preset("improved"), 1e-6, np.array([2.0, 5.0]), min_duration_s=0.2, cycles=2,
                             on_frequency=lambda: seen.append(1))
    assert len(seen) == 2 and out["gain"].shape == (2,)


def test_refining_the_bode_grid_at_its_corners_moves_the_bandwidth_towards_a_dense_scan():
    """The −3 dB and −90° frequencies read from the coarse grid plus points inside the crossing
    intervals are closer to those of a dense scan than the coarse grid's alone."""
    import numpy as np

    from suspension.eha.bench import bandwidths, frequency_response, refined_response

    coarse_f = np.array([2.0, 5.0, 10.0, 20.0, 40.0])
    params = preset("baseline")
    dense = bandwidths(frequency_response(params, 1e-6, np.geomspace(10.0, 40.0, 41)))
    coarse = bandwidths(frequency_response(params, 1e-6, coarse_f))
    refined_run = refined_response(params, 1e-6, coarse_f)
    refined = bandwidths(refined_run)
    assert refined_run["frequency_hz"].size == coarse_f.size + 8 and np.all(np.diff(refined_run["frequency_hz"]) > 0)
    for key in ("bandwidth_hz", "phase_90_hz"):
        assert abs(refined[key] - dense[key]) < abs(coarse[key] - dense[key]), key
        assert refined[key] == pytest.approx(dense[key], rel=0.01), key
