"""Roads against ISO 8608 and metrics against ISO 2631-1 and closed forms."""

import math

import numpy as np
import pytest
from scipy import signal

from suspension import metrics
from suspension.metrics import Result, comfort_label, mtvv, rms, vdv, weighting_gain, weighting_sos
from suspension.road import (ISO8608, ISO8608_GD_N0, Bump, Pothole, RoadError, RoadProfile, Step, Sweep,
                             RightTrack, read_profile_csv)


def _welch_fit(road: ISO8608, length_m: float = 20000.0, dx: float = 0.05):
    prof = RoadProfile([road], 0.0, length_m, dx=dx, fade_in_m=0.0)
    n, g = signal.welch(prof.z, fs=1 / dx, nperseg=2 ** 14)
    band = (n >= 0.02) & (n <= 2.0)
    slope, intercept = np.polyfit(np.log10(n[band]), np.log10(g[band]), 1)
    level_n0 = 10 ** (intercept + slope * np.log10(0.1))
    return level_n0, slope


@pytest.mark.parametrize("road_class", list("ABCDEFGH"))
def test_psd_level_and_slope_match_class(road_class):
    level, slope = _welch_fit(ISO8608(road_class=road_class, seed=7))
    assert level == pytest.approx(ISO8608_GD_N0[road_class], rel=0.15)
    assert slope == pytest.approx(-2.0, abs=0.1)


@pytest.mark.parametrize("w", [1.5, 2.5, 3.0])
def test_psd_slope_for_other_waviness(w):
    level, slope = _welch_fit(ISO8608(road_class="C", waviness=w, seed=3))
    assert slope == pytest.approx(-w, abs=0.1)
    assert level == pytest.approx(ISO8608_GD_N0["C"], rel=0.15)


def test_same_seed_same_road_different_seed_uncorrelated():
    # 20 km: about 200 of the longest (91 m) wavelengths, so chance correlation has a spread of ~0.05.
    a = RoadProfile([ISO8608(seed=1)], 0, 20000).z
    b = RoadProfile([ISO8608(seed=1)], 0, 20000).z
    c = RoadProfile([ISO8608(seed=2)], 0, 20000).z
    assert np.array_equal(a, b)
    assert abs(np.corrcoef(a, c)[0, 1]) < 0.15


def test_a_longer_road_extends_a_shorter_one_point_for_point():
    """The random profile is a function of absolute x: extent and start do not change it."""
    x = np.arange(-4.0, 900.0, 0.013)
    for amplitudes in ("fixed", "rayleigh"):
        road = ISO8608(seed=5, amplitudes=amplitudes)
        short = RoadProfile([road], -5.0, 1000.0, fade_in_m=0.0).height_slope(x)
        long_ = RoadProfile([road], -8.8, 9000.0, fade_in_m=0.0).height_slope(x)  # crosses tile joins
        np.testing.assert_array_equal(short[0], long_[0])
        np.testing.assert_array_equal(short[1], long_[1])


def test_rayleigh_amplitudes_give_the_gaussian_seed_to_seed_spread():
    """Over a length L a Gaussian road's mean square m has var(m) = (1/L)·∫Gd(n)² dn. Fixed
    amplitudes spread less (measured 85 % of it at 2 km), as they leave out the amplitudes' own scatter."""
    length, dx = 2000.0, 0.05
    road = ISO8608(road_class="C")
    n = np.linspace(road.n_min, road.n_max, 200_001)
    gd = road.psd(n)
    mean_sq = np.trapezoid(gd, n)
    expected = math.sqrt(np.trapezoid(gd ** 2, n) / length) / (2 * math.sqrt(mean_sq))  # std of the RMS
    spread = {}
    for amplitudes in ("fixed", "rayleigh"):
        rms_ = [rms(RoadProfile([ISO8608(road_class="C", seed=s, amplitudes=amplitudes)], 0.0, length, dx=dx,
                                fade_in_m=0.0).z) for s in range(50)]
        spread[amplitudes] = np.std(rms_, ddof=1)
        assert np.mean(rms_) == pytest.approx(math.sqrt(mean_sq), rel=0.1)
    assert spread["rayleigh"] == pytest.approx(expected, rel=0.2)
    assert spread["fixed"] < spread["rayleigh"]


