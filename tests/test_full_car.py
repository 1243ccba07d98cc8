"""The full car: it reduces to the half car, matches the 7-DOF linear spectral answer, rests on the
lever-arm loads, and its anti-roll bars, two-track roads and LQR do what they say."""

import math

import numpy as np
import pytest

from suspension import scenario as sc
from suspension.cli import main
from suspension.control import LQR, Skyhook, design_full_car_lqr
from suspension.eha import preset
from suspension.linear import full_car
from suspension.road import ISO8608, RightTrack, RoadProfile, Bump
from suspension.sim import SimConfig, Variant, simulate
from suspension.vehicle import VehicleParams

G = 9.81
SPEED = 20.0
CORNERS = ("_fl", "_fr", "_rl", "_rr")


def _config(model, p, road, duration, road_right=None, controller=None):
    return SimConfig(model=model, vehicle=p, controller=controller or Skyhook(), road=road, speed_m_s=SPEED,
                     duration_s=duration, road_right=road_right)


@pytest.mark.parametrize("variant", [Variant("passive", "passive"), Variant("improved", "eha", preset("improved"))])
def test_the_full_car_on_identical_tracks_is_the_half_car(variant):
    """No roll input, no bars, a centred CG: heave and pitch equal the half car's with the same
    per-axle values (here the rear axle is stiffer than the front), and the body does not roll."""
    p = VehicleParams(rear_spring_stiffness_n_per_m=1.8e5, rear_damping_n_s_per_m=9.5e3)
    road = RoadProfile([ISO8608("C", seed=4)], -10.0, SPEED * 10.0 + 10.0)
    half = simulate(_config("half_car", p, road, 10.0), variant, keep_traces=False).metrics
    full = simulate(_config("full_car", p, road, 10.0), variant, keep_traces=False).metrics
    for key in ("body_accel_rms", "body_accel_wk_rms", "pitch_accel_rms", "pitch_accel_wd_rms"):
        assert full[key] == pytest.approx(half[key], rel=5e-3), key
    for axle in ("front", "rear"):
        for side in "lr":
            for key in ("suspension_travel_rms", "tyre_load_rms"):
                assert full[f"{key}_{axle[0]}{side}"] == pytest.approx(half[f"{key}_{axle}"], rel=5e-3)
    assert full["roll_angle_rms"] < 1e-9 and full["roll_accel_rms"] < 1e-9
    if variant.kind == "eha":  # four motors where the half car has two: twice the energy
        assert full["energy_electrical_j"] == pytest.approx(2 * half["energy_electrical_j"], rel=5e-3)


def seven_dof_rms(p: VehicleParams, road: ISO8608, coherence) -> dict[str, float]:
    """RMS of the linear full car (``linear.full_car``) on two tracks of ``road``'s PSD with
    coherence γ(n) (``coherence(n)``), the rear wheels delayed by wheelbase/speed: the integral over
    frequency of H·S·Hᴴ with S the four inputs' cross-spectral matrix."""
    car = full_car(p)
    f = np.linspace(road.n_min * SPEED, road.n_max * SPEED, 20000)
    n = f / SPEED
    g = road.psd(n) / SPEED  # one track's displacement PSD in time, m²/Hz
    gamma = coherence(n)
    tyre = np.zeros((7, 4))
    tyre[3:, :] = np.diag(car.tyre_stiffness)
    track = np.array([0, 1, 0, 1])  # fl, fr, rl, rr: left, right, left, right
    lag = np.array([0.0, 0.0, 1.0, 1.0]) * p.wheelbase_m / SPEED
    names = ["heave", "pitch", "roll"] + [f"travel{c}" for c in CORNERS] + [f"tyre{c}" for c in CORNERS]
    power = dict.fromkeys(names, 0.0)
    for fk, gk, yk in zip(f, g, gamma):
        w = 2 * np.pi * fk
        coh = np.where(track[:, None] == track[None, :], 1.0, yk)
        delay = np.exp(-1j * w * lag)
        s_in = gk * coh * np.outer(delay, delay.conj())
        h = np.linalg.solve(-w * w * car.mass + 1j * w * car.damping + car.stiffness, tyre)  # q per road input
        out = np.vstack([-w * w * h[:3], car.travel @ h, np.diag(car.tyre_stiffness) @ (np.eye(4) - h[3:])])
        spectra = np.real(np.einsum("ij,jk,ik->i", out, s_in, out.conj()))
        for name, value in zip(names, spectra):
            power[name] += value
    df = f[1] - f[0]
    return {k: math.sqrt(max(v, 0.0) * df) for k, v in power.items()}  # (a nil spectrum may round below 0)


