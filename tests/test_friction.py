"""The dry frictions of the seals (``HydraulicParams.seal_*``) and of the rotor (``MotorParams.rotor_*``):
Simscape's law, Den Hartog's dissipation, the rotor's torque balance, the energy balance, the
explicit step's bound, and the paper's default of none."""

import math

import numpy as np
import pytest

from suspension import scenario as sc
from suspension.cli import main
from suspension.eha import EHA, preset
from suspension.eha.bench import BENCH_LOAD_MASS_KG
from suspension.eha.params import ParameterError

DT = 2e-4


def _strut(**friction) -> EHA:
    return EHA(preset("improved", **friction), DT, mode="force")


def _friction_at(velocity: float, **friction) -> float:
    """The seal friction at ``velocity`` (m/s), N: the rod force of a strut without it minus one with
    it, after the same step (in a strut the friction does not enter the oil's states)."""
    plain, rubbing = _strut(), _strut(**friction)
    return plain.step(500.0, piston_velocity=velocity) - rubbing.step(500.0, piston_velocity=velocity)


def test_the_friction_is_simscapes_breakaway_and_coulomb_law():
    """Simscape's Translational Friction: the breakaway force at the breakaway velocity (the
    Stribeck peak, where the tanh is 1 − 4e−9), the Coulomb force well past it, none at rest, odd."""
    law = dict(seal_coulomb_friction_n=200.0, seal_breakaway_ratio=1.5, seal_breakaway_velocity_m_s=0.05)
    assert _friction_at(0.05, **law) == pytest.approx(300.0, rel=1e-8)
    assert _friction_at(-0.05, **law) == pytest.approx(-300.0, rel=1e-8)
    assert _friction_at(0.5, **law) == pytest.approx(200.0, rel=1e-9)
    assert _friction_at(0.0, **law) == 0.0
    assert _friction_at(0.002, **law) == pytest.approx(-_friction_at(-0.002, **law), rel=1e-12)
    # the Stribeck peak: more than the Coulomb force from below the breakaway velocity on
    assert 200.0 < _friction_at(0.03, **law) < 300.0 and 200.0 < _friction_at(0.08, **law) < 300.0


def test_a_coulomb_seal_dissipates_four_times_force_times_amplitude_per_cycle():
    """Den Hartog: a Coulomb friction F on a harmonic stroke of amplitude X dissipates 4·F·X per
    cycle. The tanh through rest takes π²v_c²/(24X²ω²) of it (1.16e-5 here: at each reversal,
    ∫(|v| − v·tanh(v/v_c)) dt = v_c²/(Xω²)·π²/12), and the account gets that too, to 1e-7."""
    force, amplitude, omega, cycles = 150.0, 0.02, 2 * math.pi * 1.5, 3
    plain, rubbing = _strut(), _strut(seal_coulomb_friction_n=force, seal_breakaway_velocity_m_s=0.01)
    steps = int(round(cycles * 2 * math.pi / omega / DT))
    for eha in (plain, rubbing):
        for k in range(steps):
            t = k * DT
            eha.step(0.0, piston_velocity=amplitude * omega * math.cos(omega * t),
                     piston_position=amplitude * math.sin(omega * t))
    v_c = 0.01 / 10
    smoothing = math.pi ** 2 * v_c ** 2 / (24 * amplitude ** 2 * omega ** 2)
    coulomb_loss = 4 * force * amplitude * cycles
    assert rubbing.energy.seal_friction_loss == pytest.approx(coulomb_loss * (1 - smoothing), rel=1e-7)
    # its work leaves the rod exactly as it is booked: the balance's residual is the frictionless one
    assert rubbing.energy.residual == pytest.approx(plain.energy.residual, rel=1e-9)


def test_the_bench_load_rubs_and_the_energy_balance_closes():
    """On the bench the friction acts on the load mass (a state): it costs the positioning work it
    dissipates, and every joule is still accounted for."""
    def run(**friction):
        eha = EHA(preset("improved", **friction), DT, mode="position", load_mass_kg=BENCH_LOAD_MASS_KG)
        for k in range(5000):
            eha.step(0.01 * math.sin(2 * math.pi * 2.0 * k * DT), load_force=1000.0)
        return eha

    plain, rubbing = run(), run(seal_coulomb_friction_n=300.0, seal_breakaway_ratio=1.3)
    assert plain.energy.seal_friction_loss == 0.0
    assert rubbing.energy.seal_friction_loss > 10.0
    assert rubbing.energy.residual_fraction < 1e-3
    assert rubbing.energy.electrical_in > plain.energy.electrical_in


