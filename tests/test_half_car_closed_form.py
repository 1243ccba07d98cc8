"""The passive half car against the textbook 4-DOF linear model: body heave and pitch (pitch
inertia exactly ``pitch_inertia_kg_m2``), two unsprung masses moving vertically, the rear road
input delayed by wheelbase/speed; RMS by the spectral integral of |H_f + H_r·e^(−iωL/V)|²·G_z."""

import math

import numpy as np
import pytest

from suspension.control import Skyhook
from suspension.road import ISO8608, RoadProfile
from suspension.sim import SimConfig, Variant, simulate
from suspension.vehicle import VehicleParams, pitch_inertia


def four_dof_rms(p: VehicleParams, road: ISO8608, speed: float) -> dict[str, float]:
    """Heave acceleration at the CG (m/s²) and pitch acceleration (rad/s²) RMS of the linear model.

    States x = [z, θ, z_f, z_r] (θ nose down, the front mount at +a): mount heights z − a·θ and
    z + b·θ; strut force F_k = k_s(z_wk − z_mk) + c(ż_wk − ż_mk) up on the body."""
    m, i_p = 2 * p.sprung_mass_kg, pitch_inertia("half_car", p)
    mu, ks, c, kt = p.unsprung_mass_kg, p.spring_stiffness_n_per_m, p.damping_n_s_per_m, p.tyre_stiffness_n_per_m
    a = p.front_arm_m
    b = p.wheelbase_m - a
    arms = np.array([a, -b])
    # Mount height k = z − arm_k·θ: its gradient in x.
    mount = np.array([[1.0, -arms[0], 0.0, 0.0], [1.0, -arms[1], 0.0, 0.0]])
    wheel = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    strut = wheel - mount  # F = ks·strut·x + c·strut·ẋ
    mass = np.diag([m, i_p, mu, mu])
    # Generalised forces of the strut forces: up on the body (heave +F, pitch −arm·F), down on each wheel.
    gen = np.array([[1.0, 1.0], [-arms[0], -arms[1]], [-1.0, 0.0], [0.0, -1.0]])
    stiff = -gen @ (ks * strut) + np.diag([0.0, 0.0, kt, kt])  # M ẍ + C ẋ + K x = B u
    damp = -gen @ (c * strut)
    tyre_in = np.array([[0.0, 0.0], [0.0, 0.0], [kt, 0.0], [0.0, kt]])
    f = np.linspace(road.n_min * speed, road.n_max * speed, 60000)
    w = 2 * np.pi * f
    delay = np.exp(-1j * w * p.wheelbase_m / speed)  # the rear wheel meets the road L/V later
    g_time = road.psd(f / speed) / speed  # displacement PSD in time, m²/Hz
    heave = np.empty(f.size, complex)
    pitch = np.empty(f.size, complex)
    for k, wk in enumerate(w):
        x = np.linalg.solve(-wk * wk * mass + 1j * wk * damp + stiff, tyre_in @ np.array([1.0, delay[k]]))
        heave[k], pitch[k] = -wk * wk * x[0], -wk * wk * x[1]
    df = f[1] - f[0]
    return {"heave": math.sqrt(np.sum(np.abs(heave) ** 2 * g_time) * df),
            "pitch": math.sqrt(np.sum(np.abs(pitch) ** 2 * g_time) * df)}


@pytest.mark.slow
@pytest.mark.parametrize("cg_to_front_m", [None, 1.5])  # centred, and an off-centre CG (a ≠ L/2)
def test_passive_half_car_matches_the_4dof_closed_form(cg_to_front_m):
    speed, duration = 20.0, 300.0
    p = VehicleParams(cg_to_front_m=cg_to_front_m)
    got = {"heave": [], "pitch": []}
    for seed in (1, 2):
        iso = ISO8608(road_class="C", seed=seed)
        road = RoadProfile([iso], -p.wheelbase_m - 10.0, speed * duration + 10.0, fade_in_m=0.0)
        cfg = SimConfig(model="half_car", vehicle=p, controller=Skyhook(), road=road, speed_m_s=speed,
                        duration_s=duration)
        m = simulate(cfg, Variant("passive", "passive"), keep_traces=False).metrics
        assert m["end_stop_time_fraction"] < 1e-3 and m["tyre_liftoff_fraction"] < 1e-3  # nearly linear
        got["heave"].append(m["body_accel_rms"])
        got["pitch"].append(m["pitch_accel_rms"])
    expected = four_dof_rms(p, ISO8608(road_class="C"), speed)
    assert np.mean(got["heave"]) == pytest.approx(expected["heave"], rel=0.01)
    assert np.mean(got["pitch"]) == pytest.approx(expected["pitch"], rel=0.01)


def test_a_pitch_inertia_below_what_the_wheels_add_is_refused():
    from suspension import scenario as sc

    with pytest.raises(sc.ScenarioError, match=r"pitch_inertia_kg_m2 = 100 kg·m² is less than the 150 kg·m²"):
        sc.load("half_car_iso8608_c_72kmh", ["vehicle.pitch_inertia_kg_m2=100"])
    sc.load("iso8608_c_72kmh", ["vehicle.pitch_inertia_kg_m2=100"])  # the quarter car does not pitch