@pytest.mark.slow
@pytest.mark.parametrize("left_right, bar", [("independent", 0.0), ("coherent", 0.0), ("independent", 3e5)])
def test_passive_full_car_matches_the_7dof_closed_form(left_right, bar):
    """Also with anti-roll bars on both axles: MuJoCo's tendons against the linear model's K_bar."""
    p = VehicleParams(front_anti_roll_n_m_per_rad=bar, rear_anti_roll_n_m_per_rad=bar)
    duration = 150.0
    left = ISO8608(road_class="C", seed=5)
    right = RightTrack(left, left_right, p.track_width_m)
    extent = (-p.wheelbase_m - 10.0, SPEED * duration + 10.0)
    road_l = RoadProfile([left], *extent, fade_in_m=0.0)
    road_r = RoadProfile([right], *extent, fade_in_m=0.0)
    m = simulate(_config("full_car", p, road_l, duration, road_r), Variant("passive", "passive"),
                 keep_traces=False).metrics
    assert m["end_stop_time_fraction"] < 1e-3 and m["tyre_liftoff_fraction"] < 1e-3  # nearly linear
    want = seven_dof_rms(p, left, right.coherence)
    got = {"heave": m["body_accel_rms"], "pitch": m["pitch_accel_rms"], "roll": m["roll_accel_rms"],
           **{f"travel{c}": m[f"suspension_travel_rms{c}"] for c in CORNERS},
           **{f"tyre{c}": m[f"tyre_load_rms{c}"] for c in CORNERS}}
    for key in want:
        assert got[key] == pytest.approx(want[key], rel=0.05), key


def test_corner_loads_from_an_off_centre_cg_are_the_lever_arm_values():
    """At rest on a flat road, with the CG ahead of mid-wheelbase and left of the centre line (and a
    roll bar, which must carry nothing), each tyre carries W·(b/L)·(t/2 ± y)/t plus its wheel."""
    a, y, t, L, ms, mu = 1.5, 0.3, 2.0, 3.8, 2000.0, 300.0
    p = VehicleParams(cg_to_front_m=a, cg_lateral_m=y, front_anti_roll_n_m_per_rad=2e5)
    flat = RoadProfile([], -10.0, 100.0)
    r = simulate(_config("full_car", p, flat, 2.0), Variant("passive", "passive"))
    weight = 4 * ms * G
    b = L - a
    want = {"_fl": weight * b / L * (t / 2 + y) / t, "_fr": weight * b / L * (t / 2 - y) / t,
            "_rl": weight * a / L * (t / 2 + y) / t, "_rr": weight * a / L * (t / 2 - y) / t}
    for c, load in want.items():
        assert r.signals[f"tyre_load{c}"][-1] == pytest.approx(load + mu * G, rel=1e-6), c
        assert r.info[f"tyre_load_static_corner_n{c}"] == pytest.approx(load + mu * G, rel=1e-12)
        assert np.max(np.abs(r.signals[f"suspension_travel{c}"])) < 1e-9  # at mid-stroke, bar unloaded
    assert np.max(np.abs(r.signals["roll"])) < 1e-9 and np.max(np.abs(r.signals["pitch"])) < 1e-9


def test_an_anti_roll_bar_couples_the_wheels_of_its_axle():
    """A one-sided pothole with bars on both axles: the bar lifts the opposite wheel (more of its
    travel) and, stiffening the road-to-body roll path, passes more of the hit into body roll —
    a bar cuts roll from moments on the body (cornering), not from one-sided road inputs."""
    base = ["duration_s=4", "road.events.0.x_m=20", "road.class=A", "variants=[passive]", "expect=[]"]
    without = _scenario_metrics("full_car_pothole_left_40kmh", [*base, "vehicle.front_anti_roll_n_m_per_rad=0"])
    with_bar = _scenario_metrics("full_car_pothole_left_40kmh", [*base, "vehicle.front_anti_roll_n_m_per_rad=3e5",
                                                                 "vehicle.rear_anti_roll_n_m_per_rad=3e5"])
    assert with_bar["suspension_travel_max_fr"] > 1.1 * without["suspension_travel_max_fr"]
    assert with_bar["suspension_travel_max_rr"] > 1.05 * without["suspension_travel_max_rr"]
    assert with_bar["roll_angle_rms"] > 1.1 * without["roll_angle_rms"]