def test_a_friction_too_steep_for_the_step_is_refused_naming_the_field(tmp_path, capsys):
    """The friction is computed at a step's start: near rest it acts as an explicit damping of its
    slope, which must stay within 0.5·m/dt (no chatter through rest), on the bench and in the car."""
    hyd = preset("improved", seal_coulomb_friction_n=200.0, seal_breakaway_velocity_m_s=0.001).hydraulic
    assert hyd.seal_friction.slope_at_rest == pytest.approx(200.0 / 1e-4)
    with pytest.raises(ValueError, match="seal_breakaway_velocity_m_s >= 0.8 m/s"):
        EHA(preset("improved", seal_coulomb_friction_n=200.0, seal_breakaway_velocity_m_s=0.001), DT,
            mode="position", load_mass_kg=1.0)
    with pytest.raises(sc.ScenarioError, match=r"eha\.seal_breakaway_velocity_m_s = 0\.001 m/s .* allowed: "
                                               r"seal_breakaway_velocity_m_s >= 0\.00307 m/s"):
        sc.load("iso8608_c_72kmh", ["eha.seal_coulomb_friction_n=200", "eha.seal_breakaway_velocity_m_s=0.001"])
    sc.load("iso8608_c_72kmh", ["eha.seal_coulomb_friction_n=200", "eha.seal_breakaway_velocity_m_s=0.0031"])
    out = tmp_path / "run.json"
    assert main(["run", "iso8608_c_72kmh", "--set", "eha.seal_coulomb_friction_n=200", "--set",
                 "eha.seal_breakaway_velocity_m_s=0.001", "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("key, value, needle", [
    ("seal_coulomb_friction_n", -1.0, ">= 0"), ("seal_breakaway_ratio", 0.9, ">= 1"),
    ("seal_breakaway_velocity_m_s", 0.0, "> 0"), ("seal_coulomb_friction_n", math.inf, "finite"),
    ("rotor_coulomb_friction_nm", -0.1, ">= 0"), ("rotor_breakaway_ratio", 0.5, ">= 1"),
    ("rotor_breakaway_velocity_rad_s", -1.0, "> 0")])
def test_bad_friction_parameters_are_refused(key, value, needle):
    with pytest.raises(ParameterError, match=needle):
        preset("improved", **{key: value})


def test_the_paper_s_cylinder_has_no_seal_friction():
    """The paper's cylinder is viscous only (K_vp): the default friction is none, so the shipped
    figures are the paper's model."""
    hyd = preset("baseline").hydraulic
    assert hyd.seal_coulomb_friction_n == 0.0 and hyd.seal_friction.slope_at_rest == 0.0
    assert preset("baseline").motor.rotor_friction.slope_at_rest == 0.0
    eha = _strut()
    for k in range(100):
        eha.step(800.0, piston_velocity=0.1 * np.sin(k / 10.0))
    assert eha.energy.seal_friction_loss == 0.0 and eha.energy.rotor_friction_loss == 0.0


def test_the_rotor_friction_takes_its_torque_from_the_motor_at_rest():
    """A strut held still under a constant force demand: the pump turns only to feed the leakage, and
    in steady state the motor's torque K_t·i balances K_vm·ω + D·p + T_f(ω), T_f the rotor's friction
    at that speed (Simscape's law, evaluated here apart from the step): the current rises by T_f/K_t."""
    law = dict(rotor_coulomb_friction_nm=0.1, rotor_breakaway_ratio=1.5)
    plain, rubbing = _strut(), _strut(**law)
    for eha in (plain, rubbing):
        for _ in range(int(round(3.0 / DT))):
            eha.step(5000.0, piston_velocity=0.0)
    mot, hyd = rubbing.params.motor, rubbing.params.hydraulic
    w, p, i = rubbing.speed, rubbing.pressure, rubbing.current
    assert w > 0.5  # the leakage's flow at this pressure, within the Stribeck peak
    v_st, v_c = math.sqrt(2.0) * 1.0, 1.0 / 10
    t_f = math.sqrt(2 * math.e) * 0.05 * math.exp(-(w / v_st) ** 2) * w / v_st + 0.1 * math.tanh(w / v_c)
    torque = mot.torque_constant_nm_per_a * i
    assert torque == pytest.approx(mot.viscous_nm_s_per_rad * w + hyd.displacement_m3_per_rad * p + t_f, rel=1e-6)
    assert (i - plain.current) * mot.torque_constant_nm_per_a == pytest.approx(t_f, rel=1e-3)
    assert rubbing.energy.rotor_friction_loss > 0.0 and rubbing.energy.residual_fraction < 1e-3


