"""The compiled and the interpreted runs of the one step source: same traces, metrics and EHA
state, bit for bit."""

import numpy as np
import pytest

from suspension import scenario as sc
from suspension.sim import simulate

SCENARIOS = [("iso8608_c_72kmh", []), ("iso8608_c_72kmh_lqr", []),
             ("half_car_speed_bump_20kmh", ["physics_dt_s=2e-4", "log_hz=1000", "road.x_m=5"]),
             ("speed_bump_20kmh", ["physics_dt_s=2e-4", "log_hz=5000", "road.x_m=5"]),  # end-stop impacts, sub-stepped
             ("iso8608_b_72kmh", ["controller.type=groundhook"]), ("iso8608_b_72kmh", ["controller.type=hybrid"]),
             ("half_car_iso8608_c_72kmh", ["eha.inertia_scale=0.7", "eha.peak_torque_nm=14"]),
             ("iso8608_c_72kmh", ["physics_dt_s=1e-3"]),
             ("half_car_speed_bump_20kmh", ["physics_dt_s=1e-3", "log_hz=1000"]),
             ("full_car_pothole_left_40kmh", ["road.events.0.x_m=8", "vehicle.cg_lateral_m=0.2"]),
             ("full_car_iso8608_c_72kmh", ["controller.type=lqr", "variants=[passive,improved]", "expect=[]"]),
             ("full_car_speed_bump_20kmh", ["physics_dt_s=2e-4", "road.x_m=5", "variants=[passive,improved]", "expect=[]"]),
             ("full_car_iso8608_c_72kmh", ["physics_dt_s=1e-3", "variants=[improved]", "expect=[]"]),
             ("half_car_iso8608_c_72kmh", ["eha.seal_coulomb_friction_n=250", "eha.seal_breakaway_ratio=1.4",
                                           "eha.rotor_coulomb_friction_nm=0.1", "eha.inverter_threshold_v=1.2",
                                           "eha.seal_friction_feedforward=0.5", "eha.current_loop_delay_periods=1",
                                           "eha.inverter_resistance_ohm=0.015", "eha.inverter_switching_time_s=3e-7",
                                           "variants=[baseline,improved]", "expect=[]"])]


@pytest.mark.parametrize("name,sets", SCENARIOS, ids=lambda x: x if isinstance(x, str) else "-".join(x))
def test_compiled_run_equals_interpreted_run_bit_for_bit(name, sets):
    spec, _ = sc.load(name, ["duration_s=1.3", *sets])  # a block of 1 s and a partial one
    cfg = sc.build_config(spec)
    for variant in spec.variants:
        v = sc.build_variant(spec, variant)
        py = simulate(cfg, v, engine="python")
        fast = simulate(cfg, v, engine="compiled")
        assert py.signals.keys() == fast.signals.keys()
        for key in py.signals:
            assert np.array_equal(py.signals[key], fast.signals[key]), (variant, key)
        assert py.metrics == fast.metrics
        assert (py.info.pop("engine"), fast.info.pop("engine")) == ("python", "compiled")
        assert py.info == fast.info  # the EHA energy accounts came back intact


def test_auto_engine_compiles_every_shipped_law_and_refuses_unknown_engines():
    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=0.2"])
    for variant in ("passive", "improved"):
        assert simulate(sc.build_config(spec), sc.build_variant(spec, variant), keep_traces=False).info[
            "engine"] == "compiled"
    with pytest.raises(ValueError, match="engine must be"):
        simulate(sc.build_config(spec), sc.build_variant(spec, "passive"), engine="numba")


def test_a_user_force_law_runs_on_the_interpreted_loop_with_a_note():
    """The compiled loop runs the shipped controllers only; any other force law runs on the
    interpreted copy of the same source, with the same numbers."""
    from dataclasses import dataclass

    from suspension.control import CornerState, Skyhook

    @dataclass(frozen=True)
    class MySkyhook:
        c: float = 2.0e4

        def force(self, s: CornerState) -> float:
            return -self.c * s.body_velocity

    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=1.5"])
    cfg = sc.build_config(spec)
    v = sc.build_variant(spec, "improved")
    shipped = simulate(type(cfg)(**{**cfg.__dict__, "controller": Skyhook(2.0e4)}), v, keep_traces=False)
    with pytest.warns(UserWarning, match="MySkyhook runs on the interpreted loop"):
        mine = simulate(type(cfg)(**{**cfg.__dict__, "controller": MySkyhook()}), v, keep_traces=False)
    assert (shipped.info["engine"], mine.info["engine"]) == ("compiled", "python")
    assert "interpreted loop" in mine.info["engine_note"]
    assert mine.metrics == shipped.metrics
    with pytest.raises(ValueError, match="shipped controllers only"):
        simulate(type(cfg)(**{**cfg.__dict__, "controller": MySkyhook()}), v, keep_traces=False, engine="compiled")


@pytest.mark.parametrize("returned, needle", [
    (float("nan"), r"Law.force returned nan at corner 0, state CornerState\(travel=.*a finite force"),
    (float("inf"), r"Law.force returned inf at corner 0"),
    ("12", r"Law.force returned '12' \(str\); a force law returns a number, N"),
    (True, r"Law.force returned True \(bool\)"),
])
def test_a_force_law_that_returns_no_finite_number_is_named(returned, needle):
    """A NaN used to reach MuJoCo and stop the run as a bad acceleration, with no word of the law;
    a string was parsed into a force."""
    import warnings

    from suspension.control import ControllerError

    class Law:
        def force(self, s):
            return returned

    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=0.05"])
    cfg = sc.build_config(spec)
    with warnings.catch_warnings(), pytest.raises(ControllerError, match=needle):
        warnings.simplefilter("ignore")  # the note that the law runs interpreted
        simulate(type(cfg)(**{**cfg.__dict__, "controller": Law()}), sc.build_variant(spec, "ideal"))