def _scenario_metrics(name, sets, variant="passive"):
    spec, _ = sc.load(name, sets)
    return simulate(sc.build_config(spec), sc.build_variant(spec, variant), keep_traces=False).metrics


def test_a_left_pothole_meets_only_the_left_wheels():
    spec, _ = sc.load("full_car_pothole_left_40kmh", ["duration_s=4", "road.events.0.x_m=20", "road.class=A",
                                                      "road.left_right=identical"])
    left, right = sc.build_roads(spec)
    x = np.linspace(19.0, 22.0, 601)
    assert left.height(x).min() < -0.035  # the 50 mm dip under a 0.2 m tyre patch (on a class A road)
    assert right.height(x).min() > -0.01
    both, no_right = sc.build_roads(sc.load("full_car_pothole_left_40kmh", ["road.events.0.side=both",
                                                                             "road.left_right=identical"])[0])
    assert no_right is None  # the same road on both tracks: one profile


def test_the_tracks_coherence_is_the_documented_function():
    x = np.arange(0.0, 2 ** 17 * 0.05, 0.05)
    iso = ISO8608("C", seed=7, amplitudes="rayleigh")
    left = iso.generate(x)[0]
    right_track = RightTrack(iso, "coherent", track_width_m=2.0, coherence_length_m=5.0)
    right = right_track.generate(x)[0]
    from scipy.signal import csd, welch

    n, s_lr = csd(left, right, fs=20.0, nperseg=4096)
    _, s_ll = welch(left, fs=20.0, nperseg=4096)
    for n0 in (0.05, 0.1, 0.2, 0.4):
        band = (n > 0.8 * n0) & (n < 1.25 * n0)
        ratio = np.mean(np.real(s_lr[band])) / np.mean(s_ll[band])
        assert ratio == pytest.approx(float(right_track.coherence(n0)), abs=0.08), n0
    independent = RightTrack(iso, "independent").generate(x)[0]
    assert abs(np.corrcoef(left, independent)[0, 1]) < 0.1
    assert float(right_track.coherence(0.0)) == 1.0


def test_a_two_track_csv_feeds_each_side(tmp_path):
    path = tmp_path / "two.csv"
    xs = np.arange(-10.0, 200.0, 0.5)
    rows = "\n".join(f"{x:g},{0.01 * math.sin(x):.6f},{-0.02 * math.sin(x):.6f}" for x in xs)
    path.write_text("x_m,z_left_m,z_right_m\n" + rows + "\n")
    spec, _ = sc.load("full_car_iso8608_c_72kmh", ["road.type=csv", f"road.csv={path}", "duration_s=1"])
    left, right = sc.build_roads(spec)
    x = np.array([10.0, 11.5])  # nodes of the file
    assert left.height(x) == pytest.approx(0.01 * np.sin(x), abs=1e-6)
    assert right.height(x) == pytest.approx(-0.02 * np.sin(x), abs=1e-6)
    half, _ = sc.load("half_car_iso8608_c_72kmh", ["road.type=csv", f"road.csv={path}", "duration_s=1"])
    assert sc.build_road(half).height(x) == pytest.approx(0.01 * np.sin(x), abs=1e-6)  # a one-track car: left


def test_a_sided_event_on_a_one_track_car_is_refused(capsys):
    assert main(["compare", "half_car_pothole_40kmh", "--set", "road.events.0.side=left"]) == 2
    err = capsys.readouterr().err.strip()
    assert "road.events.0.side = 'left' needs model full_car" in err and "allowed here: both" in err
    assert len(err.splitlines()) == 1