def test_a_rotor_friction_too_steep_for_the_eha_step_is_refused_naming_the_field():
    """On the 0.2 ms EHA step at the default 1 rad/s breakaway speed, the improved EHA's light rotor
    (5.52e-4 kg·m²) takes at most 0.138 N·m, the baseline's (1.2e-3) 0.3 N·m."""
    sc.load("iso8608_c_72kmh", ["eha.rotor_coulomb_friction_nm=0.13"])
    with pytest.raises(sc.ScenarioError, match=r"eha\.rotor_breakaway_velocity_rad_s = 1 rad/s makes the friction "
                                               r"\(rotor_coulomb_friction_nm = 0\.2\) too steep .* on the "
                                               r"0\.000552 kg·m² rotor: .* allowed: "
                                               r"rotor_breakaway_velocity_rad_s >= 1\.45 rad/s"):
        sc.load("iso8608_c_72kmh", ["eha.rotor_coulomb_friction_nm=0.2"])
    sc.load("iso8608_c_72kmh", ["eha.rotor_coulomb_friction_nm=0.2", "variants=[passive,baseline]", "expect=[]"])
    with pytest.raises(ValueError, match="rotor_breakaway_velocity_rad_s >= 3.62 rad/s"):
        EHA(preset("improved", rotor_coulomb_friction_nm=0.5), DT)


def test_the_bench_command_sets_eha_parameters_and_refuses_bad_ones(tmp_path, capsys):
    """``eha bench --set``: the paper's rig with the seals' friction, which damps its step (less
    overshoot and a smaller dip under the 5 kN load); a bad key, value or friction is exit 2 before
    any run, on one line, writing nothing."""
    import json

    plain, rubbing = tmp_path / "plain.json", tmp_path / "rubbing.json"
    assert main(["eha", "bench", "--test", "step", "--variants", "baseline", "--json", str(plain)]) == 0
    assert main(["eha", "bench", "--test", "step", "--variants", "baseline", "--set", "seal_coulomb_friction_n=300",
                 "--json", str(rubbing)]) == 0
    a, b = (json.loads(p.read_text())["variants"]["baseline"] for p in (plain, rubbing))
    assert b["overshoot_pct"] < a["overshoot_pct"] and b["disturbance_peak_mm"] < a["disturbance_peak_mm"]
    assert b["energy"]["seal_friction_loss_j"] > 0.0 == a["energy"]["seal_friction_loss_j"]
    capsys.readouterr()
    out = tmp_path / "bad.json"
    for bad in (["--set", "seal_friction=3"], ["--set", "seal_coulomb_friction_n=inf"],
                ["--set", "rotor_coulomb_friction_nm=1"], ["--set", "pwm_hz=1", "--set", "pwm_hz=2"]):
        assert main(["eha", "bench", "--test", "step", *bad, "--json", str(out)]) == 2, bad
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "Traceback" not in err and not out.exists(), bad


def test_the_law_is_odd_bounded_by_breakaway_and_the_same_compiled_and_interpreted():
    """Over any velocity (Hypothesis): F(−v) = −F(v); |F| never passes the breakaway force (its peak,
    at v_brk); from 3·v_brk on it lies between the Coulomb force and that plus the Stribeck term's
    value there, √e·3·e^(−4.5) = 5.5 % of F_brk − F_C (it falls beyond its peak); and the compiled
    law is the interpreted one to the bit (the same libm exp and tanh)."""
    pytest.importorskip("hypothesis")
    from hypothesis import example, given, settings
    from hypothesis import strategies as st

    from suspension import engine
    from suspension.eha.params import FrictionLaw

    fast, slow = engine.compiled(), engine.interpreted()
    if fast is None:
        pytest.skip("numba or libmujoco is not loadable here")

    @settings(max_examples=300, deadline=None)
    @example(coulomb=100.0, ratio=3.0, v_brk=0.1, v=0.3)  # where the Stribeck term's tail is largest
    @given(coulomb=st.floats(0.1, 5e3), ratio=st.floats(1.0, 3.0), v_brk=st.floats(1e-4, 1.0),
           v=st.floats(-10.0, 10.0))
    def check(coulomb, ratio, v_brk, v):
        law = FrictionLaw(coulomb, ratio, v_brk)
        args = (law.coulomb, law.stribeck_gain, 1.0 / law.stribeck_velocity, 1.0 / law.coulomb_velocity)
        f = fast.dry_friction(*args, v)
        assert f == slow.dry_friction(*args, v)
        assert fast.dry_friction(*args, -v) == -f
        assert abs(f) <= ratio * coulomb * (1 + 1e-9)
        if abs(v) >= 3 * v_brk:
            tail = math.sqrt(math.e) * 3 * math.exp(-4.5) * (ratio - 1.0) * coulomb
            assert coulomb * (1 - 1e-9) <= abs(f) <= coulomb + tail * (1 + 1e-9)
        assert (f > 0) == (v > 0) or f == 0.0

    check()
