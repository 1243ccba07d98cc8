"""Runs fleets of cars through the one source of per-step arithmetic (``step``): compiled by
numba, or interpreted (the same module executed a second time with ``INTERPRETED = True``).

``FleetRun`` packs N cars of one model, physics step and log rate into the named records of
``records`` and one ``vehicle.Fleet``, advances them a chunk at a time, and hands back each car's
log rows, totals and EHA records. ``sim.simulate`` is a fleet of one; ``batch.simulate_batch``
and the sweeps run many.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import importlib.util
import os
import weakref
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from . import records
from .control import ControllerError, CornerState
from .signals import BODY_SIGNALS, CORNER_SIGNALS, VEHICLE_CORNER_SIGNALS, comfort_rows
from .vehicle import WHEEL_DROP_M, Fleet, position_stage_constant


@functools.lru_cache(maxsize=1)
def _library():
    """The C library the ``mujoco`` module loaded, or None when the bindings hide their structs'
    addresses or the library cannot be found."""
    if not (hasattr(mujoco.MjModel, "_address") and hasattr(mujoco.MjData, "_address")):
        return None
    here = os.path.dirname(mujoco.__file__)
    libs = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib"))
                  + glob.glob(os.path.join(here, "mujoco.dll")))
    if not libs:
        return None
    lib = ctypes.CDLL(libs[0])
    lib.mj_makeData.restype, lib.mj_makeData.argtypes = ctypes.c_void_p, [ctypes.c_void_p]
    lib.mj_deleteData.restype, lib.mj_deleteData.argtypes = None, [ctypes.c_void_p]
    return lib


class CCalls(NamedTuple):
    """MuJoCo's C functions that the step calls on raw model and data addresses, and ``memmove``."""

    step1: object  # mj_step1
    step2: object  # mj_step2
    memmove: object
    check_pos: object  # mj_checkPos, mj_checkVel, mj_fwdVelocity: mj_step1 without its position stage
    check_vel: object
    fwd_velocity: object


@functools.lru_cache(maxsize=1)
def c_calls() -> CCalls | None:
    """The ``CCalls`` of the C library the ``mujoco`` module loaded, as ctypes functions on raw
    addresses; None when the bindings hide their structs' addresses."""
    lib = _library()
    if lib is None:
        return None
    stage = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
    move = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t)
    mj = {name: stage(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value)
          for name in ("mj_step1", "mj_step2", "mj_checkPos", "mj_checkVel", "mj_fwdVelocity")}
    return CCalls(mj["mj_step1"], mj["mj_step2"], move(ctypes.cast(ctypes.memmove, ctypes.c_void_p).value),
                  mj["mj_checkPos"], mj["mj_checkVel"], mj["mj_fwdVelocity"])


# The MjData arrays ``step.move_state`` moves, in the order of its A_* rows; the last row is the
# inline array of MuJoCo's warnings, (lastinfo, number) pairs.
MOVED_ARRAYS = ("qpos", "qvel", "qacc", "qacc_warmstart", "qfrc_applied")


def data_addresses(d: mujoco.MjData) -> np.ndarray:
    """The addresses of ``d``'s ``MOVED_ARRAYS`` and of its warnings, in the order of the A_* rows."""
    return np.array([getattr(d, name).ctypes.data for name in MOVED_ARRAYS] + [d.warning.lastinfo.ctypes.data],
                    np.int64)


STRUCT_BYTES_BOUND = 1 << 20  # an mjData struct (its inline statistics included) is far smaller


