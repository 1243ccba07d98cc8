"""MuJoCo vehicle models (``mjcf/``) with parameters applied through ``mujoco.MjSpec``, and fleets
of them in one model (``Fleet``) — a single run is a fleet of one.

The readouts (wheel height and velocity, mount velocity, tyre force) are in ``step``, which
reads the state through the named layout that ``Fleet.layout`` gives.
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
def compiled_model(model: str, params: VehicleParams, timestep: float, strut_damping: bool,
                   arena_bytes: int | None = None) -> mujoco.MjModel:
    """``build_model``, compiled once per parameter set in a process (an MjModel is never modified
    here); ``arena_bytes`` sets the size of its MjData's arena (None: MuJoCo's default)."""
    spec = configured_spec(model, params, timestep=timestep, strut_damping=strut_damping)
    if arena_bytes is not None:
        spec.memory = arena_bytes
    return spec.compile()


OWN_MODEL_ARENA_BYTES = 1 << 18


def build_model(model: str, params: VehicleParams, *, timestep: float, strut_damping: bool) -> mujoco.MjModel:
    """Compile the MJCF with ``params`` applied; ``strut_damping`` False removes the passive damper."""
    return configured_spec(model, params, timestep=timestep, strut_damping=strut_damping).compile()


def configured_spec(model: str, params: VehicleParams, *, timestep: float, strut_damping: bool) -> mujoco.MjSpec:
    """The model's MjSpec with ``params`` applied, not yet compiled."""
    spec = _parsed_spec(model).copy()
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


@functools.lru_cache(maxsize=8)
def _parsed_spec(model: str) -> mujoco.MjSpec:
    """The shipped MJCF parsed once per process (``configured_spec`` works on copies)."""
    return mujoco.MjSpec.from_file(str(mjcf_path(model)))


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


