"""MuJoCo vehicle models (``mjcf/``) with parameters applied through ``mujoco.MjSpec``.

``Vehicle`` is the thin layer over ``MjModel``/``MjData``: it names every readout (body
acceleration and velocity, suspension travel and velocity, wheel motion, tyre load, pitch), so
controllers, the EHA coupling and the metrics never touch raw ``qpos`` indices.

Conventions: z up; suspension travel = strut extension from static mid-stroke (m, + = wheel
moves away from the body); strut force + = extension; pitch + = nose down; the front wheel sits
at +x. The tyre is a point-follower spring-damper on the road that can only push.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

GRAVITY = 9.81
WHEEL_DROP_M = 0.5  # body origin to wheel centre in the MJCF files


class VehicleError(ValueError):
    """A vehicle parameter or model element is invalid or missing."""


@dataclass(frozen=True)
class VehicleParams:
    """One corner's parameters (SI); the half car carries two such corners.

    ``sprung_mass_kg`` is the sprung mass per corner (the half car's body weighs twice this).
    """

    sprung_mass_kg: float = 2000.0
    unsprung_mass_kg: float = 300.0
    spring_stiffness_n_per_m: float = 1.55e5  # body mode ≈ 1.4 Hz
    damping_n_s_per_m: float = 8.8e3  # ≈ 25 % of critical
    tyre_stiffness_n_per_m: float = 1.0e6
    tyre_damping_n_s_per_m: float = 0.0
    stroke_half_m: float = 0.05  # end stops (the EHA's stroke)
    wheelbase_m: float = 3.8
    cg_to_front_m: float | None = None  # None: mid-wheelbase
    pitch_inertia_kg_m2: float = 1.2e4  # ≈ 0.83·m·a·b for 4000 kg on 3.8 m

    def __post_init__(self) -> None:
        for name in ("sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_per_m", "tyre_stiffness_n_per_m",
                     "stroke_half_m", "wheelbase_m", "pitch_inertia_kg_m2"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise VehicleError(f"vehicle.{name} must be a number > 0, got {v!r}")
        for name in ("damping_n_s_per_m", "tyre_damping_n_s_per_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise VehicleError(f"vehicle.{name} must be a number >= 0, got {v!r}")
        if self.cg_to_front_m is not None and not 0 < self.cg_to_front_m < self.wheelbase_m:
            raise VehicleError(f"vehicle.cg_to_front_m must lie in (0, wheelbase_m), got {self.cg_to_front_m!r}")

    @property
    def front_arm_m(self) -> float:
        return self.wheelbase_m / 2 if self.cg_to_front_m is None else self.cg_to_front_m


MODELS = {"quarter_car": ("corner",), "half_car": ("front", "rear")}


def mjcf_path(model: str) -> Path:
    """Path of a shipped MJCF (works from a checkout and from an installed wheel)."""
    if model not in MODELS:
        raise VehicleError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
    here = Path(__file__).resolve().parent
    repo = here.parent / "mjcf" / f"{model}.xml"
    return repo if repo.is_file() else here / "mjcf" / f"{model}.xml"  # the wheel's suspension/mjcf


@functools.lru_cache(maxsize=16)
def compiled_model(model: str, params: VehicleParams, timestep: float, strut_damping: bool) -> mujoco.MjModel:
    """``build_model``, compiled once per parameter set in a process (an MjModel is never modified here)."""
    return build_model(model, params, timestep=timestep, strut_damping=strut_damping)


def build_model(model: str, params: VehicleParams, *, timestep: float, strut_damping: bool) -> mujoco.MjModel:
    """Compile the MJCF with ``params`` applied; ``strut_damping`` False removes the passive damper."""
    return configured_spec(model, params, timestep=timestep, strut_damping=strut_damping).compile()


def configured_spec(model: str, params: VehicleParams, *, timestep: float, strut_damping: bool) -> mujoco.MjSpec:
    """The model's MjSpec with ``params`` applied, not yet compiled."""
    spec = mujoco.MjSpec.from_file(str(mjcf_path(model)))
    corners = MODELS[model]
    spec.option.timestep = timestep
    body = _find(spec.body, "body", "body")
    n_corners = len(corners)
    body.mass = params.sprung_mass_kg * n_corners
    if model == "half_car":
        a = params.front_arm_m
        b = params.wheelbase_m - a
        pitch = body_pitch_inertia(params)
        body.inertia = np.array([body.inertia[0], pitch, pitch])
        _find(spec.body, "body", "wheel_front").pos = np.array([a, 0.0, -WHEEL_DROP_M])
        _find(spec.body, "body", "wheel_rear").pos = np.array([-b, 0.0, -WHEEL_DROP_M])
    for c, load in zip(corners, corner_static_loads(model, params)):
        wheel = _find(spec.body, "body", f"wheel_{c}")
        wheel.mass = params.unsprung_mass_kg
        wheel.inertia = np.full(3, WHEEL_ROTATIONAL_INERTIA_KG_M2)  # a point mass: it has no spin DOF
        strut = _find(spec.joint, "joint", f"strut_{c}")
        strut.stiffness[0] = params.spring_stiffness_n_per_m
        strut.springref = load / params.spring_stiffness_n_per_m  # preload: mid-stroke at rest
        strut.damping[0] = params.damping_n_s_per_m if strut_damping else 0.0
        strut.range = np.array([-params.stroke_half_m, params.stroke_half_m])
    return spec


# The wheels are point masses on their struts: a rotational inertia would pitch with the body and
# add to pitch_inertia_kg_m2. MuJoCo needs a positive one; this is negligible against any body's.
WHEEL_ROTATIONAL_INERTIA_KG_M2 = 1e-6


def body_pitch_inertia(params: VehicleParams) -> float:
    """The MJCF body's own pitch inertia (kg·m²), so that the car pitches with exactly
    ``pitch_inertia_kg_m2``, the sprung body's: each wheel hangs WHEEL_DROP_M below the pitch axis
    and swings its mass about it (m_u·drop², at static mid-stroke), which is taken off here."""
    wheels = 2 * params.unsprung_mass_kg * WHEEL_DROP_M ** 2
    own = params.pitch_inertia_kg_m2 - wheels
    if own <= 0.01 * params.pitch_inertia_kg_m2:
        raise VehicleError(f"vehicle.pitch_inertia_kg_m2 = {params.pitch_inertia_kg_m2:g} kg·m² is less than the "
                           f"{wheels:g} kg·m² that the two wheels, {WHEEL_DROP_M:g} m below the pitch axis, add by "
                           f"themselves; allowed: more than {wheels / 0.99:.4g} kg·m²")
    return own


def build_fleet(params: VehicleParams, n: int, *, timestep: float, strut_damping: bool) -> mujoco.MjModel:
    """``n`` independent quarter cars in one model (prefixes ``v0_``, ``v1_``, …), side by side."""
    if n < 1:
        raise VehicleError(f"a fleet needs at least one vehicle, got {n}")
    parent = mujoco.MjSpec()
    template = configured_spec("quarter_car", params, timestep=timestep, strut_damping=strut_damping)
    parent.option.timestep = timestep
    parent.option.integrator = template.option.integrator
    parent.option.gravity = template.option.gravity
    parent.option.disableflags = template.option.disableflags
    for k in range(n):
        child = configured_spec("quarter_car", params, timestep=timestep, strut_damping=strut_damping)
        parent.worldbody.add_frame(pos=[0.0, 3.0 * k, 0.0]).attach_body(child.body("body"), f"v{k}_", "")
    return parent.compile()


def corner_static_loads(model: str, params: VehicleParams) -> tuple[float, ...]:
    """Sprung weight each strut carries at rest (N), front first."""
    if model == "quarter_car":
        return (params.sprung_mass_kg * GRAVITY,)
    total = 2 * params.sprung_mass_kg * GRAVITY
    a = params.front_arm_m
    b = params.wheelbase_m - a
    return (total * b / params.wheelbase_m, total * a / params.wheelbase_m)


def _find(getter, kind: str, name: str):
    element = getter(name)
    if element is None:
        raise VehicleError(f"MJCF has no {kind} named {name!r}")
    return element


@functools.lru_cache(maxsize=1)
def silence_mujoco_warnings() -> None:
    """Keep MuJoCo's warnings off stderr and out of a ``MUJOCO_LOG.TXT`` in the working folder: a run
    reads them from ``MjData.warning`` and stops as diverged (``Vehicle.mujoco_warnings``)."""
    mujoco.set_mju_user_warning(lambda message: None)


class Vehicle:
    """A compiled vehicle with named readouts and the tyre model.

    Call ``begin_step()`` (kinematics of the current state), read, ``set_strut_forces``,
    ``apply_tyres``, then ``end_step()`` (integrate) — MuJoCo's mj_step1 / mj_step2 split.

    ``impact_substeps`` k > 1: a step that starts at, or within two steps' travel of, an end stop is
    integrated as k MuJoCo steps of ``timestep``/k (``near_end_stop``, ``end_step(fine=True)``,
    ``impact_substep``): the stops' 5 ms contact converges at first order in the step, the rest of
    the car does not need it.
    """

    def __init__(self, model: str, params: VehicleParams, *, timestep: float, strut_damping: bool,
                 impact_substeps: int = 1) -> None:
        if not (isinstance(impact_substeps, int) and impact_substeps >= 1):
            raise VehicleError(f"impact_substeps must be an integer >= 1, got {impact_substeps!r}")
        silence_mujoco_warnings()
        self.name = model
        self.params = params
        self.corners = MODELS[model]
        self.model = compiled_model(model, params, timestep, strut_damping)
        self.impact_substeps = impact_substeps
        self.fine_model = (compiled_model(model, params, timestep / impact_substeps, strut_damping)
                           if impact_substeps > 1 else self.model)
        self.data = mujoco.MjData(self.model)
        m = self.model
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        self._qz = m.jnt_qposadr[jid("body_z")]
        self._vz = m.jnt_dofadr[jid("body_z")]
        pitch = jid("body_pitch")
        self._qp = m.jnt_qposadr[pitch] if pitch >= 0 else -1
        self._vp = m.jnt_dofadr[pitch] if pitch >= 0 else -1
        self._qs = [m.jnt_qposadr[jid(f"strut_{c}")] for c in self.corners]
        self._vs = [m.jnt_dofadr[jid(f"strut_{c}")] for c in self.corners]
        self._wheel = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{c}") for c in self.corners]
        self._act = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"eha_{c}") for c in self.corners]
        a = params.front_arm_m
        self.arm = [0.0] if model == "quarter_car" else [a, -(params.wheelbase_m - a)]
        self.static_loads = corner_static_loads(model, params)
        unsprung_w = params.unsprung_mass_kg * GRAVITY
        self.tyre_static = [s + unsprung_w for s in self.static_loads]
        self._deflection0 = [f / params.tyre_stiffness_n_per_m for f in self.tyre_static]
        self.tyre_load = [f for f in self.tyre_static]
        self.timestep = timestep
        self.refresh()

    # -- stepping ----------------------------------------------------------------------------------
    def begin_step(self, fine: bool = False) -> None:
        """Kinematics of the current state; ``fine`` on an impact sub-step."""
        mujoco.mj_step1(self.fine_model if fine else self.model, self.data)
        self.refresh()

    def end_step(self, fine: bool = False) -> None:
        """Integrate one step, or (``fine``) the first of ``impact_substeps`` steps."""
        mujoco.mj_step2(self.fine_model if fine else self.model, self.data)
        self.refresh()

    def near_end_stop(self) -> bool:
        """Whether a strut is at its end stop, or within two steps' travel at its present speed (m, m/s)."""
        if self.impact_substeps == 1:
            return False
        stroke, reach = self.params.stroke_half_m, 2.0 * self.timestep
        q, v = self._q, self._v
        for a, b in zip(self._qs, self._vs):  # a plain loop: this runs every physics step
            if abs(q[a]) + reach * abs(v[b]) > stroke:
                return True
        return False

    def impact_substep(self, road_z: list[float], road_v: list[float]) -> None:
        """One further fine step: kinematics, tyres on the step's road, integration; strut forces held."""
        self.begin_step(fine=True)
        self.apply_tyres(road_z, road_v)
        self.end_step(fine=True)

    def layout(self) -> list[int]:
        """Where the state lives, for code that reads ``data`` directly (the compiled loop): qpos and
        dof addresses of heave and pitch (−1 on the quarter car), then per corner of two (zeros for a
        missing one) the strut's qpos and dof addresses, then the wheel body ids and strut actuator ids."""
        out = [self._qz, self._vz, self._qp, self._vp] + [0] * 8
        for k in range(len(self.corners)):
            out[4 + 2 * k], out[5 + 2 * k] = self._qs[k], self._vs[k]
            out[8 + k], out[10 + k] = self._wheel[k], self._act[k]
        return out

    @property
    def tyre_static_deflection(self) -> list[float]:
        """Each tyre's static deflection under its corner's weight (m)."""
        return list(self._deflection0)

    def refresh(self) -> None:
        """Re-read the state (also after ``data`` was advanced from outside ``begin_step``/``end_step``).

        Readouts use Python copies of the state: one conversion per step instead of one per read."""
        self._q = self.data.qpos.tolist()
        self._v = self.data.qvel.tolist()

    def set_strut_forces(self, forces: list[float]) -> None:
        ctrl = self.data.ctrl
        for k, f in zip(self._act, forces):
            ctrl[k] = f

    def apply_tyres(self, road_z: list[float], road_v: list[float]) -> None:
        """Tyre forces from road height (m) and velocity (m/s) under each wheel; lift-off allowed."""
        p = self.params
        xfrc = self.data.xfrc_applied
        for k, (zr, vr) in enumerate(zip(road_z, road_v)):
            zw, vw = self.wheel_height(k), self.wheel_velocity(k)
            f = p.tyre_stiffness_n_per_m * (self._deflection0[k] + zr - zw) + p.tyre_damping_n_s_per_m * (vr - vw)
            f = f if f > 0.0 else 0.0
            self.tyre_load[k] = f
            xfrc[self._wheel[k], 2] = f

    # -- readouts ----------------------------------------------------------------------------------
    def pitch(self) -> float:
        return self._q[self._qp] if self._qp >= 0 else 0.0

    def pitch_rate(self) -> float:
        return self._v[self._vp] if self._vp >= 0 else 0.0

    def pitch_acceleration(self) -> float:
        return float(self.data.qacc[self._vp]) if self._vp >= 0 else 0.0

    def body_height(self) -> float:
        """Heave of the body's centre of mass from static equilibrium (m)."""
        return self._q[self._qz]

    def heave_acceleration(self) -> float:
        """Vertical acceleration of the body's centre of mass (m/s²), valid after ``end_step``."""
        return float(self.data.qacc[self._vz])

    def body_velocity_at_cg(self) -> float:
        """Vertical velocity of the body's centre of mass (m/s)."""
        return self._v[self._vz]

    def body_velocity(self, k: int) -> float:
        """Absolute vertical velocity of the body above strut k (m/s)."""
        if self._qp < 0:
            return self._v[self._vz]
        return self._v[self._vz] - self.arm[k] * math.cos(self.pitch()) * self.pitch_rate()

    def body_acceleration(self, k: int) -> float:
        """Vertical acceleration of the body above strut k (m/s²), valid after ``end_step``."""
        th, w = self.pitch(), self.pitch_rate()
        return self.heave_acceleration() - self.arm[k] * (math.cos(th) * self.pitch_acceleration() - math.sin(th) * w * w)

    def suspension_travel(self, k: int) -> float:
        return self._q[self._qs[k]]

    def suspension_velocity(self, k: int) -> float:
        return self._v[self._vs[k]]

    def suspension_acceleration(self, k: int) -> float:
        """Strut k's extension acceleration (m/s²) of the last step: valid from ``end_step`` until the next."""
        return float(self.data.qacc[self._vs[k]])

    def wheel_height(self, k: int) -> float:
        """Wheel centre height from its static position (m)."""
        q = self._q
        if self._qp < 0:
            return q[self._qz] - q[self._qs[k]]
        th, s = q[self._qp], q[self._qs[k]]
        return q[self._qz] - self.arm[k] * math.sin(th) - (WHEEL_DROP_M + s) * math.cos(th) + WHEEL_DROP_M

    def wheel_velocity(self, k: int) -> float:
        q, v = self._q, self._v
        if self._qp < 0:
            return v[self._vz] - v[self._vs[k]]
        th, w = q[self._qp], v[self._vp]
        s, sd = q[self._qs[k]], v[self._vs[k]]
        return v[self._vz] - self.arm[k] * math.cos(th) * w + (WHEEL_DROP_M + s) * math.sin(th) * w - sd * math.cos(th)

    def mujoco_warnings(self) -> list[str]:
        """MuJoCo's warnings raised so far in this run (each names what went wrong), or []."""
        counts = self.data.warning.number
        if not counts.any():
            return []
        return [f"{mujoco.mjtWarning(w).name} ×{int(n)}" for w, n in enumerate(counts) if n > 0]

    def state_summary(self) -> str:
        return (f"body_z={self.data.qpos[self._qz]:.4g} m, pitch={self.pitch():.4g} rad, "
                + ", ".join(f"travel_{c}={self.suspension_travel(k):.4g} m" for k, c in enumerate(self.corners)))
