"""MuJoCo vehicle models (``mjcf/``) with parameters applied through ``mujoco.MjSpec``, and fleets
of them in one model (``Fleet``) — a single run is a fleet of one.

The readouts (wheel height and velocity, mount velocity, tyre force) are in ``step``, which
reads the state through the named layout that ``Fleet.layout`` gives.
"""

from __future__ import annotations

import functools
import math
import threading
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
    """The vehicle's parameters (SI). The body carries ``sprung_mass_kg`` per corner (the half car's
    body weighs twice this, the full car's four times); spring, damper and tyre values are per
    corner, and ``front_*`` / ``rear_*`` override them per axle (None: the common value).

    Geometry from the CG: ``cg_to_front_m`` ahead of the CG to the front axle (None: mid-wheelbase),
    ``cg_lateral_m`` the CG's offset to the left of the track's centre line (+ = left). The full car's
    anti-roll bars couple an axle's wheels with a torsional stiffness (N·m/rad) on the bar angle
    (s_left − s_right)/track_width_m; 0 = no bar.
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
    pitch_inertia_kg_m2: float | None = None  # the body's; None: PITCH_INERTIA_PER_TRACK_KG_M2 per track
    track_width_m: float = 2.0  # full car: between the left and right wheels
    roll_inertia_kg_m2: float = 4.0e3  # full car: the body's about its CG (radius of gyration ≈ 0.35·track)
    cg_lateral_m: float = 0.0  # full car
    front_spring_stiffness_n_per_m: float | None = None
    rear_spring_stiffness_n_per_m: float | None = None
    front_damping_n_s_per_m: float | None = None
    rear_damping_n_s_per_m: float | None = None
    front_tyre_stiffness_n_per_m: float | None = None
    rear_tyre_stiffness_n_per_m: float | None = None
    front_anti_roll_n_m_per_rad: float = 0.0  # full car
    rear_anti_roll_n_m_per_rad: float = 0.0

    def __post_init__(self) -> None:
        optional = {n for n, f in type(self).__dataclass_fields__.items() if f.default is None}  # None: a rule
        for names, allowed, ok in ((_POSITIVE, "> 0", lambda v: v > 0), (_NON_NEGATIVE, ">= 0", lambda v: v >= 0)):
            for name in names:
                v = getattr(self, name)
                if v is None and name in optional:
                    continue
                if not (isinstance(v, (int, float)) and math.isfinite(v) and ok(v)):
                    raise VehicleError(f"vehicle.{name} must be a number {allowed}, got {v!r}")
        if self.cg_to_front_m is not None and not 0 < self.cg_to_front_m < self.wheelbase_m:
            raise VehicleError(f"vehicle.cg_to_front_m must lie in (0, wheelbase_m), got {self.cg_to_front_m!r}")
        if not (isinstance(self.cg_lateral_m, (int, float)) and abs(self.cg_lateral_m) < self.track_width_m / 2):
            raise VehicleError(f"vehicle.cg_lateral_m must lie within ±track_width_m/2 = "
                               f"±{self.track_width_m / 2:g} m, got {self.cg_lateral_m!r}")

    @property
    def front_arm_m(self) -> float:
        return self.wheelbase_m / 2 if self.cg_to_front_m is None else self.cg_to_front_m

    def axle_value(self, name: str, axle: str | None) -> float:
        """The per-corner value ``name`` (e.g. ``"damping_n_s_per_m"``) on ``axle`` (front, rear or None)."""
        override = getattr(self, f"{axle}_{name}") if axle else None
        return getattr(self, name) if override is None else override


_POSITIVE = ("sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_per_m", "tyre_stiffness_n_per_m",
             "stroke_half_m", "wheelbase_m", "pitch_inertia_kg_m2", "track_width_m", "roll_inertia_kg_m2",
             "front_spring_stiffness_n_per_m", "rear_spring_stiffness_n_per_m", "front_tyre_stiffness_n_per_m",
             "rear_tyre_stiffness_n_per_m")
_NON_NEGATIVE = ("damping_n_s_per_m", "tyre_damping_n_s_per_m", "front_damping_n_s_per_m", "rear_damping_n_s_per_m",
                 "front_anti_roll_n_m_per_rad", "rear_anti_roll_n_m_per_rad")
PITCH_INERTIA_PER_TRACK_KG_M2 = 1.2e4  # ≈ 0.83·m·a·b for 4000 kg on 3.8 m: the half car's body

MODELS = {"quarter_car": ("corner",), "half_car": ("front", "rear"), "full_car": ("fl", "fr", "rl", "rr")}


@dataclass(frozen=True)
class Corner:
    """One strut of a model (SI): where it sits from the CG (x forward, y left), its axle (None on
    the quarter car), spring, damper and tyre, and the sprung weight it carries at rest (N)."""

    name: str
    axle: str | None
    track: str  # left | right: which wheel track of the road (a one-track car rides the left one)
    x_m: float
    y_m: float
    spring_n_per_m: float
    damping_n_s_per_m: float
    tyre_n_per_m: float
    tyre_damping_n_s_per_m: float
    static_load_n: float


def corners(model: str, params: VehicleParams) -> list[Corner]:
    """The model's struts, front first, left before right. Static loads from the CG position by
    lever arms: front axle W·b/L, rear W·a/L, each split left (t/2 + y_cg)/t, right (t/2 − y_cg)/t."""
    if model not in MODELS:
        raise VehicleError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
    n = len(MODELS[model])
    weight = n * params.sprung_mass_kg * GRAVITY
    a = params.front_arm_m
    b = params.wheelbase_m - a
    half_t, y_cg = params.track_width_m / 2, params.cg_lateral_m
    out = []
    for name in MODELS[model]:
        axle = None if model == "quarter_car" else ("front" if name.startswith("f") else "rear")
        x = 0.0 if axle is None else (a if axle == "front" else -b)
        load = weight if axle is None else weight * (b if axle == "front" else a) / params.wheelbase_m
        y, track = 0.0, "left"
        if model == "full_car":
            track = "left" if name.endswith("l") else "right"
            y = (half_t if track == "left" else -half_t) - y_cg
            load *= (half_t + y_cg if track == "left" else half_t - y_cg) / params.track_width_m
        v = lambda key: params.axle_value(key, axle)  # noqa: E731
        out.append(Corner(name, axle, track, x, y, v("spring_stiffness_n_per_m"), v("damping_n_s_per_m"),
                          v("tyre_stiffness_n_per_m"), params.tyre_damping_n_s_per_m, load))
    return out


def mjcf_path(model: str) -> Path:
    """Path of a shipped MJCF (works from a checkout and from an installed wheel)."""
    if model not in MODELS:
        raise VehicleError(f"model must be one of {', '.join(MODELS)}, got {model!r}")
    here = Path(__file__).resolve().parent
    repo = here.parent / "mjcf" / f"{model}.xml"
    return repo if repo.is_file() else here / "mjcf" / f"{model}.xml"  # the wheel's suspension/mjcf


@functools.lru_cache(maxsize=16)
def compiled_model(model: str, params: VehicleParams, timestep: float, strut_damping: bool,
                   arena_bytes: int | None = None, visuals: bool = True, motors: bool = True) -> mujoco.MjModel:
    """``build_model``, compiled once per parameter set in a process (an MjModel is never modified
    here); ``arena_bytes`` sets the size of its MjData's arena (None: MuJoCo's default); ``visuals``
    and ``motors`` as in ``configured_spec``."""
    spec = configured_spec(model, params, timestep=timestep, strut_damping=strut_damping, visuals=visuals,
                           motors=motors)
    if arena_bytes is not None:
        spec.memory = arena_bytes
    return spec.compile()


OWN_MODEL_ARENA_BYTES = 1 << 18


def build_model(model: str, params: VehicleParams, *, timestep: float, strut_damping: bool) -> mujoco.MjModel:
    """Compile the MJCF with ``params`` applied; ``strut_damping`` False removes the passive damper."""
    return configured_spec(model, params, timestep=timestep, strut_damping=strut_damping).compile()


def configured_spec(model: str, params: VehicleParams, *, timestep: float, strut_damping: bool,
                    visuals: bool = True, motors: bool = True) -> mujoco.MjSpec:
    """The model's MjSpec with ``params`` applied, not yet compiled. ``visuals`` False drops what only
    draws the car (``without_visuals``): the same dynamics, bit for bit, in less of MuJoCo's time.
    ``motors`` False drops the struts' motors (``without_motors``), for a caller that applies the
    strut forces as generalized forces."""
    spec = _stripped_spec(model, visuals, motors).copy()
    spec.option.timestep = timestep
    body = _find(spec.body, "body", "body")
    struts = corners(model, params)
    body.mass = params.sprung_mass_kg * len(struts)
    if model != "quarter_car":
        roll, pitch = body_inertia(model, params)
        body.inertia = np.array([body.inertia[0] if roll is None else roll, pitch, pitch])
    for c in struts:
        wheel = _find(spec.body, "body", f"wheel_{c.name}")
        if model != "quarter_car":
            wheel.pos = np.array([c.x_m, c.y_m, -WHEEL_DROP_M])
        wheel.mass = params.unsprung_mass_kg
        wheel.inertia = np.full(3, WHEEL_ROTATIONAL_INERTIA_KG_M2)  # a point mass: it has no spin DOF
        strut = _find(spec.joint, "joint", f"strut_{c.name}")
        strut.stiffness[0] = c.spring_n_per_m
        strut.springref = c.static_load_n / c.spring_n_per_m  # preload: mid-stroke at rest
        strut.damping[0] = c.damping_n_s_per_m if strut_damping else 0.0
        strut.range = np.array([-params.stroke_half_m, params.stroke_half_m])
    if model == "full_car":
        # Each bar is a fixed tendon of length s_left − s_right whose spring ½·(k/t²)·L² is the bar's
        # torsion ½·k·((s_left − s_right)/t)² on its angle; it is nil at rest (struts at mid-stroke).
        t = params.track_width_m
        for axle, k_bar in (("front", params.front_anti_roll_n_m_per_rad), ("rear", params.rear_anti_roll_n_m_per_rad)):
            bar = _find(spec.tendon, "tendon", f"arb_{axle}")
            if np.ndim(bar.stiffness):
                bar.stiffness[0] = k_bar / t ** 2
            else:  # MuJoCo before 3.8: a scalar
                bar.stiffness = k_bar / t ** 2
    return spec


def without_visuals(spec: mujoco.MjSpec) -> None:
    """Delete the spec's geoms, sites and lights. They only draw the car: contacts are off (the tyre
    is a force from the road) and the inertias are given, not taken from the geoms, so the dynamics
    do not change. Without them MuJoCo's kinematics skip their poses, about a tenth of a fleet's
    MuJoCo step (docs/performance.md)."""
    if spec.compiler.inertiafromgeom != mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE:
        raise VehicleError("the vehicle MJCF must give its inertias (compiler inertiafromgeom=\"false\")")
    for element in [*spec.geoms, *spec.sites, *spec.lights]:
        spec.delete(element)


def without_motors(spec: mujoco.MjSpec) -> None:
    """Delete the struts' motors. A motor of gear 1 on a strut joint puts its force, as it is, on
    that joint's degree of freedom; the simulated models (``Fleet``) get the strut forces and the
    tyres' there directly, as generalized forces (``step.load_forces``), and MuJoCo then skips its
    actuation stage (docs/performance.md)."""
    for actuator in list(spec.actuators):
        if not (actuator.trntype == mujoco.mjtTrn.mjTRN_JOINT and actuator.gear[0] == 1.0
                and not any(actuator.gear[1:]) and actuator.gaintype == mujoco.mjtGain.mjGAIN_FIXED
                and actuator.gainprm[0] == 1.0 and actuator.biastype == mujoco.mjtBias.mjBIAS_NONE
                and actuator.dyntype == mujoco.mjtDyn.mjDYN_NONE and actuator.target.startswith("strut_")
                and not any(actuator.ctrlrange) and not any(actuator.forcerange)
                and mujoco.mjtLimited.mjLIMITED_TRUE not in (actuator.ctrllimited, actuator.forcelimited)):
            raise VehicleError(f"the vehicle MJCF's actuator {actuator.name!r} must be a plain motor of gear 1 "
                               "on a strut joint")
        spec.delete(actuator)


def euler_is_exact(model: mujoco.MjModel) -> bool:
    """Whether semi-implicit Euler steps ``model`` to the bit as the implicit integrator does: nothing
    in MuJoCo depends on velocity (no joint or tendon damping, only plain motors), so the implicit
    integrator's derivatives are zero, and nothing is constrained (no limits, friction loss or
    equality; contacts off), so both solve the same system the same way."""
    plain_motors = ((model.actuator_gaintype == mujoco.mjtGain.mjGAIN_FIXED)
                    & (model.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE)
                    & (model.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE)).all()
    unconstrained = (not model.jnt_limited.any() and not model.tendon_limited.any() and model.neq == 0
                     and not model.dof_frictionloss.any() and not model.tendon_frictionloss.any()
                     and (model.ngeom == 0 or model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT))
    return bool(plain_motors and unconstrained and not model.dof_damping.any() and not model.tendon_damping.any())


def position_stage_constant(model: mujoco.MjModel) -> bool:
    """Whether MuJoCo's position stage (``mj_fwdPosition``: kinematics, inertias, the mass matrix and
    its factor, collisions, constraints) gives the later stages the same numbers, to the bit, at
    every ``qpos``, so that a step can skip it once it has run (``step.run_fleet``). It does where
    every joint slides along a fixed axis (no hinge or ball turns one) and nothing else reads
    positions: the mass matrix holds sums of masses, each slide's motion axis is fixed, and the
    inertias' lever arms, which move with the bodies, meet only the rotations that no joint has.
    The springs read ``qpos`` in the velocity stage, which still runs. So the quarter car; not the
    half or full car, whose body pitches."""
    opt = model.opt
    return bool((model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE).all() and model.ngeom == 0 and model.nsite == 0
                and model.nu == 0 and model.nsensor == 0 and model.ntendon == 0 and model.neq == 0
                and model.nflex == 0 and not model.jnt_limited.any() and not model.body_gravcomp.any()
                and opt.density == 0 and opt.viscosity == 0 and not np.any(opt.wind)
                and not opt.enableflags & mujoco.mjtEnableBit.mjENBL_ENERGY)


@functools.lru_cache(maxsize=8)
def _parsed_spec(model: str) -> mujoco.MjSpec:
    """The shipped MJCF parsed once per process (``configured_spec`` works on copies)."""
    return mujoco.MjSpec.from_file(str(mjcf_path(model)))


@functools.lru_cache(maxsize=16)
def _stripped_spec(model: str, visuals: bool, motors: bool) -> mujoco.MjSpec:
    """The parsed MJCF less what ``configured_spec`` drops, once per process: a fleet builds a spec
    per car, and deleting each car's geoms, sites, lights and motors again was a fifth of its build."""
    spec = _parsed_spec(model).copy()
    if not visuals:
        without_visuals(spec)
    if not motors:
        without_motors(spec)
    return spec