class OwnData:
    """Each car's data of its own model (``Fleet.own_models``): ``pointers`` (C ``mjData*``) and
    ``addresses`` (``data_addresses`` of each).

    The first car of each own model gets a wrapped ``mujoco.MjData``. The cars after it get a C
    ``mjData`` from ``mj_makeData``: the wrapper builds a numpy view of each of its arrays, 0.5 ms a
    car, where the C call takes 0.04 ms. Their arrays are found from the wrapped data of the same
    model. An ``mjData``'s array pointers sit at the same place in every ``mjData``, and ``mj_makeData``
    lays out the arrays the same way for every data of one model. The pointer fields follow the
    inline ``energy`` array. Where a field is not found there, every car gets a wrapped data."""

    SCAN_WORDS = 64  # pointer fields read after ``energy``: MuJoCo 3 and 4 have the moved ones in the first 16

    def __init__(self, models: list[mujoco.MjModel]) -> None:
        lib = _library()
        fields_of: dict[int, list[int] | None] = {}  # per own model (id): its pointer fields, or None
        self.wrapped: list[mujoco.MjData] = []  # held: their C data are freed with them
        self._raw: list[int] = []  # freed by ``close``, or when this object goes
        pointers, addresses = [], []
        for m in models:
            fields = fields_of.get(id(m))
            if fields is None or lib is None:
                d = mujoco.MjData(m)
                if id(m) not in fields_of:
                    fields_of[id(m)] = self._pointer_fields(d)
                self.wrapped.append(d)
                pointers.append(d._address)
                addresses.append(data_addresses(d))
                continue
            raw = lib.mj_makeData(m._address)
            if not raw:
                raise MemoryError("mj_makeData could not allocate a car's own data")
            self._raw.append(raw)
            pointers.append(raw)
            addresses.append([ctypes.c_uint64.from_address(raw + off).value for off in fields[:-1]] + [raw + fields[-1]])
        self.pointers = np.array(pointers, np.int64)
        self.addresses = np.array(addresses, np.int64)
        self._finalizer = weakref.finalize(self, _delete_data, lib, self._raw)

    @staticmethod
    def _pointer_fields(d: mujoco.MjData) -> list[int] | None:
        """Byte offsets in ``d``'s C struct of each ``MOVED_ARRAYS`` pointer, then of the warnings
        (inline); None if one is not among the ``SCAN_WORDS`` words after ``energy``."""
        start = d.energy.ctypes.data + d.energy.nbytes
        if not 0 < start - d._address < STRUCT_BYTES_BOUND:  # not a view into the struct: do not guess
            return None
        words = np.frombuffer((ctypes.c_uint64 * OwnData.SCAN_WORDS).from_address(start), np.uint64)
        offsets = []
        for name in MOVED_ARRAYS:
            hits = np.flatnonzero(words == getattr(d, name).ctypes.data)
            if hits.size == 0:
                return None
            offsets.append(start - d._address + 8 * int(hits[0]))
        return offsets + [d.warning.lastinfo.ctypes.data - d._address]

    def close(self) -> None:
        """Free the C data now (they are freed anyway when this object goes)."""
        self._finalizer()


def _delete_data(lib, pointers: list[int]) -> None:
    for p in pointers:
        lib.mj_deleteData(p)
    pointers.clear()


@functools.lru_cache(maxsize=1)
def jit_step():
    """``step`` compiled by numba's JIT (numba imported now)."""
    from . import step

    return step


@functools.lru_cache(maxsize=1)
def compiled():
    """``step`` compiled by numba, its entry points linked as machine code without importing numba
    (``machine_code.MachineCode``), or through numba's JIT alone where ``SUSPENSION_MACHINE_CODE=0``;
    None without numba or a loadable libmujoco."""
    if importlib.util.find_spec("numba") is None or c_calls() is None:
        return None
    if os.environ.get("SUSPENSION_MACHINE_CODE", "1") == "0":
        return jit_step()
    from .machine_code import MachineCode

    return MachineCode(jit_step)


def fastest():
    """``step`` compiled when numba is there, else interpreted: the same numbers either way, for
    callers that do not let the user choose (the bench rig, the ISO filters)."""
    return compiled() or interpreted()


def _interpreted_copy():
    spec = importlib.util.find_spec("suspension.step")
    module = importlib.util.module_from_spec(spec)
    module.INTERPRETED = True  # read by the module as it runs: ``jit`` becomes the identity
    spec.loader.exec_module(module)
    return module


@functools.lru_cache(maxsize=1)
def interpreted():
    """``step`` interpreted: the same source, no numba (it holds no state, so one copy is shared)."""
    return _interpreted_copy()