class Fleet:
    """N cars of one model in one ``MjModel`` (prefixes ``v0_``, ``v1_``, …, side by side), each with
    its own parameters, and each car's own model with its end stops for the steps it starts near one.

    The fleet model has no end stops (its strut joints are unlimited): a step with no stop engaged
    is the same arithmetic for a car in any fleet, so a car's numbers never depend on its
    neighbours; ``step.run_fleet`` moves a car that starts a step near a stop to its own model,
    where the stop's contact is integrated in ``impact_substeps`` fine steps of ``timestep``/k.

    Conventions: z up; suspension travel = strut extension from static mid-stroke (m, + = wheel
    moves away from the body); strut force + = extension; pitch + = nose down; the front wheel
    sits at +x. The tyre is a point-follower spring-damper on the road that can only push.
    """

    def __init__(self, model: str, params: list[VehicleParams], *, timestep: float, strut_damping: list[bool],
                 impact_substeps: int = 1) -> None:
        if not params:
            raise VehicleError("a fleet needs at least one vehicle")
        if not (isinstance(impact_substeps, int) and impact_substeps >= 1):
            raise VehicleError(f"impact_substeps must be an integer >= 1, got {impact_substeps!r}")
        silence_mujoco_warnings()
        self.name = model
        self.params = list(params)
        self.corners = MODELS[model]
        self.timestep = timestep
        self.impact_substeps = impact_substeps
        parent = mujoco.MjSpec()
        template = configured_spec(model, params[0], timestep=timestep, strut_damping=strut_damping[0])
        for key in ("timestep", "integrator", "gravity", "disableflags"):
            setattr(parent.option, key, getattr(template.option, key))
        for k, (p, damped) in enumerate(zip(params, strut_damping)):
            child = configured_spec(model, p, timestep=timestep, strut_damping=damped)
            for c in self.corners:
                child.joint(f"strut_{c}").limited = mujoco.mjtLimited.mjLIMITED_FALSE
            parent.worldbody.add_frame(pos=[0.0, 3.0 * k, 0.0]).attach_body(child.body("body"), f"v{k}_", "")
        self.model = parent.compile()
        self.data = mujoco.MjData(self.model)
        # Each car's own model: end stops on, the fine step of an impact; its arena is small (its
        # MjData holds one car for a step at a time, with at most a few end-stop constraints).
        self.own_models = [compiled_model(model, p, timestep / impact_substeps, damped, OWN_MODEL_ARENA_BYTES)
                           for p, damped in zip(params, strut_damping)]
        self.own_data = [mujoco.MjData(m) for m in self.own_models]

    def layout(self, k: int) -> dict[str, object]:
        """Car k's entries of ``records.CAR`` that say where its state lives: indices in its own
        model, and the offsets of its block in the fleet model (checked to be one contiguous block)."""
        own, fleet = self.own_models[k], self.model
        joint = lambda m, name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)  # noqa: E731
        local = lambda name: joint(own, name)  # noqa: E731
        prefixed = lambda name: joint(fleet, f"v{k}_{name}")  # noqa: E731
        out: dict[str, object] = {"n_corners": len(self.corners), "nq": own.nq, "nv": own.nv, "nu": own.nu,
                                  "nb": own.nbody - 1}
        out["q0"] = int(fleet.jnt_qposadr[prefixed("body_z")] - own.jnt_qposadr[local("body_z")])
        out["v0"] = int(fleet.jnt_dofadr[prefixed("body_z")] - own.jnt_dofadr[local("body_z")])
        body = lambda m, name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)  # noqa: E731
        out["b0"] = body(fleet, f"v{k}_body") - body(own, "body")
        act = lambda m, name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)  # noqa: E731
        out["u0"] = act(fleet, f"v{k}_eha_{self.corners[0]}") - act(own, f"eha_{self.corners[0]}")
        out["q_heave"], out["v_heave"] = int(own.jnt_qposadr[local("body_z")]), int(own.jnt_dofadr[local("body_z")])
        pitch = local("body_pitch")
        out["q_pitch"] = int(own.jnt_qposadr[pitch]) if pitch >= 0 else -1
        out["v_pitch"] = int(own.jnt_dofadr[pitch]) if pitch >= 0 else -1
        out["q_strut"] = [int(own.jnt_qposadr[local(f"strut_{c}")]) for c in self.corners]
        out["v_strut"] = [int(own.jnt_dofadr[local(f"strut_{c}")]) for c in self.corners]
        out["wheel"] = [body(own, f"wheel_{c}") for c in self.corners]
        out["actuator"] = [act(own, f"eha_{c}") for c in self.corners]
        for name, n in (("q", own.nq), ("v", own.nv), ("u", own.nu), ("b", own.nbody - 1)):
            first = out[name + "0"] + (1 if name == "b" else 0)
            if not 0 <= first <= {"q": fleet.nq, "v": fleet.nv, "u": fleet.nu, "b": fleet.nbody}[name] - n:
                raise VehicleError(f"car {k}'s {name} block is not contiguous in the fleet model")
        return out

    def arms(self, k: int) -> list[float]:
        """Each strut's distance ahead of the CG (m): 0 on the quarter car."""
        p = self.params[k]
        return [0.0] if self.name == "quarter_car" else [p.front_arm_m, -(p.wheelbase_m - p.front_arm_m)]

    def tyre_static(self, k: int) -> list[float]:
        """Each tyre's load at rest (N): its corner's sprung weight and its wheel's."""
        p = self.params[k]
        return [s + p.unsprung_mass_kg * GRAVITY for s in corner_static_loads(self.name, p)]

    def mujoco_warnings(self, k: int) -> list[str]:
        """MuJoCo's warnings raised so far in car k's run (the fleet's and its own model's), or []."""
        counts = self.data.warning.number + self.own_data[k].warning.number
        return [f"{mujoco.mjtWarning(w).name} ×{int(n)}" for w, n in enumerate(counts) if n > 0]

    def state_summary(self, k: int) -> str:
        """Car k's heave, pitch and strut travels now, one line."""
        layout = self.layout(k)
        q = self.data.qpos
        q0 = layout["q0"]
        pitch = q[q0 + layout["q_pitch"]] if layout["q_pitch"] >= 0 else 0.0
        return (f"body_z={q[q0 + layout['q_heave']]:.4g} m, pitch={pitch:.4g} rad, "
                + ", ".join(f"travel_{c}={q[q0 + a]:.4g} m" for c, a in zip(self.corners, layout["q_strut"])))
