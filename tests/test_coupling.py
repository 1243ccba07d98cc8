"""The MuJoCo coupling against an independent SciPy ODE; LQR against its Riccati cost; divergence."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_are

from suspension.control import LQR, Skyhook, design_lqr, quarter_car_matrices
from suspension.eha import preset
from suspension.metrics import rms
from suspension.reference import continuous_quarter_car, monolithic_quarter_car
from suspension.road import ISO8608, RoadProfile
from suspension.sim import DivergenceError, SimConfig, Variant, simulate
from suspension.vehicle import VehicleParams


def _cfg(duration=4.0, **vehicle):
    road = RoadProfile([ISO8608(road_class="C", seed=1)], -10, 20 * duration + 10)
    return SimConfig(model="quarter_car", vehicle=VehicleParams(**vehicle), controller=Skyhook(), road=road,
                     speed_m_s=20.0, duration_s=duration)


@pytest.mark.parametrize("variant", [Variant("passive", "passive"), Variant("ideal", "ideal"),
                                     Variant("baseline", "eha", preset("baseline")),
                                     Variant("improved", "eha", preset("improved"))], ids=lambda v: v.name)
def test_mujoco_eha_coupling_matches_monolithic_ode(variant):
    cfg = _cfg()
    ours = simulate(cfg, variant)
    ref = monolithic_quarter_car(cfg, variant, rtol=1e-8, atol=1e-10)
    assert rms(ours["body_accel"]) == pytest.approx(rms(ref["body_accel"]), rel=0.01)
    assert rms(ours["suspension_travel"]) == pytest.approx(rms(ref["suspension_travel"]), rel=0.01)
    if variant.kind == "eha":  # the winding's heat, its resistance rising with it (a state of the reference's ODE)
        rise, ref_rise = (np.max(trace) - variant.eha.thermal.ambient_c
                          for trace in (ours["eha_temperature"], ref["winding_temperature"]))
        assert rise > 5.0 and rise == pytest.approx(ref_rise, rel=2e-3)


@pytest.mark.parametrize("name, friction", [
    ("improved", {"seal_coulomb_friction_n": 300.0, "seal_breakaway_ratio": 1.5}),
    ("baseline", {"seal_coulomb_friction_n": 200.0, "seal_breakaway_ratio": 1.5, "rotor_coulomb_friction_nm": 0.2,
                  "rotor_breakaway_ratio": 1.5})], ids=["seal", "seal-and-rotor"])
def test_dry_friction_in_the_car_matches_the_monolithic_ode(name, friction):
    """Our step holds the seals' and the rotor's friction over a step (computed at its start); the
    reference integrates them inside its ODE. Over 4 s the two agree within 0.1 % (measured: body
    −0.035 % and −0.014 %, travel +0.017 % and +0.026 %; the winding's rise +0.11 % and +0.04 %),
    while the friction moves the body's RMS +5.5 % and +3.0 %."""
    cfg = _cfg()
    rubbing = Variant(name, "eha", preset(name, **friction))
    ours = simulate(cfg, rubbing)
    ref = monolithic_quarter_car(cfg, rubbing, rtol=1e-8, atol=1e-10)
    smooth = simulate(cfg, Variant(name, "eha", preset(name)))
    assert rms(ours["body_accel"]) == pytest.approx(rms(ref["body_accel"]), rel=1e-3)
    assert rms(ours["suspension_travel"]) == pytest.approx(rms(ref["suspension_travel"]), rel=1e-3)
    rise, ref_rise = (np.max(trace) - rubbing.eha.thermal.ambient_c
                      for trace in (ours["eha_temperature"], ref["winding_temperature"]))
    assert rise == pytest.approx(ref_rise, rel=2e-3)
    assert rms(ours["body_accel"]) > 1.02 * rms(smooth["body_accel"])
    assert ours.info["eha_energy_seal_friction_loss_j"] > 100.0
    assert (ours.info["eha_energy_rotor_friction_loss_j"] > 100.0) == ("rotor_coulomb_friction_nm" in friction)


def test_friction_feedforward_buys_back_comfort_at_a_price_in_power():
    """A drive that feeds the seals' friction law forward (``seal_friction_feedforward``) gives back
    what the friction took from the body: over 4 s with 300 N, +5.5 % body RMS without, +2.9 % at
    half, +1.1 % at full. But it pays: a force that flips at each reversal, through a 30 Hz pressure
    loop, chatters there (1717 → 2931 → 4656 W). The monolithic ODE, which runs the same drive on its
    own plant, agrees within 0.1 % (measured −0.06 %)."""
    cfg = _cfg()
    law = {"seal_coulomb_friction_n": 300.0, "seal_breakaway_ratio": 1.5}
    runs = [simulate(cfg, Variant("improved", "eha", preset("improved", seal_friction_feedforward=ff, **law)))
            for ff in (0.0, 0.5, 1.0)]
    body = [rms(r["body_accel"]) for r in runs]
    power = [r.metrics["power_mean_w"] for r in runs]
    smooth = rms(simulate(cfg, Variant("improved", "eha", preset("improved")))["body_accel"])
    assert body[0] > body[1] > body[2] > smooth and body[2] < 1.02 * smooth < body[0]
    assert power[0] < power[1] < power[2]
    full = Variant("improved", "eha", preset("improved", seal_friction_feedforward=1.0, **law))
    assert body[2] == pytest.approx(rms(monolithic_quarter_car(cfg, full, rtol=1e-8, atol=1e-10)["body_accel"]),
                                    rel=1e-3)


def test_continuous_peer_converges_and_agrees_with_the_discrete_drive():
    """The benchmark's solve_ivp peer (continuous drive, limits rounded over 2 %) is the same system:
    for the improved EHA, which seldom saturates, within 1.5 % of ours already at rtol 1e-2, and
    LSODA at 1e-2 within 0.2 % of Radau at 1e-6. Over these 10 s the peer reads 1.2 % above ours
    (0.16 % over 30 s of the same road: these seconds hold its largest departure; it was 0.6 % while
    the road started with a step, whose bounce both drives shared). (The baseline, 65 % of the time
    at its current limit, differs by ~2.5 %: there the rounded limits and back-calculation
    anti-windup are another drive.)"""
    cfg = _cfg(duration=10.0)
    variant = Variant("improved", "eha", preset("improved"))
    ours = rms(simulate(cfg, variant)["body_accel"])
    loose = rms(continuous_quarter_car(cfg, variant, method="LSODA", rtol=1e-2)[0]["body_accel"])
    tight = rms(continuous_quarter_car(cfg, variant, method="Radau", rtol=1e-6)[0]["body_accel"])
    assert loose == pytest.approx(ours, rel=0.015)
    assert loose == pytest.approx(tight, rel=2e-3)


def test_lqr_cost_equals_riccati_closed_form():
    """Closed-loop cost from an initial state equals x0ᵀ P x0 (the quadratic form of the ARE)."""
    p = VehicleParams()
    args = (p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_n_per_m, p.damping_n_s_per_m,
            p.tyre_stiffness_n_per_m)
    ctrl = design_lqr(LQR(), *args)
    a, b, _ = quarter_car_matrices(*args)
    k = np.array(ctrl.gain)
    assert np.all(np.linalg.eigvals(a - b @ k[None, :]).real < 0)
    acc_row, acc_u = a[1], b[1, 0]
    x0 = np.array([0.02, 0.1, -0.005, 0.0])

    def closed_loop_cost(gain):
        acl = a - b @ gain[None, :]

        def rate(x):
            u = -gain @ x
            acc = acc_row @ x + acc_u * u
            return (ctrl.accel_weight * acc ** 2 + ctrl.travel_weight * x[0] ** 2
                    + ctrl.tyre_weight * (p.tyre_stiffness_n_per_m * x[2]) ** 2 + ctrl.force_weight * u ** 2)

        sol = solve_ivp(lambda t, y: np.append(acl @ y[:4], rate(y[:4])), (0, 20), np.append(x0, 0.0),
                        rtol=1e-10, atol=1e-13, method="LSODA")
        return sol.y[4, -1]

    q = ctrl.accel_weight * np.outer(acc_row, acc_row)
    q[0, 0] += ctrl.travel_weight
    q[2, 2] += ctrl.tyre_weight * p.tyre_stiffness_n_per_m ** 2
    n = ctrl.accel_weight * acc_u * acc_row[:, None]
    r = np.array([[ctrl.force_weight + ctrl.accel_weight * acc_u ** 2]])
    pm = solve_continuous_are(a, b, q, r, s=n)
    optimal = closed_loop_cost(k)
    assert optimal == pytest.approx(x0 @ pm @ x0, rel=1e-5)
    for scale in (0.8, 1.2):  # the Riccati gain is the minimiser
        assert closed_loop_cost(k * scale) > optimal


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_divergence_stops_with_time_and_state(engine):
    # A tyre stiffer than the explicit tyre coupling can carry at this step.
    # No fade-in: the random road's height under the tyre at t = 0 sets the instability off at once.
    cfg = SimConfig(model="quarter_car", vehicle=VehicleParams(tyre_stiffness_n_per_m=1e10),
                    controller=Skyhook(), road=RoadProfile([ISO8608(seed=1)], -10, 200, fade_in_m=0.0), speed_m_s=20.0,
                    duration_s=2.0, physics_dt=1e-3)
    with pytest.raises(DivergenceError, match=r"diverged at t = .* s \(body_z=") as caught:
        simulate(cfg, Variant("passive", "passive"), engine=engine)
    assert caught.value.args[0].startswith("passive: simulation diverged at t = 0.0")


def test_a_short_stroke_on_its_stops_is_an_impact_not_a_divergence():
    """The stops' give is absolute (about a millimetre on these roads, 3.3 mm over the speed bump on
    the 50 mm stroke): with a 1 mm half-stroke the strut rides twice its stroke out, and that used to
    pass the 1.5 × half-stroke bound and stop the run as diverged. (The bound keeps catching a tyre
    too stiff for its step: ``test_divergence_stops_with_time_and_state``.)"""
    from suspension import scenario as sc

    spec, _ = sc.load("speed_bump_20kmh", ["vehicle.stroke_mm=1", "duration_s=3", "expect=[]"])
    m = simulate(sc.build_config(spec), sc.build_variant(spec, "passive")).metrics
    assert 1.5e-3 < m["suspension_travel_max"] < 3e-3 and m["end_stop_time_fraction"] > 0.05


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_a_mujoco_warning_is_a_divergence_and_leaves_no_log_file(engine, tmp_path, monkeypatch):
    """MuJoCo resets an unstable state by itself (and warns): that must stop the run, not pass as data."""
    monkeypatch.chdir(tmp_path)

    # A force law that returns NaN: MuJoCo meets a bad control and resets the state on its own.
    cfg = SimConfig(model="quarter_car", vehicle=VehicleParams(), controller=Skyhook(sky_damping_n_s_per_m=math.nan),
                    road=RoadProfile([ISO8608(seed=1)], -10, 100), speed_m_s=20.0, duration_s=1.0)
    with pytest.raises(DivergenceError, match=r"diverged at t = 0\.0010 s \(MuJoCo: mjWARN_BAD"):
        simulate(cfg, Variant("ideal", "ideal"), engine=engine)
    assert list(tmp_path.iterdir()) == []


def test_the_explicit_tyre_must_fit_the_physics_step():
    from suspension import scenario as sc

    with pytest.raises(sc.ScenarioError, match=r"tyre_stiffness_n_per_m = 1e\+10 .* allowed: k <= 7\.5e\+07"):
        sc.load("iso8608_c_72kmh", ["vehicle.tyre_stiffness_n_per_m=1e10", "physics_dt_s=1e-3"])
    sc.load("iso8608_c_72kmh", ["vehicle.tyre_stiffness_n_per_m=1e8"])  # fine at 0.2 ms


@pytest.mark.parametrize("engine", ["python", "compiled"])
@pytest.mark.parametrize("bad_first", [False, True])
def test_a_fleet_names_the_car_that_diverged_not_the_first(engine, bad_first):
    """MuJoCo's warnings belong to the whole fleet's data, but a bad acceleration names its degree of
    freedom: the error must name the car that made it, wherever it sits in the fleet, as that car's
    run alone does."""
    import dataclasses

    from suspension.sim import simulate_fleet

    # No fade-in: the road's step under the tyre at t = 0 moves the body at once.
    good = SimConfig(model="quarter_car", vehicle=VehicleParams(), controller=Skyhook(),
                     road=RoadProfile([ISO8608(seed=1)], -10, 100, fade_in_m=0.0), speed_m_s=20.0, duration_s=1.0)
    # a strut force past 1e14 N at once: the car's accelerations pass MuJoCo's bound of 1e10
    bad = dataclasses.replace(good, controller=Skyhook(sky_damping_n_s_per_m=1e20))
    names = ["bad", "good", "good too"] if bad_first else ["good", "good too", "bad"]
    cfgs = [bad if n == "bad" else good for n in names]
    with pytest.raises(DivergenceError, match=r"^bad: simulation diverged at t = .*mjWARN_BADQACC"):
        simulate_fleet(cfgs, [Variant(n, "ideal") for n in names], engine=engine)
    with pytest.raises(DivergenceError, match=r"^bad: simulation diverged at t = .*mjWARN_BADQACC"):
        simulate(bad, Variant("bad", "ideal"), engine=engine)


@pytest.mark.parametrize("bad", ["velocity", "acceleration"])
def test_mujocos_reset_ends_a_run_alike_with_the_position_stage_run_once(bad, monkeypatch):
    """The quarter car's steps skip its position stage (``vehicle.position_stage_constant``). MuJoCo
    resets a bad state: after a bad acceleration it runs the whole forward pass again, but after a
    bad position or velocity it leaves the position stage cleared (a zero mass matrix), so from then
    on the steps run it. Either way the run ends as with mj_step1 at every step: at the same time,
    with the same warnings and the same state (the body falls from its reset for the rest of the
    log interval: a zero mass matrix would have held it still)."""
    from suspension import engine

    sky = 1e20 if bad == "acceleration" else 2e4  # a strut force past MuJoCo's bound at once
    cfg = SimConfig(model="quarter_car", vehicle=VehicleParams(), controller=Skyhook(sky_damping_n_s_per_m=sky),
                    road=RoadProfile([ISO8608(seed=1)], -10, 100, fade_in_m=0.0), speed_m_s=20.0, duration_s=1.0)
    run = engine.FleetRun.run

    def run_from_a_bad_velocity(self, road_z, road_v, step0, n_block):
        if bad == "velocity" and step0 == 0:
            self.fleet.data.qvel[0] = math.nan
        return run(self, road_z, road_v, step0, n_block)

    monkeypatch.setattr(engine.FleetRun, "run", run_from_a_bad_velocity)
    messages = []
    for fixed in (True, False):
        monkeypatch.setattr(engine, "position_stage_constant", lambda model, fixed=fixed: fixed)
        with pytest.raises(DivergenceError, match=f"MuJoCo: mjWARN_BADQ{bad[0].upper()}") as caught:
            simulate(cfg, Variant("ideal", "ideal"))
        messages.append(str(caught.value))
    assert messages[0] == messages[1]
    assert "body_z=0 m" not in messages[0]


def test_the_step_knows_mujocos_warning_numbers():
    import mujoco

    from suspension import step

    assert (step.WARN_BADQPOS, step.WARN_BADQVEL, step.WARN_BADQACC) == (
        mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)