# The wheels are point masses on their struts: a rotational inertia would pitch with the body and
# add to pitch_inertia_kg_m2. MuJoCo needs a positive one; this is negligible against any body's.
WHEEL_ROTATIONAL_INERTIA_KG_M2 = 1e-6


def body_inertia(model: str, params: VehicleParams) -> tuple[float | None, float]:
    """The MJCF body's own roll (None on the half car) and pitch inertias (kg·m²), so that the car
    rolls and pitches with exactly the sprung body's ``roll_inertia_kg_m2`` and pitch inertia: each
    wheel hangs WHEEL_DROP_M below the axes and swings its mass about them (m_u·drop² per wheel, at
    static mid-stroke), which is taken off here."""
    n = len(MODELS[model])
    wheels = n * params.unsprung_mass_kg * WHEEL_DROP_M ** 2
    pitch = pitch_inertia(model, params)
    out = []
    for name, value in (("roll_inertia_kg_m2", params.roll_inertia_kg_m2 if model == "full_car" else None),
                        ("pitch_inertia_kg_m2", pitch)):
        if value is None:
            out.append(None)
            continue
        own = value - wheels
        if own <= 0.01 * value:
            raise VehicleError(f"vehicle.{name} = {value:g} kg·m² is less than the {wheels:g} kg·m² that the {n} "
                               f"wheels, {WHEEL_DROP_M:g} m below the axis, add by themselves; allowed: more than "
                               f"{wheels / 0.99:.4g} kg·m²")
        out.append(own)
    return out[0], out[1]