def test_the_full_car_lqr_is_stable_and_beats_passive():
    p = VehicleParams()
    law = design_full_car_lqr(LQR(), p)
    gain = np.array(law.gain_matrix)
    assert gain.shape == (4, 15)
    car = full_car(p)
    a, b = car.state_space()
    # u = −G·y with y the measures; on a flat road y = M·x (travels T·q, deflections −w, rates).
    measures = np.zeros((15, 14))
    measures[:4, :7] = car.travel
    measures[4:8, 3:7] = -np.eye(4)
    measures[8:11, 7:10] = np.eye(3)
    measures[11:, 10:] = np.eye(4)
    assert np.max(np.linalg.eigvals(a - b @ gain @ measures).real) < 0
    sets = ["duration_s=10", "controller.type=lqr"]
    passive = _scenario_metrics("full_car_iso8608_c_72kmh", sets, "passive")
    ideal = _scenario_metrics("full_car_iso8608_c_72kmh", sets, "ideal")
    assert ideal["body_accel_rms"] < 0.9 * passive["body_accel_rms"]
    assert ideal["seat_accel_wk_rms"] < passive["seat_accel_wk_rms"]


def test_a_right_bump_rolls_the_body_the_other_way():
    p = VehicleParams()
    flat = RoadProfile([], -10.0, 100.0)
    bump = RoadProfile([Bump(x_m=10.0, height_m=0.03, length_m=1.0)], -10.0, 100.0)
    r = simulate(_config("full_car", p, flat, 1.0, road_right=bump), Variant("passive", "passive"))
    roll = r.signals["roll"]
    first = roll[np.flatnonzero(np.abs(roll) > 1e-4)[0]]
    assert first < 0 and roll.min() < -1e-3  # the right side rises first: roll + is left side up


def test_the_python_api_and_the_report_name_the_four_corners(tmp_path):
    import suspension

    with pytest.warns(UserWarning, match=r"road.events.0 \(pothole at x_m = 30 m\) lies beyond the run's 5.56 m"):
        run = suspension.simulate("full_car_pothole_left_40kmh", "improved", duration_s=0.5)  # short: no pothole
    for corner in CORNERS:
        assert run.traces[f"suspension/travel{corner}"].shape == run.time.shape
        assert f"tyre_load_rms{corner}" in run.metrics
    assert {"comfort/roll_accel", "comfort/seat_accel", "body/roll"} <= set(run.traces)
    report = tmp_path / "r.html"
    assert main(["compare", "full_car_pothole_left_40kmh", "--duration", "0.5", "--variants", "passive,improved",
                 "--skip-expect", "--report", str(report)]) == 0
    text = report.read_text()
    assert "Roll and seat acceleration" in text and "roll_accel_rms" in text


@pytest.mark.parametrize("sets, match", [
    (["vehicle.cg_lateral_m=1.2"], r"vehicle.cg_lateral_m must lie within ±track_width_m/2 = ±1 m"),
    (["vehicle.roll_inertia_kg_m2=200"], r"roll_inertia_kg_m2 = 200 kg·m² is less than the 300 kg·m²"),
    (["road.left_right=mirrored"], r"road.left_right"),
    (["vehicle.front_anti_roll_n_m_per_rad=-1"], r"front_anti_roll_n_m_per_rad"),
    (["seat.x_m=.nan"], r"seat.x_m"),
])
def test_bad_full_car_input_is_one_line_naming_the_field(sets, match, capsys):
    assert main(["compare", "full_car_iso8608_c_72kmh", *(f"--set={s}" for s in sets)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert __import__("re").search(match, err), err


def test_the_road_export_of_a_full_car_has_both_tracks_and_reads_back(tmp_path):
    out = tmp_path / "two.csv"
    assert main(["road", "full_car_iso8608_c_72kmh", "--length-m", "60", "--out", str(out)]) == 0
    assert out.read_text().splitlines()[0] == "x_m,z_left_m,z_right_m"
    spec, _ = sc.load("full_car_iso8608_c_72kmh", ["duration_s=2"])
    left, right = sc.build_roads(spec)
    back, _ = sc.load("full_car_iso8608_c_72kmh", ["duration_s=2", "road.type=csv", f"road.csv={out}"])
    back_left, back_right = sc.build_roads(back)
    x = np.arange(100, 800) * 0.05  # on the road grid's 5 cm nodes (between them a CSV is re-interpolated)
    assert back_left.height(x) == pytest.approx(left.height(x), abs=1e-9)
    assert back_right.height(x) == pytest.approx(right.height(x), abs=1e-9)
    assert np.max(np.abs(left.height(x) - right.height(x))) > 1e-3  # two tracks, not one