def test_a_borrowed_array_is_the_same_memory_without_a_reference_count():
    """``step.borrowed`` (the fleet loop's arrays): the compiled view reads and writes the caller's
    array, shape and strides intact, and carries no NRT meminfo, so the loop counts no references."""
    import numba

    from suspension import engine

    step = engine.compiled()
    if step is None:
        pytest.skip("numba is not installed")
    borrowed = step.borrowed

    @numba.njit
    def fill_through_view(a):
        view = borrowed(a)[::2]  # a strided view of the borrowed array
        for i in range(view.shape[0]):
            view[i, 1] = i + 0.5
        return view.shape[0], view.strides[0]

    a = np.zeros((7, 3))
    assert fill_through_view(a) == (4, 2 * a.strides[0])
    assert np.array_equal(a[::2, 1], np.arange(4) + 0.5) and not a[1::2].any()

    # The NRT structure of the view: numba's own array model, read field by field.
    from numba.core import types
    from numba.extending import intrinsic

    @intrinsic
    def meminfo_of(typingctx, array):
        def codegen(context, builder, signature, args):
            view = context.make_array(array)(context, builder, value=args[0])
            return builder.ptrtoint(view.meminfo, context.get_value_type(types.intp))
        return types.intp(array), codegen

    @numba.njit
    def meminfos(a):
        return meminfo_of(a), meminfo_of(borrowed(a))

    counted, view = meminfos(a)
    assert counted != 0 and view == 0


@pytest.mark.parametrize("model", ["quarter_car", "half_car", "full_car"])
def test_a_cars_own_data_from_mj_make_data_steps_as_a_wrapped_mjdata_does(model):
    """The second car of an own model gets a C ``mjData`` (``engine.OwnData``), its arrays found from
    the first car's wrapped data: through a step into an end stop (its constraint engaged, its warm
    start used) both give the same state to the bit."""
    import ctypes

    from suspension.engine import MOVED_ARRAYS, OwnData, c_calls
    from suspension.vehicle import OWN_MODEL_ARENA_BYTES, VehicleParams, compiled_model

    m = compiled_model(model, VehicleParams(), 2e-4, False, OWN_MODEL_ARENA_BYTES, visuals=False, motors=False)
    own = OwnData([m, m])
    assert len(own.wrapped) == 1 and own.pointers[1] != own.pointers[0]

    def arrays(car):  # each moved array of the car's data, as numpy views of its memory
        sizes = {"qpos": m.nq, "qvel": m.nv, "qacc": m.nv, "qacc_warmstart": m.nv, "qfrc_applied": m.nv}
        return {name: np.ctypeslib.as_array((ctypes.c_double * sizes[name]).from_address(int(own.addresses[car, i])))
                for i, name in enumerate(MOVED_ARRAYS)}

    wrapped, raw = arrays(0), arrays(1)
    assert np.array_equal(wrapped["qpos"], own.wrapped[0].qpos)
    for a in (wrapped, raw):  # the strut past its stop and closing on it, a force on the strut
        a["qpos"][-1] = 0.06
        a["qvel"][-1] = -0.5
        a["qfrc_applied"][-1] = 1.0e4
    mj = c_calls()
    step1, step2 = mj.step1, mj.step2
    for _ in range(3):
        for pointer in own.pointers[:2]:  # the wrapped data's, then the C data's
            step1(int(m._address), int(pointer))
            step2(int(m._address), int(pointer))
    assert own.wrapped[0].nefc > 0  # the end stop's constraint was in the step
    for name in MOVED_ARRAYS:
        assert np.array_equal(wrapped[name], raw[name]), name
    assert wrapped["qpos"][-1] != 0.06
    # The equality above would hold trivially if the C data's arrays were the wrapped data's memory:
    # one more step of the C data alone moves its arrays, and leaves the wrapped data's as they were.
    before = {name: a.copy() for name, a in wrapped.items()}
    step1(int(m._address), int(own.pointers[1]))
    step2(int(m._address), int(own.pointers[1]))
    assert not np.array_equal(raw["qpos"], before["qpos"])
    for name in MOVED_ARRAYS:
        assert np.array_equal(wrapped[name], before[name]), name
    own.close()


def test_own_data_falls_back_to_wrapped_data_where_the_struct_offsets_are_not_found(monkeypatch):
    """Where the moved arrays' pointers are not among the words read after ``energy`` (another
    MuJoCo's layout), every car gets a wrapped ``MjData``, and a fleet's cars still give their runs
    alone."""
    from suspension import engine
    from suspension.sim import simulate_fleet
    from suspension.vehicle import Fleet

    monkeypatch.setattr(engine.OwnData, "SCAN_WORDS", 0)  # nothing is read: no field is found
    spec, _ = sc.load("speed_bump_20kmh", ["road.x_m=5", "duration_s=2", "log_hz=1000"])
    cfg = sc.build_config(spec)
    variants = [sc.build_variant(spec, v) for v in ("baseline", "improved")]
    fleet = Fleet(cfg.model, [cfg.vehicle] * 2, timestep=cfg.physics_dt, strut_damping=[False, False])
    own = engine.OwnData(fleet.own_models)
    assert len(own.wrapped) == 2 and not own._raw
    together = simulate_fleet([cfg, cfg], variants)
    for v, got in zip(variants, together):
        alone = simulate(cfg, v, keep_traces=False)
        assert got.metrics == alone.metrics
        assert alone.metrics["end_stop_time_fraction"] > 0  # the own data were used