def test_slope_is_the_derivative_of_height():
    prof = RoadProfile([ISO8608(seed=4), Bump(x_m=50), Pothole(x_m=80), Step(x_m=120), Sweep(x_m=150)], 0, 600)
    x = np.arange(0.0, 600.0, 0.002)
    z, slope = prof.height_slope(x)
    # Slopes jump at event edges, so compare the integral of the slope with the height instead;
    # each kink costs the trapezoid at most slope·dx/2 (5e-4 m at the bump's edge).
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * 0.002)])
    assert np.max(np.abs(integral - (z - z[0]))) < 1e-2 * np.ptp(z)


def test_hermite_reading_matches_the_band_limited_profile_between_nodes():
    prof = RoadProfile([ISO8608(road_class="C", seed=2)], 0, 2000, fade_in_m=0.0)
    n = prof.x.size
    # Zero-padding the spectrum gives the exact band-limited values half-way between nodes.
    spec = np.fft.rfft(prof.z)
    fine = np.fft.irfft(np.concatenate([spec, np.zeros(n // 2)]), 2 * n) * 2
    mid = prof.height(prof.x[:-1] + prof.dx / 2)
    err = mid - fine[1:-1:2]
    assert rms(err) < 2e-3 * rms(prof.z)


def test_scalar_reading_equals_array_reading():
    prof = RoadProfile([ISO8608(road_class="D", seed=5)], 0, 300)
    xs = np.concatenate([[-1.0, 0.0, 0.013, 151.37, prof.x[-1], 400.0], np.random.default_rng(0).uniform(0, 300, 50)])
    z, slope = prof.height_slope(xs)
    for k, x in enumerate(xs):
        zk, sk = prof.height_slope(float(x))
        assert isinstance(zk, float) and zk == pytest.approx(z[k], rel=1e-12, abs=1e-15)
        assert sk == pytest.approx(slope[k], rel=1e-12, abs=1e-15)


def test_sample_in_time_and_rear_delay():
    prof = RoadProfile([ISO8608(seed=5)], 0, 500)
    t = np.arange(0, 10, 1e-3)
    zf, vf = prof.sample(t, 20.0)
    zr, _ = prof.sample(t, 20.0, offset_m=4.0)
    lag = int(round(4.0 / 20.0 / 1e-3))
    np.testing.assert_allclose(zr[lag:], zf[:-lag], atol=1e-12)
    np.testing.assert_allclose(vf[1:-1], np.gradient(zf, 1e-3)[1:-1], atol=0.02 * np.max(np.abs(vf)))


def test_fade_in_starts_at_rest():
    prof = RoadProfile([ISO8608(road_class="D", seed=1)], 0, 500, fade_in_m=10)
    z, slope = prof.height_slope(np.array([0.0]))
    assert z[0] == 0.0 and slope[0] == 0.0


@pytest.mark.parametrize("model", ["quarter_car", "half_car", "full_car"])
def test_every_wheel_of_a_scenario_starts_on_level_road_and_the_car_at_rest(model):
    """The scenario's random road fades in from x = 0, where the front wheels start, whatever the
    grid behind the rear wheels. The fade used to begin at the grid's start, 5 m behind the rear
    wheels, so the front tyre started on half the random height (−15 mm on the default road): a
    jolt at t = 0 in every run (travel peaks of 17 mm at 1 km/h, +9 % body RMS over 5 s)."""
    from suspension import scenario as sc
    from suspension.sim import Variant, simulate

    spec, _ = sc.load("iso8608_c_72kmh", [f"model={model}"])
    wheelbase = spec.vehicle.wheelbase_m if model != "quarter_car" else 0.0
    for road in (r for r in sc.build_roads(spec) if r is not None):
        z, slope = road.height_slope(np.array([0.0, -wheelbase]))
        assert np.all(z == 0.0) and np.all(slope == 0.0)
        assert abs(road.height(12.0)) > 1e-3  # faded in by 10 m: the road is there
    # The same seed is the same front-track road on every car (it depended on the wheelbase).
    quarter = sc.build_road(sc.load("iso8608_c_72kmh")[0])
    x = np.linspace(-0.0, 30.0, 601)
    np.testing.assert_array_equal(sc.build_road(spec).height(x), quarter.height(x))
    # At 1 km/h the wheels roll 0.28 m in a second, on road still within 0.1 mm of level: the car
    # stays at rest (it was 0.46 m/s² RMS and 17 mm of travel, from the start's step).
    slow, _ = sc.load("iso8608_c_72kmh", [f"model={model}", "road.speed_kmh=1", "duration_s=1"])
    m = simulate(sc.build_config(slow), Variant("passive", "passive"), keep_traces=False).metrics
    assert m["body_accel_rms"] < 1e-3 and m["suspension_travel_max"] < 1e-4


def test_bump_height_and_enveloping_smooths_it():
    x = np.arange(0.0, 30.0, 0.001)
    sharp = RoadProfile([Bump(x_m=10, height_m=0.1, length_m=0.3)], 0, 30).height(x)
    soft = RoadProfile([Bump(x_m=10, height_m=0.1, length_m=0.3)], 0, 30, envelope_m=0.2).height(x)
    assert sharp.max() == pytest.approx(0.1, rel=1e-4)
    assert soft.max() < 0.9 * sharp.max()
    assert np.sum(soft) == pytest.approx(np.sum(sharp), rel=1e-3)  # a moving average keeps the area


def test_coherent_tracks_share_long_waves():
    x = np.arange(0, 4000, 0.05)
    left, _ = ISO8608(seed=3).generate(x)
    right, _ = RightTrack(ISO8608(seed=3), "coherent", track_width_m=2.0).generate(x)
    assert np.corrcoef(left, right)[0, 1] > 0.8  # long waves dominate the variance
    d = np.diff(left), np.diff(right)
    assert np.corrcoef(*d)[0, 1] < 0.3  # short waves are nearly independent


@pytest.mark.parametrize("make, match", [
    (lambda: ISO8608(road_class="Z"), "road.class must be one of A, B, C, D, E, F, G, H, got 'Z'"),
    (lambda: ISO8608(n_min=2.0, n_max=1.0), "n_min < n_max"),
    (lambda: RoadProfile([ISO8608()], 0, 100).sample(np.arange(3.0), -1.0), "speed must be >= 0"),
    (lambda: Bump(shape="cube"), "half_sine, trapezoid"),
])
def test_bad_road_input(make, match):
    with pytest.raises(RoadError, match=match):
        make()


def test_csv_profiles(tmp_path):
    good = tmp_path / "p.csv"
    good.write_text("x_m,z_m\n0,0\n1,0.01\n2,0\n")
    xs, zs = read_profile_csv(good)
    assert list(zs) == [0, 0.01, 0]
    bad = tmp_path / "bad.csv"
    bad.write_text("x_m,z_m\n0,0\n1,abc\n")
    with pytest.raises(RoadError, match="not two numbers"):
        read_profile_csv(bad)
    with pytest.raises(RoadError, match="cannot read"):
        read_profile_csv(tmp_path / "missing.csv")


# -- ISO 2631-1 ------------------------------------------------------------------------------------
# ISO 2631-1:1997 Table 3, Wk weighting factors.
WK_TABLE = {0.5: .418, 0.63: .459, 0.8: .477, 1: .482, 1.25: .484, 1.6: .494, 2: .531, 2.5: .631, 3.15: .804,
            4: .967, 5: 1.039, 6.3: 1.054, 8: 1.036, 10: .988, 12.5: .902, 16: .768, 20: .636, 25: .513,
            31.5: .405, 40: .314, 50: .246, 63: .186, 80: .132}


def test_wk_gain_matches_the_standards_table():
    f = np.array(list(WK_TABLE))
    np.testing.assert_allclose(weighting_gain(f, "Wk"), list(WK_TABLE.values()), rtol=0.01)
    assert weighting_gain(1.0, "Wd") == pytest.approx(1.011, rel=0.01)


@pytest.mark.parametrize("fs", [1000.0, 2000.0, 5000.0, 10000.0])
@pytest.mark.parametrize("w", ["Wk", "Wd", "We"])
def test_digital_filter_matches_analogue_within_2_percent(fs, w):
    f = np.logspace(np.log10(0.5), np.log10(80), 300)
    _, h = signal.sosfreqz(weighting_sos(fs, w), worN=f, fs=fs)
    np.testing.assert_allclose(np.abs(h), weighting_gain(f, w), rtol=0.02)


def test_the_rotational_weighting_is_the_horizontal_one_an_octave_lower():
    """ISO 2631-1 Table A.2: We (rotation) and Wd (horizontal) share their band limits (0.4 and
    100 Hz) and the form of their acceleration-velocity transition, at 1 Hz against 2 Hz (Q 0.63).
    So between the band limits We at f is Wd at 2f (to the band limits' own 0.3 %), and at its
    transition frequency the transition's gain is |1 + j| / (1/0.63) = 0.891."""
    f = np.linspace(1.6, 10.0, 50)
    np.testing.assert_allclose(weighting_gain(f, "We"), weighting_gain(2 * f, "Wd"), rtol=3e-3)
    band = (1.0 / 0.4) ** 2 / math.sqrt(1 + (1.0 / 0.4) ** 4) / math.sqrt(1 + (1.0 / 100.0) ** 4)
    assert weighting_gain(1.0, "We") == pytest.approx(math.sqrt(2) * 0.63 * band, rel=1e-6)


def test_streaming_sosfilt_is_scipys_recursion():
    sos = weighting_sos(2000.0, "Wk")
    x = np.random.default_rng(3).normal(size=5000)
    expected = signal.sosfilt(sos, x)
    y1, state = metrics.sosfilt(sos, x[:1234])
    y2, _ = metrics.sosfilt(sos, x[1234:], zi=state)
    assert np.max(np.abs(np.concatenate([y1, y2]) - expected)) <= 1e-12 * np.max(np.abs(expected))


@pytest.mark.parametrize("blocks", [[4000], [1000] * 4, [1, 7, 499, 999, 1500, 994], [250] * 16])
def test_streamed_comfort_figures_do_not_depend_on_the_blocks(blocks):
    """The channel fed in blocks of any size (some shorter than its 1 s window) gives the figures of
    the whole signal: its weighted signal is scipy's, its MTVV the peak of the 1 s running RMS
    computed at once, its sums and peaks those of numpy."""
    fs = 1000.0
    a = np.random.default_rng(11).normal(size=sum(blocks)) * np.linspace(0.2, 3.0, sum(blocks))
    channel = metrics._Channel(fs, "Wk")
    weighted, first = [], 0
    for size in blocks:
        channel.update(a[first:first + size])
        weighted.append(channel.last_weighted)
        first += size
    aw = signal.sosfilt(weighting_sos(fs, "Wk"), a)
    assert np.max(np.abs(np.concatenate(weighted) - aw)) <= 1e-12 * np.max(np.abs(aw))
    got = channel.finish("x", "wk")
    assert got["x_mtvv"] == pytest.approx(mtvv(aw, 1 / fs), rel=1e-12)
    assert got["x_rms"] == pytest.approx(rms(a), rel=1e-12)
    assert got["x_wk_rms"] == pytest.approx(rms(aw), rel=1e-12)
    assert got["x_vdv"] == pytest.approx(vdv(aw, 1 / fs), rel=1e-12)
    assert got["x_peak"] == np.max(np.abs(a))
    assert got["x_crest_factor"] == pytest.approx(np.max(np.abs(aw)) / rms(aw), rel=1e-12)


def test_rms_vdv_of_analytic_signals():
    dt = 1e-3
    t = np.arange(0, 10, dt)
    a = 2.0 * np.sin(2 * np.pi * 3.0 * t)
    assert rms(a) == pytest.approx(2.0 / math.sqrt(2), rel=1e-6)
    # ∫ (A sin)^4 dt = 3/8·A⁴·T over whole periods
    assert vdv(a, dt) == pytest.approx((3 / 8 * 2.0 ** 4 * 10) ** 0.25, rel=1e-6)
    c = np.full_like(t, 0.7)
    assert rms(c) == pytest.approx(0.7) and vdv(c, dt) == pytest.approx((0.7 ** 4 * 10) ** 0.25, rel=1e-9)
    assert mtvv(c, dt) == pytest.approx(0.7)


def test_the_basic_methods_limits_pass_a_shock_and_not_a_steady_sine():
    """ISO 2631-1 §6.3: a steady sine has crest factor √2, MTVV/a_w 1 and VDV/(a_w·T^¼)
    (3/8)^¼·√2 = 1.107, all inside the limits (9, 1.5, 1.75); one 0.1 s pulse in 10 s of a
    faint sine passes all three, and the comfort label read from its RMS would understate it."""
    from suspension.metrics import basic_method_exceeded

    dt, duration = 1e-3, 10.0
    t = np.arange(0, duration, dt)

    def figures(a):
        return {"body_accel_wk_rms": rms(a), "body_accel_crest_factor": np.max(np.abs(a)) / rms(a),
                "body_accel_mtvv": mtvv(a, dt), "body_accel_vdv": vdv(a, dt)}
    sine = figures(2.0 * np.sin(2 * np.pi * 3.0 * t))
    assert basic_method_exceeded(sine, duration) == {}
    assert sine["body_accel_vdv"] / (sine["body_accel_wk_rms"] * duration ** 0.25) == pytest.approx(
        (3 / 8) ** 0.25 * math.sqrt(2), rel=1e-6)
    shock = 0.05 * np.sin(2 * np.pi * 3.0 * t) + np.where((t >= 5.0) & (t < 5.1), 20 * np.sin(np.pi * (t - 5.0) / 0.1), 0)
    passed = basic_method_exceeded(figures(shock), duration)
    assert set(passed) == {"crest factor", "MTVV/a_w", "VDV/(a_w·T^¼)"} and passed["crest factor"] > 9


def test_weighted_rms_of_a_sine_is_gain_times_rms():
    fs = 2000.0
    t = np.arange(0, 40, 1 / fs)
    for f in (1.0, 6.3, 20.0):
        a = np.sin(2 * np.pi * f * t)
        aw = metrics.weighted(a, fs)[int(10 * fs):]
        assert rms(aw) == pytest.approx(weighting_gain(f) / math.sqrt(2), rel=0.01)


def test_comfort_labels_follow_annex_c():
    assert comfort_label(0.2) == "not uncomfortable"
    assert comfort_label(0.5) == "a little uncomfortable"
    assert comfort_label(3.0) == "extremely uncomfortable"


def test_metrics_from_per_step_totals():
    from suspension.metrics import CarTotals, MetricsAccumulator, StrutTotals

    dt = 1e-3
    t = np.arange(0, 5, dt)
    travel, load = 0.01 * np.cos(t), 1000 + 100 * np.sin(t)
    totals = StrutTotals(steps=t.size, travel_sq=float(np.sum(travel ** 2)), travel_peak=float(np.max(np.abs(travel))),
                         tyre_dynamic_sq=float(np.sum((load - 1000) ** 2)))
    acc = MetricsAccumulator(1000.0)
    acc.update({"body_accel": np.sin(2 * np.pi * 2 * t)})
    accel = np.sin(2 * np.pi * 2 * t)
    car = CarTotals(body_accel_sq=float(np.sum(accel ** 2)), body_accel_peak=1.0)
    m = acc.finish([totals], [1000.0], car, duration_s=5.0)
    assert m["body_accel_rms"] == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    assert m["body_accel_wk_rms"] < m["body_accel_rms"]  # Wk at 2 Hz is about 0.5
    assert m["suspension_travel_max"] == pytest.approx(0.01, rel=1e-6)
    assert m["tyre_load_rms_ratio"] == pytest.approx(rms(100 * np.sin(t)) / 1000)
    assert m["tyre_liftoff_fraction"] == 0.0 and m["end_stop_time_fraction"] == 0.0
    assert m["power_mean_w"] == 0.0 and "motor_torque_rms_nm" not in m