def pitch_inertia(model: str, params: VehicleParams) -> float:
    """The sprung body's pitch inertia (kg·m²): ``pitch_inertia_kg_m2``, or by default
    PITCH_INERTIA_PER_TRACK_KG_M2 for each track (left and right) of wheels: the full car's is twice
    the half car's."""
    if params.pitch_inertia_kg_m2 is not None:
        return params.pitch_inertia_kg_m2
    return PITCH_INERTIA_PER_TRACK_KG_M2 * (2 if model == "full_car" else 1)


def corner_static_loads(model: str, params: VehicleParams) -> tuple[float, ...]:
    """Sprung weight each strut carries at rest (N), in the order of ``MODELS``."""
    return tuple(c.static_load_n for c in corners(model, params))


def _find(getter, kind: str, name: str):
    element = getter(name)
    if element is None:
        raise VehicleError(f"MJCF has no {kind} named {name!r}")
    return element


# MuJoCo's callback setters hold a lock of their own while they run Python code: two threads setting
# one at once deadlock, one holding that lock and waiting for the GIL, the other holding the GIL and
# waiting for that lock (seen in a two-worker sweep). A Python lock waits without the GIL.
_CALLBACK_LOCK = threading.Lock()


def silence_mujoco_warnings() -> None:
    """Keep MuJoCo's warnings off stderr and out of a ``MUJOCO_LOG.TXT`` in the working folder: a run
    reads them from ``MjData.warning`` and stops as diverged (``Fleet.mujoco_warnings``). Safe to
    call from several threads at once (a sweep's workers each build fleets)."""
    with _CALLBACK_LOCK:
        _install_silent_warning_handler()