def interpreted_with_laws(laws: list[object]):
    """A fresh interpreted copy whose ``custom_force`` calls ``laws[car].force(CornerState(…))``."""
    module = _interpreted_copy()

    def custom_force(car, corner, travel, travel_velocity, body_velocity, wheel_velocity, tyre_deflection):
        state = CornerState(float(travel), float(travel_velocity), float(body_velocity), float(wheel_velocity),
                            float(tyre_deflection))
        force = laws[car].force(state)
        # A law's bug must not pass as a force: a string parsed, or a NaN that MuJoCo flags as a bad
        # acceleration with no word of the law.
        if isinstance(force, (bool, np.bool_)) or not isinstance(force, (int, float, np.integer, np.floating)):
            raise ControllerError(f"{type(laws[car]).__name__}.force returned {force!r} ({type(force).__name__}); "
                                  "a force law returns a number, N")
        if not np.isfinite(force):
            raise ControllerError(f"{type(laws[car]).__name__}.force returned {force!r} at corner {corner}, state "
                                  f"{state}; a force law returns a finite force, N")
        return float(force)

    module.custom_force = custom_force
    return module


def shipped_gains(controller) -> tuple[int, list[float]] | None:
    """The compiled loop's controller kind and gains for a shipped law (by exact class: a subclass may
    have changed ``force``), or None for any other force law. A full-car LQR's gains are its
    ``gain_matrix``."""
    from . import control

    if type(controller) is control.Skyhook:
        gains = [controller.sky_damping_n_s_per_m]
    elif type(controller) is control.Groundhook:
        gains = [controller.ground_damping_n_s_per_m]
    elif type(controller) is control.Hybrid:
        gains = [controller.sky_damping_n_s_per_m, controller.ground_damping_n_s_per_m, controller.alpha]
    elif type(controller) is control.LQR:
        if controller.gain_matrix:
            return records.FULL_CAR_LQR, [0.0] * 4
        gains = list(controller.gain)
    else:
        return None
    return records.CONTROLLER_KINDS[type(controller).__name__], gains + [0.0] * (4 - len(gains))


@dataclass(frozen=True)
class CarSetup:
    """What one car of a fleet needs beyond its vehicle parameters (SI)."""

    kind: str  # passive | ideal | eha
    laws: tuple  # each corner's designed ForceLaw (one object for all on the full car's LQR)
    n_ctrl: int  # physics steps per controller update
    ehas: tuple  # one eha.EHA per corner (eha kind), fresh
    n_sub: int  # EHA steps per physics step
    c_bypass: tuple  # per corner, N·s/m, the bypass orifice's damping A²/K_b (0 without one)
    seat: tuple[float, float] = (0.0, 0.0)  # the seat point (x, y) from the CG, m (full car)

    @property
    def controller(self):
        """The car's law (its first corner's): what decides whether the compiled loop can run it."""
        return self.laws[0]


