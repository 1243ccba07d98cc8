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
from dataclasses import dataclass

import mujoco
import numpy as np

from . import records
from .control import CornerState
from .signals import BODY_SIGNALS, CORNER_SIGNALS, VEHICLE_CORNER_SIGNALS, comfort_rows
from .vehicle import WHEEL_DROP_M, Fleet


@functools.lru_cache(maxsize=1)
def c_calls():
    """``mj_step1`` and ``mj_step2`` of the C library the ``mujoco`` module loaded, and ``memmove``,
    as ctypes functions on raw addresses; None when the bindings hide their structs' addresses."""
    if not (hasattr(mujoco.MjModel, "_address") and hasattr(mujoco.MjData, "_address")):
        return None
    here = os.path.dirname(mujoco.__file__)
    libs = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib"))
                  + glob.glob(os.path.join(here, "mujoco.dll")))
    if not libs:
        return None
    lib = ctypes.CDLL(libs[0])
    step = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
    move = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t)
    return (*(step(ctypes.cast(f, ctypes.c_void_p).value) for f in (lib.mj_step1, lib.mj_step2)),
            move(ctypes.cast(ctypes.memmove, ctypes.c_void_p).value))


@functools.lru_cache(maxsize=1)
def compiled():
    """``step`` compiled by numba, or None without numba or a loadable libmujoco."""
    try:
        from . import step
    except ImportError:
        return None
    return step if c_calls() is not None else None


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
        return float(laws[car].force(state))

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
                 chunk_samples: int, full_log: bool, travel_bound_factor: float, end_stop_fraction: float) -> None:
        """``road_rows[n][k]``: the row of ``run``'s road arrays under wheel k of car n."""
        self.functions, self.fleet, self.setups = functions, fleet, setups
        self.n_log, self.full_log = n_log, full_log
        n, nc = len(setups), len(fleet.corners)
        dt = fleet.timestep
        self.cars = np.zeros(n, records.CAR)
        self.state = np.zeros(n, records.CAR_STATE)
        self.coef = np.zeros((n, nc), records.EHA_COEF)
        self.eha = np.zeros((n, nc), records.EHA_STATE)
        self.state["diverged_at"] = -1
        self.state["power_peak"] = -np.inf
        for k, (setup, p) in enumerate(zip(setups, fleet.params)):
            car, layout = self.cars[k], fleet.layout(k)
            for key, value in layout.items():
                if isinstance(value, list):
                    car[key][:len(value)] = value
                else:
                    car[key] = value
            struts = fleet.corners_of(k)
            tyre_static = fleet.tyre_static(k)
            car["arm"][:nc] = [c.x_m for c in struts]
            car["lateral"][:nc] = [c.y_m for c in struts]
            car["tyre_k"][:nc] = [c.tyre_n_per_m for c in struts]
            car["tyre_c"][:nc] = [c.tyre_damping_n_s_per_m for c in struts]
            car["c_bypass"][:nc] = setup.c_bypass
            car["road"][:nc] = road_rows[k]
            car["tyre_static"][:nc] = tyre_static
            car["deflection0"][:nc] = [f / c.tyre_n_per_m for f, c in zip(tyre_static, struts)]
            self.state[k]["tyre_load"][:nc] = tyre_static
            values = dict(wheel_drop=WHEEL_DROP_M, stroke=p.stroke_half_m, reach=2.0 * dt,
                          at_stop=end_stop_fraction * p.stroke_half_m, travel_bound=travel_bound_factor * p.stroke_half_m,
                          dt=dt, interval=n_log * dt, kind=records.VARIANT_KINDS[setup.kind], n_sub=setup.n_sub,
                          impact_k=fleet.impact_substeps, n_ctrl=setup.n_ctrl, seat_x=setup.seat[0],
                          seat_y=setup.seat[1])
            for key, value in values.items():
                car[key] = value
            for corner, law in enumerate(setup.laws):
                shipped = shipped_gains(law)
                car["controller"], car["gains"][corner] = (shipped if shipped is not None
                                                           else (records.CUSTOM_CONTROLLER, [0.0] * 4))
            if car["controller"] == records.FULL_CAR_LQR:
                car["gain_matrix"][:nc] = setup.laws[0].gain_matrix
            for corner, e in enumerate(setup.ehas):
                self.coef[k, corner] = e.coef[0]
                self.eha[k, corner] = e.record[0]
        self.bus = records.fresh_buses(self.coef)  # each car's DC bus, shared by its motors
        rows = len(BODY_SIGNALS) + (len(CORNER_SIGNALS) * nc if full_log else 0)
        self.log = np.zeros((n, rows, chunk_samples))
        d = fleet.data
        self.fleet_addr = self._addresses(d)
        self.own_addr = np.array([self._addresses(o) for o in fleet.own_data], np.int64)
        self.own_ptr = np.array([m._address for m in fleet.own_models], np.int64)
        self.own_data_ptr = np.array([o._address for o in fleet.own_data], np.int64)
        self.own_warning = np.zeros((n, 2 * d.warning.number.shape[0]), np.int32)

    @staticmethod
    def _addresses(d: mujoco.MjData) -> np.ndarray:
        """The data arrays ``step.move_state`` moves, in the order of its A_* rows."""
        return np.array([d.qpos.ctypes.data, d.qvel.ctypes.data, d.qacc.ctypes.data, d.qacc_warmstart.ctypes.data,
                         d.ctrl.ctypes.data, d.xfrc_applied.ctypes.data, d.warning.lastinfo.ctypes.data], np.int64)

    def run(self, road_z: np.ndarray, road_v: np.ndarray, step0: int, n_block: int) -> int:
        """``n_block`` steps from step ``step0``; ``road_z``/``road_v``: road × step (rows as in
        ``road_rows``). Returns -1 or the step at which a car diverged (``diverged_car``)."""
        d, m = self.fleet.data, self.fleet.model
        step1, step2, move = c_calls()
        return int(self.functions.run_fleet(
            step1, step2, move, m._address, d._address, d.qpos, d.qvel, d.qacc, d.xfrc_applied, d.ctrl,
            d.warning.number, d.warning.lastinfo, self.fleet_addr, self.cars, self.state, self.coef, self.eha,
            self.bus, self.own_ptr, self.own_data_ptr, self.own_addr, self.own_warning, road_z, road_v, step0,
            n_block, self.n_log, self.log, self.full_log))

    def diverged_car(self) -> int:
        return int(np.flatnonzero(self.state["diverged_at"] >= 0)[0])

    def comfort_signals(self, k: int, start: int, m: int, model: str) -> dict[str, np.ndarray]:
        """What ``metrics.MetricsAccumulator.update`` reads of car k: its interval-mean body (and
        pitch; and on the full car the seat's) acceleration, samples ``start`` … ``start + m`` of
        the chunk (views)."""
        log = self.log[k]
        return {key: log[BODY_SIGNALS.index(row), start:start + m] for key, row in comfort_rows(model).items()}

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
        """Each car's EHA records back into its ``eha.EHA`` objects (their energy and duty accounts)."""
        for k, setup in enumerate(self.setups):
            for corner, e in enumerate(setup.ehas):
                e.record[0] = self.eha[k, corner]