@functools.lru_cache(maxsize=1)
def _install_silent_warning_handler() -> None:
    mujoco.set_mju_user_warning(lambda message: None)


class Fleet:
    """N cars of one model in one ``MjModel`` (car k's elements named ``element_name(k, …)``, all at
    the origin), each with its own parameters, and each car's own model with its end stops for the
    steps it starts near one.

    The fleet model has no end stops (its strut joints are unlimited): a step with no stop engaged
    is the same arithmetic for a car in any fleet, so a car's numbers never depend on its
    neighbours; ``step.run_fleet`` moves a car that starts a step near a stop to its own model,
    where the stop's contact is integrated in ``impact_substeps`` fine steps of ``timestep``/k.

    Conventions: z up, x forward, y left; suspension travel = strut extension from static mid-stroke
    (m, + = wheel moves away from the body); strut force + = extension; pitch + = nose down; roll +
    = left side up; the front wheels sit at +x. The tyre is a point-follower spring-damper on the road that can only push.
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
        template = configured_spec(model, params[0], timestep=timestep, strut_damping=strut_damping[0])

        def empty_spec() -> mujoco.MjSpec:
            spec = mujoco.MjSpec()
            for key in ("timestep", "integrator", "gravity", "disableflags"):
                setattr(spec.option, key, getattr(template.option, key))
            return spec

        # The cars go into groups of about √N, and the groups into the fleet (car k's elements are
        # named ``element_name(k, …)``): an attach costs in proportion to the spec it goes into, so N
        # cars attached one by one cost O(N²) — 0.23 s for 256 cars, against 0.06 s grouped. The
        # compiled model's numbers are the same, array for array.
        parent, self._group_size = empty_spec(), max(1, math.isqrt(len(params)))
        for first in range(0, len(params), self._group_size):
            group = empty_spec()
            for k in range(first, min(len(params), first + self._group_size)):
                child = configured_spec(model, params[k], timestep=timestep, strut_damping=strut_damping[k],
                                        visuals=False, motors=False)
                for c in self.corners:
                    child.joint(f"strut_{c}").limited = mujoco.mjtLimited.mjLIMITED_FALSE
                # Every car at the same place (contacts are off, so they do not meet): a car's world
                # coordinates, and so MuJoCo's rounding of its roll and pitch lever arms, are the same
                # in any fleet as in its own model.
                group.worldbody.add_frame(pos=[0.0, 0.0, 0.0]).attach_body(child.body("body"), self._prefixes(k)[1], "")
            parent.attach(group, frame=parent.worldbody.add_frame(pos=[0.0, 0.0, 0.0]), prefix=self._prefixes(first)[0])
        self.model = parent.compile()
        if euler_is_exact(self.model):
            # EHA cars: their damping is the EHAs', outside MuJoCo, and the fleet has no end stops.
            # Euler saves forming and factoring the implicit integrator's (zero) derivatives, about
            # a ninth of the fleet's MuJoCo step (docs/performance.md).
            self.model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        self.data = mujoco.MjData(self.model)
        # Each car's own model: end stops on, the fine step of an impact; its arena is small (its
        # data, ``engine.OwnData``, holds one car for a step at a time, with at most a few end-stop
        # constraints).
        self.own_models = [compiled_model(model, p, timestep / impact_substeps, damped, OWN_MODEL_ARENA_BYTES,
                                          visuals=False, motors=False) for p, damped in zip(params, strut_damping)]

    def _prefixes(self, k: int) -> tuple[str, str]:
        """The prefixes car k's elements get in the fleet model: its group's, then its own."""
        return f"g{k // self._group_size}_", f"v{k}_"

    def element_name(self, k: int, name: str) -> str:
        """The fleet model's name of car k's element ``name`` (its name in the car's own model)."""
        return "".join(self._prefixes(k)) + name

    def layout(self, k: int) -> dict[str, object]:
        """Car k's entries of ``records.car_dtype`` that say where its state lives: indices in its own
        model, and the offsets of its block in the fleet model (checked to be one contiguous block)."""
        own, fleet = self.own_models[k], self.model
        joint = lambda m, name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)  # noqa: E731
        local = lambda name: joint(own, name)  # noqa: E731
        prefixed = lambda name: joint(fleet, self.element_name(k, name))  # noqa: E731
        out: dict[str, object] = {"nq": own.nq, "nv": own.nv}
        out["q0"] = int(fleet.jnt_qposadr[prefixed("body_z")] - own.jnt_qposadr[local("body_z")])
        out["v0"] = int(fleet.jnt_dofadr[prefixed("body_z")] - own.jnt_dofadr[local("body_z")])
        out["q_heave"], out["v_heave"] = int(own.jnt_qposadr[local("body_z")]), int(own.jnt_dofadr[local("body_z")])
        for axis in ("pitch", "roll"):
            j = local(f"body_{axis}")
            out[f"q_{axis}"] = int(own.jnt_qposadr[j]) if j >= 0 else -1
            out[f"v_{axis}"] = int(own.jnt_dofadr[j]) if j >= 0 else -1
        out["q_strut"] = [int(own.jnt_qposadr[local(f"strut_{c}")]) for c in self.corners]
        out["v_strut"] = [int(own.jnt_dofadr[local(f"strut_{c}")]) for c in self.corners]
        for name, n, total in (("q", own.nq, fleet.nq), ("v", own.nv, fleet.nv)):
            if not 0 <= out[name + "0"] <= total - n:
                raise VehicleError(f"car {k}'s {name} block is not contiguous in the fleet model")
        return out

    def corners_of(self, k: int) -> list[Corner]:
        """Car k's struts (``corners``)."""
        return corners(self.name, self.params[k])

    def tyre_static(self, k: int) -> list[float]:
        """Each tyre's load at rest (N): its corner's sprung weight and its wheel's."""
        return [c.static_load_n + self.params[k].unsprung_mass_kg * GRAVITY for c in self.corners_of(k)]

    def mujoco_warnings(self, k: int, own_counts: np.ndarray) -> list[str]:
        """MuJoCo's warnings raised so far in car k's run, or []: the fleet's, and ``own_counts``, the
        counts of each warning in its own model's data."""
        counts = self.data.warning.number + own_counts
        return [f"{mujoco.mjtWarning(w).name} ×{int(n)}" for w, n in enumerate(counts) if n > 0]

    def state_summary(self, k: int) -> str:
        """Car k's heave, pitch, roll and strut travels now, one line."""
        layout = self.layout(k)
        q = self.data.qpos
        q0 = layout["q0"]
        angle = lambda axis: q[q0 + layout[f"q_{axis}"]] if layout[f"q_{axis}"] >= 0 else 0.0  # noqa: E731
        return (f"body_z={q[q0 + layout['q_heave']]:.4g} m, pitch={angle('pitch'):.4g} rad, "
                + (f"roll={angle('roll'):.4g} rad, " if layout["q_roll"] >= 0 else "")
                + ", ".join(f"travel_{c}={q[q0 + a]:.4g} m" for c, a in zip(self.corners, layout["q_strut"])))