class FleetRun:
    """N cars stepped in lockstep through ``functions.run_fleet``."""

    def __init__(self, functions, fleet: Fleet, setups: list[CarSetup], *, road_rows: list[list[int]], n_log: int,
                 chunk_samples: int, full_log: bool, travel_bound_factor: float, travel_bound_margin_m: float,
                 end_stop_fraction: float) -> None:
        """``road_rows[n][k]``: the row of ``run``'s road arrays under wheel k of car n. A strut further out
        than ``travel_bound_factor`` × its half-stroke, and at least ``travel_bound_margin_m`` (m) past
        its stop, has diverged."""
        self.functions, self.fleet, self.setups = functions, fleet, setups
        self.n_log, self.full_log = n_log, full_log
        n, nc = len(setups), len(fleet.corners)
        dt = fleet.timestep
        self.cars = np.zeros(n, records.car_dtype(nc))
        self.state = np.zeros(n, records.car_state_dtype(nc))
        self.state["diverged_at"] = -1
        self.state["power_peak"] = -np.inf
        for k, (setup, p) in enumerate(zip(setups, fleet.params)):
            car, layout = self.cars[k], fleet.layout(k)
            if (layout["q_pitch"] >= 0) != (nc >= 2) or (layout["q_roll"] >= 0) != (nc == 4):
                # the step reads a car's pitch and roll from its corners (step.pitches, step.rolls)
                raise ValueError(f"a {nc}-corner car must pitch iff it has 2 or more corners and roll iff 4; "
                                 f"{fleet.name} has pitch {layout['q_pitch'] >= 0}, roll {layout['q_roll'] >= 0}")
            for key, value in layout.items():  # (a corner field holds exactly the car's corners)
                car[key] = value
            struts = fleet.corners_of(k)
            tyre_static = fleet.tyre_static(k)
            car["arm"] = [c.x_m for c in struts]
            car["lateral"] = [c.y_m for c in struts]
            car["tyre_k"] = [c.tyre_n_per_m for c in struts]
            car["tyre_c"] = [c.tyre_damping_n_s_per_m for c in struts]
            car["road"] = road_rows[k]
            car["tyre_static"] = tyre_static
            car["deflection0"] = [f / c.tyre_n_per_m for f, c in zip(tyre_static, struts)]
            self.state[k]["tyre_load"] = tyre_static
            past_stop = max((travel_bound_factor - 1.0) * p.stroke_half_m, travel_bound_margin_m)
            values = dict(wheel_drop=WHEEL_DROP_M, stroke=p.stroke_half_m, reach=2.0 * dt,
                          at_stop=end_stop_fraction * p.stroke_half_m, travel_bound=p.stroke_half_m + past_stop,
                          dt=dt, per_dt=1.0 / dt, interval=n_log * dt, kind=records.VARIANT_KINDS[setup.kind],
                          n_sub=setup.n_sub,
                          impact_k=fleet.impact_substeps, n_ctrl=setup.n_ctrl, seat_x=setup.seat[0],
                          seat_y=setup.seat[1])
            for key, value in values.items():
                car[key] = value
            for corner, law in enumerate(setup.laws):
                shipped = shipped_gains(law)
                car["controller"], car["gains"][corner] = (shipped if shipped is not None
                                                           else (records.CUSTOM_CONTROLLER, [0.0] * 4))
            if car["controller"] == records.FULL_CAR_LQR:
                car["gain_matrix"] = setup.laws[0].gain_matrix
        self._pack_ehas(nc)
        rows = len(BODY_SIGNALS) + (len(CORNER_SIGNALS) * nc if full_log else 0)
        self.log = np.zeros((n, rows, chunk_samples))
        d = fleet.data
        self.fleet_addr = data_addresses(d)
        self.own_data = OwnData(fleet.own_models)
        self.own_addr = self.own_data.addresses
        self.own_ptr = np.array([m._address for m in fleet.own_models], np.int64)
        self.own_data_ptr = self.own_data.pointers
        self.own_warning = np.zeros((n, 2 * d.warning.number.shape[0]), np.int32)
        # Where the position stage is the same at every qpos, it runs once, here, and the steps skip it.
        self.positions_fixed = position_stage_constant(fleet.model)
        if self.positions_fixed:
            mujoco.mj_fwdPosition(fleet.model, d)

    def _pack_ehas(self, n_corners: int) -> None:
        """The cars' EHAs into blocks of ``records.LANES`` lanes, whole cars to a block (the corners of
        a car, 1, 2 or 4, divide them), one ``n_sub`` to a block (the cars ordered by it). A block's
        loops run over its ``block_lanes``, the first; the idle ones after them stay zero.
        (One block type for every fleet: a single run's loops stop at its own EHAs, and numba compiles
        the step once per model, for its car records' type, not per size of fleet.)"""
        eha_cars = sorted((k for k, s in enumerate(self.setups) if s.ehas), key=lambda k: self.setups[k].n_sub)
        lanes = records.LANES
        blocks: list[list[tuple[int, int]]] = []
        for k in eha_cars:
            corners = [(k, corner) for corner in range(n_corners)]
            if (blocks and len(blocks[-1]) + n_corners <= lanes
                    and self.setups[blocks[-1][0][0]].n_sub == self.setups[k].n_sub):
                blocks[-1] += corners
            else:
                blocks.append(corners)
        self.ehas = records.zeros_aligned(len(blocks), records.EHA_BLOCK)
        if not blocks:
            return
        # every used lane's EHA, then each field into all of them at once
        entries = [(b, lane, k, c) for b, cars in enumerate(blocks) for lane, (k, c) in enumerate(cars)]
        block, lane, car, corner = (np.array(column, np.int64) for column in zip(*entries))
        ehas = [self.setups[k].ehas[c] for k, c in zip(car, corner)]
        coefs, states = np.zeros(len(ehas), records.EHA_COEF), np.zeros(len(ehas), records.EHA_STATE)
        for i, e in enumerate(ehas):  # (row by row: np.concatenate would promote the dtype per array)
            coefs[i], states[i] = e.coef[0], e.record[0]
        records.copy_lanes(self.ehas["coef"], block, lane, coefs, 0)
        records.copy_lanes(self.ehas["state"], block, lane, states, 0)
        coef = self.ehas["coef"]
        coef["corner"][block, lane] = corner
        coef["n_sub"][block, lane] = [self.setups[k].n_sub for k in car]
        coef["c_bypass"][block, lane] = [self.setups[k].c_bypass[c] for k, c in zip(car, corner)]
        coef["block_lanes"][block, lane] = [len(blocks[b]) for b in block]
        for b, l, k, c in entries:
            self.cars[k]["eha_block"][c], self.cars[k]["eha_lane"][c] = b, l

    def run(self, road_z: np.ndarray, road_v: np.ndarray, step0: int, n_block: int) -> int:
        """``n_block`` steps from step ``step0``; ``road_z``/``road_v``: road × step (rows as in
        ``road_rows``). Returns -1 or the step at which a car diverged (``diverged_car``)."""
        d, m = self.fleet.data, self.fleet.model
        mj = c_calls()
        return int(self.functions.run_fleet(
            mj.step1, mj.step2, mj.memmove, mj.check_pos, mj.check_vel, mj.fwd_velocity, self.positions_fixed,
            m._address, d._address, d.qpos, d.qvel, d.qacc, d.qfrc_applied,
            d.warning.number, d.warning.lastinfo, self.fleet_addr, self.cars, self.state, self.ehas,
            self.own_ptr, self.own_data_ptr, self.own_addr, self.own_warning, road_z, road_v, step0,
            n_block, self.n_log, self.log, self.full_log))

    def own_warning_counts(self, k: int) -> np.ndarray:
        """Car k's count of each MuJoCo warning in its own model's data (as of its last impact)."""
        return self.own_warning[k, 1::2]

    def diverged_car(self) -> int:
        return int(np.flatnonzero(self.state["diverged_at"] >= 0)[0])

    def comfort_bank(self, accumulators: list, model: str):
        """Every car's comfort channels (car k's ``metrics.MetricsAccumulator`` at k) on the log rows
        of their accelerations (``signals.comfort_rows``), as one ``metrics.ComfortBank``: its
        ``update(self.log, start, m)`` feeds them samples ``start`` … ``start + m`` of the chunk."""
        from .metrics import ComfortBank

        rows = comfort_rows(model)
        return ComfortBank([(k, BODY_SIGNALS.index(row), channel) for k, accumulator in enumerate(accumulators)
                            for name, row in rows.items() for channel in accumulator.channels(name)])

    def signals(self, k: int, start: int, m: int, suffixes: list[str], eha: bool) -> dict[str, np.ndarray]:
        """Car k's traces, samples ``start`` … ``start + m`` of the chunk (views)."""
        log = self.log[k]
        out = {name: log[row, start:start + m] for row, name in enumerate(BODY_SIGNALS)}
        if self.full_log:
            names = CORNER_SIGNALS if eha else VEHICLE_CORNER_SIGNALS
            for corner, suffix in enumerate(suffixes):
                first = len(BODY_SIGNALS) + len(CORNER_SIGNALS) * corner
                for row, name in enumerate(names):
                    out[name + suffix] = log[first + row, start:start + m]
        return out

    def write_back(self) -> None:
        """Each car's EHA records back into its ``eha.EHA`` objects (their energy and duty accounts;
        the first one's holds the car's bus), and its bus's peak power into its totals."""
        ehas = [(k, corner, e) for k, setup in enumerate(self.setups) for corner, e in enumerate(setup.ehas)]
        if not ehas:
            return
        block = np.array([self.cars[k]["eha_block"][c] for k, c, _ in ehas], np.int64)
        lane = np.array([self.cars[k]["eha_lane"][c] for k, c, _ in ehas], np.int64)
        states = np.zeros(len(ehas), records.EHA_STATE)
        records.copy_lanes(states, np.arange(len(ehas)), np.zeros(len(ehas), np.int64), self.ehas["state"][block], lane)
        for (k, corner, e), state in zip(ehas, states):
            e.record[0] = state
            if corner == 0:
                self.state[k]["power_peak"] = state["bus_power_peak"][0]
