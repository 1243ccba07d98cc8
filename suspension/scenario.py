"""Scenario files (``roads/*.yaml``): validated with pydantic, turned into simulation objects.

Field names that carry a non-SI unit say so (``speed_kmh``, ``height_mm``); everything is
converted to SI here, at the edge. Unknown keys, wrong types and out-of-range values raise
``ScenarioError`` with a one-line message that names the field and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import functools
import math
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator

from .control import CONTROLLERS
from .metrics import BASIC_METHOD_LIMITS, basic_method_exceeded, metric_names, priced
from .eha.params import PRESETS, BusParams, ParameterError, override_names, preset
from .road import (ISO8608, Bump, Measured, Pothole, RightTrack, RoadError, RoadProfile, Step, Sweep, profile_columns,
                   read_profile_csv)
from .sim import DRIVER_SEAT_M, SimConfig, Variant
from .sim import check_rates as sim_rates
from .sim import log_samples
from .sim import check_strut_friction_step, check_tyre_step
from .vehicle import VehicleError, VehicleParams, body_inertia

KMH = 1 / 3.6


class ScenarioError(ValueError):
    """Bad scenario input; the message is one line naming the field."""


class _Strict(BaseModel):
    """Unknown keys, non-finite numbers and booleans given for numbers are refused."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_a_number(cls, value: Any, info: ValidationInfo) -> Any:
        if isinstance(value, bool) and _numeric(cls.model_fields[info.field_name].annotation):
            raise ValueError(f"a number is needed, got the boolean {value}")
        return value


def _numeric(annotation: Any) -> bool:
    """Whether a field takes a number (float, int, or one of them or None)."""
    return annotation in (float, int) or set(getattr(annotation, "__args__", ())) in ({float, type(None)},
                                                                                       {int, type(None)})


class VehicleSpec(_Strict):
    # Physical ranges: a corner from a scooter's to a mining truck's.
    sprung_mass_kg: float = Field(2000.0, ge=10, le=1e5)
    unsprung_mass_kg: float = Field(300.0, ge=1, le=1e4)
    spring_stiffness_n_per_m: float = Field(1.55e5, ge=1e2, le=1e8)
    damping_n_s_per_m: float = Field(8.8e3, ge=0, le=1e7)
    tyre_stiffness_n_per_m: float = Field(1.0e6, ge=1e3, le=1e10)
    tyre_damping_n_s_per_m: float = Field(0.0, ge=0, le=1e6)
    stroke_mm: float = Field(50.0, ge=1, le=1000, description="half stroke: end stops at ±stroke_mm")
    wheelbase_m: float = Field(3.8, ge=0.5, le=30)
    cg_to_front_m: float | None = Field(None, gt=0, le=30)
    pitch_inertia_kg_m2: float | None = Field(None, ge=1, le=1e8, description="the body's; default 1.2e4 per track")
    # The full car's (per-axle values also apply to the half car's two corners).
    track_width_m: float = Field(2.0, ge=0.3, le=10)
    roll_inertia_kg_m2: float = Field(4.0e3, ge=1, le=1e8)
    cg_lateral_m: float = Field(0.0, ge=-5, le=5, description="CG left of the track's centre line (+ = left)")
    front_spring_stiffness_n_per_m: float | None = Field(None, ge=1e2, le=1e8)
    rear_spring_stiffness_n_per_m: float | None = Field(None, ge=1e2, le=1e8)
    front_damping_n_s_per_m: float | None = Field(None, ge=0, le=1e7)
    rear_damping_n_s_per_m: float | None = Field(None, ge=0, le=1e7)
    front_tyre_stiffness_n_per_m: float | None = Field(None, ge=1e3, le=1e10)
    rear_tyre_stiffness_n_per_m: float | None = Field(None, ge=1e3, le=1e10)
    front_anti_roll_n_m_per_rad: float = Field(0.0, ge=0, le=1e8)
    rear_anti_roll_n_m_per_rad: float = Field(0.0, ge=0, le=1e8)


class _EventFields(_Strict):
    """Parameters of a discrete road event (the road's own, or one in ``road.events``)."""

    x_m: float = Field(20.0, ge=-1e4, le=1e7)
    height_mm: float = Field(80.0, ge=-1000, le=1000, description="bump or step height")
    depth_mm: float = Field(50.0, gt=0, le=1000)
    length_m: float = Field(0.5, gt=0, le=1000)
    shape: Literal["half_sine", "trapezoid"] = "half_sine"
    ramp_m: float = Field(0.1, gt=0, le=500)
    rise_m: float = Field(0.05, gt=0, le=1000)
    f_start_hz: float = Field(0.5, gt=0, le=1000)
    f_end_hz: float = Field(20.0, gt=0, le=1000)
    amplitude_mm: float = Field(5.0, gt=0, le=1000)
    sweep_duration_s: float | None = Field(None, gt=0, le=7200)
    side: Literal["left", "right", "both"] = Field("both", description="the full car's wheel track(s) it lies on")


class EventSpec(_EventFields):
    type: Literal["bump", "pothole", "step", "sweep"]


class RoadSpec(_EventFields):
    type: Literal["iso8608", "bump", "pothole", "step", "sweep", "csv", "flat"] = "iso8608"
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = Field("C", alias="class")
    waviness: float = Field(2.0, ge=0.5, le=4.0)
    n_min_cycles_per_m: float = Field(0.011, gt=0, le=100)
    n_max_cycles_per_m: float = Field(2.83, gt=0, le=100)
    speed_kmh: float = Field(72.0, gt=0, le=300)
    seed: int = Field(1, ge=0, lt=2 ** 63)
    amplitudes: Literal["fixed", "rayleigh"] = Field("fixed", description="harmonic amplitudes of the ISO road")
    fade_in_m: float = Field(10.0, ge=0, le=1e4)
    envelope_m: float = Field(0.0, ge=0, le=5)
    csv: str | None = None
    left_right: Literal["coherent", "identical", "independent"] = Field(
        "coherent", description="the full car's two random tracks")
    coherence_length_m: float = Field(5.0, gt=0, le=1e4, description="L_c of the coherence γ(n) = exp(−B·n/(L_c·n0))")
    events: list[EventSpec] = []

    def located_events(self) -> list[tuple[str, _EventFields]]:
        """Each event of the road and the field it is written in: the road's own (a road of an
        event type) and ``events``."""
        own = [("road", self)] if self.type not in ("iso8608", "csv", "flat") else []
        return own + [(f"road.events.{i}", e) for i, e in enumerate(self.events)]

    def sides(self) -> list[tuple[str, str]]:
        """Where each event of the road lies, ``(field, side)``."""
        return [(where, e.side) for where, e in self.located_events()]

    @model_validator(mode="after")
    def _band(self) -> "RoadSpec":
        if self.n_min_cycles_per_m >= self.n_max_cycles_per_m:
            raise ValueError(f"road band reversed: n_min_cycles_per_m ({self.n_min_cycles_per_m}) must be below "
                             f"n_max_cycles_per_m ({self.n_max_cycles_per_m})")
        if self.type == "csv" and not self.csv:
            raise ValueError("road.type csv needs road.csv: a path to an x_m,z_m (or x_m,z_left_m,z_right_m) file")
        return self


class ControllerSpec(_Strict):
    type: Literal["skyhook", "groundhook", "hybrid", "lqr"] = "skyhook"
    sky_damping_n_s_per_m: float = Field(2.0e4, ge=0, le=1e7)
    ground_damping_n_s_per_m: float = Field(1.0e4, ge=0, le=1e7)
    alpha: float = Field(0.7, ge=0, le=1)
    accel_weight: float = Field(1.0, ge=0, le=1e12)
    travel_weight: float = Field(1.0e3, ge=0, le=1e12)
    tyre_weight: float = Field(1.0e-8, ge=0, le=1e12)
    force_weight: float = Field(1.0e-10, ge=1e-20, le=1e12)


class BusSpec(_Strict):
    """The DC bus the car's motors share (``eha.params.BusParams``); its source voltage is the EHA's
    ``bus_voltage_v``. The default is ideal: no resistance, every regenerated joule accepted."""

    source_resistance_ohm: float = Field(0.0, ge=0, le=100)
    regen: Literal["battery", "resistor"] = "battery"
    battery_efficiency: float = Field(1.0, gt=0, le=1)
    chopper_threshold_v: float = Field(360.0, gt=0, le=1e4)


class SeatSpec(_Strict):
    """The full car's seat point on the body, from the CG (x forward, y left); default the driver's."""

    x_m: float = Field(DRIVER_SEAT_M[0], ge=-30, le=30)
    y_m: float = Field(DRIVER_SEAT_M[1], ge=-5, le=5)


class ExpectSpec(_Strict):
    variant: str
    metric: str
    max: float | None = None
    min: float | None = None
    below_variant: str | None = None
    by_pct: float = Field(0.0, ge=0, le=100)

    @model_validator(mode="after")
    def _one_bound(self) -> "ExpectSpec":
        if self.max is None and self.min is None and self.below_variant is None:
            raise ValueError("an expect entry needs max, min or below_variant")
        # Entries that no run can pass: they would fail every CI run, whatever the car does.
        if self.max is not None and self.min is not None and self.min > self.max:
            raise ValueError(f"min {self.min:g} > max {self.max:g}: no value can pass")
        if self.below_variant == self.variant:
            raise ValueError(f"below_variant {self.below_variant!r} is the variant itself; name another")
        return self


class ScenarioSpec(_Strict):
    name: str
    model: Literal["quarter_car", "half_car", "full_car"] = "quarter_car"
    duration_s: float = Field(60.0, gt=0, le=7200)
    physics_dt_s: float = Field(2e-4, ge=1e-6, le=2e-3)
    impact_substeps: int = Field(8, ge=1, le=64)
    controller_hz: float = Field(1000.0, gt=0, le=1e6)
    log_hz: float = Field(1000.0, ge=1000.0, le=1e6)
    description: str = ""
    vehicle: VehicleSpec = VehicleSpec()
    road: RoadSpec = RoadSpec()
    controller: ControllerSpec = ControllerSpec()
    seat: SeatSpec = SeatSpec()
    derating: bool = Field(True, description="the drives' thermal derating and saturation-aware force loop")
    bus: BusSpec = BusSpec()
    eha: dict[str, float] = {}
    variants: list[str] = ["passive", "ideal", "baseline", "improved"]
    expect: list[ExpectSpec] = []

    @field_validator("eha", mode="before")
    @classmethod
    def _eha_keys_and_numbers(cls, value: Any) -> Any:
        # Names first: a nested key (``eha.motor.peak``) is an unknown name, not "a number is needed".
        allowed = override_names()
        for key, v in (value.items() if isinstance(value, dict) else ()):
            if key not in allowed:
                raise ValueError(f"unknown EHA parameter {key!r}{_suggest(key, allowed)}; allowed: {', '.join(allowed)}")
            if isinstance(v, bool):
                raise ValueError(f"eha.{key}: a number is needed, got the boolean {v}")
        return value

    @field_validator("variants")
    @classmethod
    def _variant_names(cls, value: list[str]) -> list[str]:
        allowed = variant_names()
        for name in value:
            if name not in allowed:
                raise ValueError(f"unknown variant {name!r}{_suggest(name, allowed)}; allowed: {', '.join(allowed)}")
        if not value:
            raise ValueError("at least one variant is needed")
        twice = listed_twice(value)
        if twice is not None:  # one column per variant: a second would be dropped unsaid
            raise ValueError(f"{twice!r} is listed twice; list each variant once")
        return value

    @model_validator(mode="after")
    def _one_track(self) -> "ScenarioSpec":
        """A side-specific event needs two wheel tracks: a one-track car meets every event."""
        if self.model != "full_car":
            for where, side in self.road.sides():
                if side != "both":
                    raise ValueError(f"{where}.side = {side!r} needs model full_car (a {self.model} has one wheel "
                                     f"track); allowed here: both")
        return self

    @model_validator(mode="after")
    def _seat_on_the_body(self) -> "ScenarioSpec":
        """The full car's seat must sit on its body: within a wheelbase of the CG along it, and between
        the wheels across it (a typo such as 12 for 1.2 m gave a seat metric far off the car)."""
        if self.model == "full_car":
            x_max, y_max = self.vehicle.wheelbase_m, self.vehicle.track_width_m / 2
            if abs(self.seat.x_m) > x_max or abs(self.seat.y_m) > y_max:
                raise ValueError(f"seat ({self.seat.x_m:g}, {self.seat.y_m:g}) m is off the body; allowed: |x_m| <= "
                                 f"wheelbase_m = {x_max:g} m, |y_m| <= track_width_m / 2 = {y_max:g} m")
        return self

    @model_validator(mode="after")
    def _expect_variants(self) -> "ScenarioSpec":
        for e in self.expect:
            for v in (e.variant, e.below_variant):
                if v is not None and v not in self.variants:
                    raise ValueError(f"expect names variant {v!r}, which the scenario does not run "
                                     f"(variants: {', '.join(self.variants)})")
        return self


def variant_names() -> list[str]:
    return ["passive", "ideal", *PRESETS]


def variant_kind(name: str) -> str:
    """``passive`` (the MJCF damper), ``ideal`` (the force law exactly) or ``eha`` (a preset)."""
    return name if name in ("passive", "ideal") else "eha"


# The parts of a scenario that a variant's run does not read: its words and checks, what its
# actuator lacks (a passive strut has no controller and no EHA, an ideal one no EHA, its drive
# limits and bus included), and what its car lacks (below).
NOT_PHYSICS = ("name", "description", "variants", "expect")
_NOT_READ_BY_KIND = {"passive": ("controller", "controller_hz", "eha", "derating", "bus"),
                     "ideal": ("eha", "derating", "bus"), "eha": ()}
# What a car does not read of the vehicle and the road: the one-track cars no second track, roll,
# bars or seat; the quarter car no axles (one corner, the common values), no wheelbase and no pitch.
_ONE_TRACK = {"track_width_m", "roll_inertia_kg_m2", "cg_lateral_m", "front_anti_roll_n_m_per_rad",
              "rear_anti_roll_n_m_per_rad"}
_AXLES = {"wheelbase_m", "cg_to_front_m", "pitch_inertia_kg_m2", *(f"{axle}_{name}" for axle in ("front", "rear")
          for name in ("spring_stiffness_n_per_m", "damping_n_s_per_m", "tyre_stiffness_n_per_m"))}
_NOT_READ_BY_MODEL = {
    "quarter_car": {"seat": True, "vehicle": _ONE_TRACK | _AXLES, "road": {"left_right", "coherence_length_m"}},
    "half_car": {"seat": True, "vehicle": _ONE_TRACK, "road": {"left_right", "coherence_length_m"}},
    "full_car": {},
}


# A road that is not random (a bump, a sweep, a profile, flat) reads none of the random road's
# fields, and one that is not measured no profile path.
_RANDOM_ROAD = {"road_class", "waviness", "n_min_cycles_per_m", "n_max_cycles_per_m", "seed", "amplitudes",
                "fade_in_m", "left_right", "coherence_length_m"}


# The fields each kind of event reads (``_event``); the road itself, when it is random, measured or
# flat, reads none of them.
_EVENT_READS = {"bump": {"x_m", "height_mm", "length_m", "shape", "ramp_m", "side"},
                "pothole": {"x_m", "depth_mm", "length_m", "side"}, "step": {"x_m", "height_mm", "rise_m", "side"},
                "sweep": {"x_m", "f_start_hz", "f_end_hz", "amplitude_mm", "sweep_duration_s", "side"}}


def _unread_event_fields(kind: str) -> set[str]:
    return set(_EventFields.model_fields) - _EVENT_READS.get(kind, set())


def run_inputs(spec: ScenarioSpec, variant: str) -> dict[str, Any]:
    """What the run of ``variant`` reads of ``spec``: two specs with equal inputs give the same run."""
    unread = {**{k: True for k in (*NOT_PHYSICS, *_NOT_READ_BY_KIND[variant_kind(variant)])},
              **_NOT_READ_BY_MODEL[spec.model]}
    road = set(unread.get("road", ())) | _unread_event_fields(spec.road.type)
    road |= set() if spec.road.type == "iso8608" else _RANDOM_ROAD
    road |= set() if spec.road.type == "csv" else {"csv"}
    unread["road"] = {**{k: True for k in road},
                      "events": {i: _unread_event_fields(e.type) for i, e in enumerate(spec.road.events)}}
    return spec.model_dump(exclude=unread)


def variants_reading(a: ScenarioSpec, b: ScenarioSpec) -> list[str]:
    """The variants whose runs differ between ``a`` and ``b`` (``run_inputs``)."""
    return [v for v in variant_names() if run_inputs(a, v) != run_inputs(b, v)]


def run_distance_m(spec: ScenarioSpec) -> float:
    """How far the front axle travels in the run (m): road.speed_kmh × duration_s."""
    return spec.road.speed_kmh * KMH * spec.duration_s


def metrics_of(spec: ScenarioSpec, variant: str) -> list[str]:
    """The numeric metric keys a run of ``variant`` reports and that mean what they say for it (the
    ideal actuator's electrical figures do not: ``metrics.priced``)."""
    kind = variant_kind(variant)
    return [k for k in metric_names(spec.model, kind == "eha") if priced(kind, k)]


START_LEVEL_TOLERANCE_M = 1e-3  # a road this far off z = 0 where the wheels start is a jolt


def notes(name_or_path: str, sets: list[str], spec: ScenarioSpec,
          roads: tuple[RoadProfile, RoadProfile | None] | None = None) -> list[str]:
    """What a run of ``spec`` (the scenario ``name_or_path`` with ``sets``) would not say by itself:
    each ``--set`` that none of its variants reads (an EHA parameter on the passive car), a road that
    does not start level under the wheels (a measured one, a random one without its fade-in), and
    each road event that starts beyond the run's distance (a pothole scenario cut to 1 s).
    ``roads``: the (left, right) profiles the run built (``build_roads``), else built here."""
    out = []
    for k, item in enumerate(sets):
        if item.split("=", 1)[0].split(".", 1)[0].strip() in NOT_PHYSICS:
            continue  # which variants run and what they must meet: read, though not by the physics
        try:
            without = load_spec(name_or_path, sets[:k] + sets[k + 1:])
        except ScenarioError:  # the others need it (road.csv for road.type=csv): it is read
            continue
        if without.model_dump(exclude=set(NOT_PHYSICS)) == spec.model_dump(exclude=set(NOT_PHYSICS)):
            continue  # the scenario's own value again (--duration 60 on a 60 s scenario)
        readers = variants_reading(without, spec)
        if not set(readers) & set(spec.variants):
            out.append(f"--set {item} changes nothing for {', '.join(spec.variants)}{reader_hint(readers)}")
    # The car starts at rest on z = 0: a road off level under a wheel at t = 0 is a step in its
    # first physics step (a measured road's own level, a random road without its fade-in).
    wheelbase = spec.vehicle.wheelbase_m if spec.model != "quarter_car" else 0.0
    off = max(abs(float(road.height(x))) for road in (roads or build_roads(spec)) if road is not None
              for x in (0.0, -wheelbase))
    if off > START_LEVEL_TOLERANCE_M:
        where = "x_m = 0" + (", or the wheelbase behind it" if wheelbase else "")
        fix = {"csv": "to start at rest, give the profile's heights relative to its start",
               "iso8608": "road.fade_in_m > 0 fades the random road in from level"}.get(
            spec.road.type, "to start at rest, start the event past x_m = 0")
        out.append(f"road: {off * 1e3:.3g} mm off level under a wheel at t = 0 ({where}); the car starts at rest on "
                   f"z = 0, so its first step meets that step ({fix})")
    distance = run_distance_m(spec)
    for where, event in spec.road.located_events():
        if event.x_m >= distance:
            out.append(f"{where} ({event.type} at x_m = {event.x_m:g} m) lies beyond the run's {distance:.3g} m "
                       "(road.speed_kmh × duration_s): the car never reaches it")
    return out


def result_notes(spec: ScenarioSpec, metrics: dict[str, dict]) -> list[str]:
    """What the figures of a run (``metrics`` by variant) would not say by themselves: where the
    motors overloaded the bus's source (its figures then are no real source's), where a winding
    passed its insulation class's limit (``derating: off``), and where a
    variant's body acceleration passes ISO 2631-1 §6.3's limits for the basic method (shocks), so
    that its Wk RMS, and the comfort label read from it, may understate it."""
    out = []
    ehas = {name: build_variant(spec, name).eha for name in metrics if variant_kind(name) == "eha"}
    overloaded = {name: m["bus_overload_fraction"] for name, m in metrics.items() if m.get("bus_overload_fraction")}
    if overloaded:
        r, v_s = spec.bus.source_resistance_ohm, max(ehas[n].motor.bus_voltage_v for n in overloaded)
        out.append(f"{', '.join(overloaded)}: the motors drew more than the bus's source can deliver "
                   f"(V_s²/4R = {v_s * v_s / (4 * r) / 1e3:.3g} kW at bus.source_resistance_ohm = {r:g}) in up to "
                   f"{max(overloaded.values()) * 100:.2g} % of the steps; there the bus model holds V_s/2 and books "
                   "energy no such source delivers, where a real drive would trip: its bus and energy figures are "
                   "not to be trusted (a stiffer source, a lower bus.source_resistance_ohm)")
    hot = {name: (metrics[name]["winding_temperature_peak_c"], eha.thermal.limit_c) for name, eha in ehas.items()
           if metrics[name]["winding_temperature_peak_c"] > eha.thermal.limit_c}
    if hot:
        shown = ", ".join(f"{name} {peak:.4g} °C" for name, (peak, _) in hot.items())
        limit = max(limit for _, limit in hot.values())
        out.append(f"the winding passed its insulation class's limit ({limit:g} °C): {shown}, where a real drive "
                   f"derates or trips{'' if spec.derating else ' (derating: on models it)'}: these figures are of a "
                   "motor run past its rating")
    passed = {name: basic_method_exceeded(m, spec.duration_s) for name, m in metrics.items()
              if "body_accel_wk_rms" in m}
    passed = {name: p for name, p in passed.items() if p}
    if not passed:
        return out
    worst = {}
    for p in passed.values():
        for ratio, value in p.items():
            worst[ratio] = max(worst.get(ratio, 0.0), value)
    shown = ", ".join(f"{ratio} up to {value:.3g} (> {BASIC_METHOD_LIMITS[ratio]:g})" for ratio, value in worst.items())
    return out + [f"{', '.join(passed)}: {shown}: by ISO 2631-1 §6.3 the basic method (the Wk RMS, and the comfort "
                  "label read from it) may understate these shocks; read the MTVV and the VDV beside it"]


def reader_hint(readers: list[str]) -> str:
    """The end of a refusal of a field that the chosen variants do not read: who does."""
    return f"; it is read by {', '.join(readers)}" if readers else "; no variant reads it on this car and road"


def listed_twice(values: list) -> object | None:
    """The first value that ``values`` lists a second time (1 and 1.0 are one value), or None."""
    for k, value in enumerate(values):
        if value in values[:k]:
            return value
    return None


def _suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


# -- loading ----------------------------------------------------------------------------------------
def scenario_dir() -> Path:
    """``roads/`` of the checkout, or the copy a wheel installs as ``suspension/roads``."""
    here = Path(__file__).resolve().parent
    repo = here.parent / "roads"
    return repo if repo.is_dir() else here / "roads"


def resolve_path(name_or_path: str) -> Path:
    """A path, or the name/stem of a shipped scenario in ``roads/``."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    for cand in (scenario_dir() / name_or_path, scenario_dir() / f"{name_or_path}.yaml",
                 scenario_dir() / f"{name_or_path.replace('-', '_')}.yaml"):
        if cand.is_file():
            return cand
    shipped = sorted(f.stem for f in scenario_dir().glob("*.yaml"))
    raise ScenarioError(f"scenario {name_or_path!r} not found: give a YAML path or one of {', '.join(shipped)}")


MAX_SCENARIO_BYTES = 1 << 20  # a scenario or sweep file is a few hundred bytes; refuse anything past 1 MiB


class _StrictLoader(yaml.SafeLoader):
    """YAML as scenarios need it: no duplicate keys (the last one would silently win) and no
    anchors or aliases (an alias bomb grows without bound)."""

    def compose_node(self, parent, index):  # noqa: ANN001  (PyYAML's signature)
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise yaml.YAMLError(f"aliases (*name) are not allowed, at line {mark.line + 1}")
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):  # noqa: ANN001
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.YAMLError(f"duplicate key {key!r} at line {key_node.start_mark.line + 1}")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def parse_yaml(text: str, where: str) -> Any:
    """``text`` as YAML (``_StrictLoader``); ScenarioError naming ``where`` and the line."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506  (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError(f"{where}: malformed YAML{at}: {getattr(exc, 'problem', None) or exc}") from None


def read_text_bounded(path: Path, limit: int = MAX_SCENARIO_BYTES) -> str:
    """A UTF-8 text file of at most ``limit`` bytes (never more is read: /dev/zero is refused too)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise ScenarioError(f"{path}: larger than {limit // 1024} KiB; a scenario is a short YAML text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start})") from None


def load_raw(path: Path) -> dict[str, Any]:
    """The scenario file's document (a fresh copy: callers may change it)."""
    return copy.deepcopy(_shared_raw(path))


def _shared_raw(path: Path) -> dict[str, Any]:
    """The scenario file's document, parsed once per version of the file (path, size, modification
    time): a sweep loads its base for every case. Shared: never change it (``apply_sets`` copies)."""
    stat = Path(path).stat()
    return _parsed_file(str(path), stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _parsed_file(path: str, size: int, mtime_ns: int) -> dict[str, Any]:
    data = parse_yaml(read_text_bounded(Path(path)), path)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a scenario must be a YAML mapping of keys to values")
    return data


@functools.lru_cache(maxsize=4096)
def _parsed_value(value: str, source: str) -> Any:
    return parse_yaml(value, source)


def apply_sets(raw: dict[str, Any], assignments: list[str]) -> dict[str, Any]:
    """``--set a.b=value`` overrides (value parsed as YAML: numbers, lists, strings); a number picks
    a list's entry (``road.events.0.x_m=30``)."""
    out = copy.deepcopy(raw)
    for item in assignments:
        if "=" not in item:
            raise ScenarioError(f"--set needs KEY=VALUE, got {item!r}")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        node = out
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):  # a list's entry by its index: road.events.0.x_m
                if not (part.isdigit() and int(part) < len(node)):
                    raise ScenarioError(f"--set {key}: {'.'.join(parts[:i])} has entries 0 to {len(node) - 1}, "
                                        f"got {part!r}")
                part = int(part)
            elif not isinstance(node, dict):
                raise ScenarioError(f"--set {key}: {parts[i - 1]!r} is not a mapping")
            if last:
                node[part] = copy.deepcopy(_parsed_value(value, f"--set {key}"))
            else:
                node = node.setdefault(part, {}) if isinstance(node, dict) else node[part]
    return out


def validate(raw: dict[str, Any], source: str = "scenario") -> ScenarioSpec:
    try:
        return ScenarioSpec.model_validate(raw)
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {_one_line(exc)}") from None


def _one_line(exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    if err["type"] == "extra_forbidden":
        parent = ScenarioSpec
        for part in err["loc"][:-1]:
            if isinstance(part, int):
                continue
            field = parent.model_fields.get(str(part))
            ann = field.annotation if field else None
            ann = getattr(ann, "__args__", [ann])[0] if ann is not None and not isinstance(ann, type) else ann
            parent = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else parent
        allowed = [f.alias or n for n, f in parent.model_fields.items()]
        key = str(err["loc"][-1])
        return f"unknown key {loc!r}{_suggest(key, allowed)}; allowed here: {', '.join(allowed)}"
    msg = err["msg"].removeprefix("Value error, ")
    found = err.get("input")
    shown = "" if isinstance(found, (dict, list)) or found is None else f" (got {found!r})"
    return f"field {loc!r}: {msg}{shown}" if loc else f"{msg}{shown}"


def load(name_or_path: str, sets: list[str] | None = None) -> tuple[ScenarioSpec, str]:
    """Validated scenario and its text (after ``--set``) from a path or shipped name."""
    path = resolve_path(name_or_path)
    raw = apply_sets(_shared_raw(path), sets or [])
    return _checked(raw, path), yaml.safe_dump(raw, sort_keys=False)


def load_spec(name_or_path: str, sets: list[str] | None = None) -> ScenarioSpec:
    """``load`` without the text (a sweep's cases: the YAML dump was a third of a case's set-up)."""
    path = resolve_path(name_or_path)
    return _checked(apply_sets(_shared_raw(path), sets or []), path)


def _checked(raw: dict, path: Path) -> ScenarioSpec:
    """The scenario validated and checked as ``load`` promises: fields, rates, CSV road, expect keys."""
    spec = validate(raw, str(path))
    check_rates(spec, str(path))
    if spec.road.csv and not Path(spec.road.csv).is_absolute():
        spec.road.csv = str((path.parent / spec.road.csv).resolve())
    if spec.road.type == "csv":
        try:
            xs, _ = read_profile_csv(spec.road.csv)  # refused now, before any run, if it is not a finite profile
        except RoadError as exc:
            raise ScenarioError(str(exc)) from None
        # Beyond its ends a profile holds its end heights: a run past them would ride a flat road
        # that nobody measured. (The rear axle's first wheelbase, before x = 0, stands on the first.)
        needed = run_distance_m(spec)
        if xs[0] > 0.0 or xs[-1] < needed * (1.0 - 1e-12):
            raise ScenarioError(f"road.csv: {spec.road.csv} covers x_m = {xs[0]:g}..{xs[-1]:g} m; the run needs "
                                f"0..{needed:g} m (road.speed_kmh × duration_s): give a longer profile, or shorten "
                                "duration_s or lower road.speed_kmh")
    check_expect_metrics(spec, str(path))
    return spec


def check_rates(spec: ScenarioSpec, source: str = "scenario") -> None:
    """The controller, logging and every EHA variant's drive rates must fit ``physics_dt_s``."""
    ehas = [build_variant(spec, name).eha for name in spec.variants if variant_kind(name) == "eha"]
    for eha in [None, *ehas]:  # None: the controller and log rates alone, for every variant
        try:
            sim_rates(spec.physics_dt_s, spec.controller_hz, spec.log_hz, eha)
        except ValueError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    try:
        log_samples(spec.duration_s, spec.physics_dt_s, spec.log_hz)
    except ValueError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    try:
        vehicle = build_vehicle(spec)
        check_tyre_step(spec.model, vehicle, spec.physics_dt_s)
        for eha in ehas:
            check_strut_friction_step(spec.model, vehicle, spec.physics_dt_s, eha)
        if spec.model != "quarter_car":
            body_inertia(spec.model, vehicle)
    except ValueError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


# -- building ---------------------------------------------------------------------------------------
def build_vehicle(spec: ScenarioSpec) -> VehicleParams:
    v = spec.vehicle
    values = v.model_dump()
    values["stroke_half_m"] = values.pop("stroke_mm") / 1000.0
    try:
        return VehicleParams(**values)
    except VehicleError as exc:
        raise ScenarioError(str(exc)) from None


def _event(e: _EventFields, kind: str, speed: float, duration: float):
    if kind == "bump":
        return Bump(e.x_m, e.height_mm / 1000, e.length_m, e.shape, e.ramp_m)
    if kind == "pothole":
        return Pothole(e.x_m, e.depth_mm / 1000, e.length_m)
    if kind == "step":
        return Step(e.x_m, e.height_mm / 1000, e.rise_m)
    sweep_t = e.sweep_duration_s or max(duration - e.x_m / speed, 1e-3)
    return Sweep(e.f_start_hz, e.f_end_hz, e.amplitude_mm / 1000, speed, e.x_m, sweep_t)


def build_road(spec: ScenarioSpec, length_m: float | None = None, track: str = "left") -> RoadProfile:
    """The road under one wheel track (``left``: the road of a one-track car; ``right``: the full
    car's other track, ``road.left_right`` to the left one), with the events on its side."""
    r = spec.road
    speed = r.speed_kmh * KMH
    comps: list = []
    try:
        if r.type == "iso8608":
            left = ISO8608(r.road_class, r.waviness, r.n_min_cycles_per_m, r.n_max_cycles_per_m, r.seed,
                           amplitudes=r.amplitudes)
            comps.append(left if track == "left" or r.left_right == "identical" else
                         RightTrack(left, r.left_right, spec.vehicle.track_width_m, r.coherence_length_m))
        elif r.type == "csv":
            columns = profile_columns(r.csv)
            comps.append(Measured(r.csv, columns[0] if track == "left" or len(columns) == 1 else columns[1]))
        elif r.type != "flat" and r.side in ("both", track):
            comps.append(_event(r, r.type, speed, spec.duration_s))
        comps += [_event(e, e.type, speed, spec.duration_s) for e in r.events if e.side in ("both", track)]
        wheelbase = spec.vehicle.wheelbase_m if spec.model != "quarter_car" else 0.0
        length = length_m if length_m is not None else run_distance_m(spec) + 5.0
        return RoadProfile(comps, -wheelbase - 5.0, length, fade_in_m=r.fade_in_m, envelope_m=r.envelope_m)
    except RoadError as exc:
        raise ScenarioError(str(exc)) from None


def two_tracks(spec: ScenarioSpec) -> bool:
    """Whether the full car's right wheels meet another road than its left ones."""
    r = spec.road
    if spec.model != "full_car":
        return False
    sided = any(side != "both" for _, side in r.sides())
    random = r.type == "iso8608" and r.left_right != "identical"
    measured = r.type == "csv" and len(profile_columns(r.csv)) == 2
    return sided or random or measured


def build_roads(spec: ScenarioSpec) -> tuple[RoadProfile, RoadProfile | None]:
    """The left track's road and the right track's (None where it is the same)."""
    return build_road(spec), build_road(spec, track="right") if two_tracks(spec) else None


def build_controller(spec: ScenarioSpec):
    c = spec.controller
    cls = CONTROLLERS[c.type]
    fields = {k: getattr(c, k) for k in cls.__dataclass_fields__ if k not in ("gain", "gain_matrix")}
    return cls(**fields)


def build_variant(spec: ScenarioSpec, name: str) -> Variant:
    if variant_kind(name) != "eha":
        return Variant(name, variant_kind(name))
    try:
        params = preset(name, **spec.eha)
        return Variant(name, "eha", dataclasses.replace(
            params, thermal=dataclasses.replace(params.thermal, derating=spec.derating),
            bus=BusParams(**spec.bus.model_dump())))
    except ParameterError as exc:
        raise ScenarioError(f"eha: {exc}") from None


def build_config(spec: ScenarioSpec, *, progress: bool = False,
                 roads: tuple[RoadProfile, RoadProfile | None] | None = None) -> SimConfig:
    """The simulation set-up of a scenario; ``roads`` reuses the (left, right) profiles already built
    for it (``build_roads``)."""
    road, road_right = build_roads(spec) if roads is None else roads
    return SimConfig(model=spec.model, vehicle=build_vehicle(spec), controller=build_controller(spec), road=road,
                     speed_m_s=spec.road.speed_kmh * KMH, duration_s=spec.duration_s, physics_dt=spec.physics_dt_s,
                     controller_hz=spec.controller_hz, log_hz=spec.log_hz, progress=progress,
                     impact_substeps=spec.impact_substeps, road_right=road_right,
                     seat_m=(spec.seat.x_m, spec.seat.y_m))


def check_expect_metrics(spec: ScenarioSpec, source: str = "scenario") -> None:
    """Each ``expect:`` entry must name a numeric metric that its variant (and ``below_variant``) reports."""
    for e in spec.expect:
        for variant in (e.variant, e.below_variant):
            if variant is None:
                continue
            allowed = metrics_of(spec, variant)
            if e.metric not in allowed:
                what = ("is text, not a number" if e.metric == "comfort_label" else
                        f"means nothing for {variant} (no electrical model)" if not priced(variant_kind(variant),
                                                                                            e.metric) else
                        f"is not reported for {variant}" if e.metric in metric_names(spec.model, True) else
                        f"is unknown{_suggest(e.metric, allowed)}")
                raise ScenarioError(f"{source}: expect: metric {e.metric!r} {what}; allowed for {variant}: "
                                    f"{', '.join(allowed)}")


def check_expectations(spec: ScenarioSpec, metrics: dict[str, dict[str, float]]) -> list[dict[str, Any]]:
    """Evaluate the ``expect:`` block; each entry comes back with its value and ``passed``."""
    out = []
    for e in spec.expect:
        entry: dict[str, Any] = e.model_dump(exclude_none=True)
        m = metrics[e.variant]
        if e.metric not in m:
            raise ScenarioError(f"expect: unknown metric {e.metric!r}{_suggest(e.metric, list(m))}; "
                                f"allowed: {', '.join(k for k, v in m.items() if isinstance(v, float))}")
        value = float(m[e.metric])
        ok = math.isfinite(value)
        reasons = []
        if e.max is not None and not value <= e.max:
            ok = False
            reasons.append(f"{value:.4g} > max {e.max:.4g}")
        if e.min is not None and not value >= e.min:
            ok = False
            reasons.append(f"{value:.4g} < min {e.min:.4g}")
        if e.below_variant is not None:
            other = float(metrics[e.below_variant][e.metric])
            # by_pct of its magnitude: below a negative figure (a net regeneration) is further from zero
            bound = other * (1 - e.by_pct / 100.0) if other >= 0 else other * (1 + e.by_pct / 100.0)
            entry["bound"] = bound
            if not value <= bound:
                ok = False
                reasons.append(f"{value:.4g} not below {e.below_variant}'s {other:.4g} by {e.by_pct:g} % "
                               f"(bound {bound:.4g})")
        entry["value"] = value
        entry["passed"] = ok
        limits = ", ".join(b for b in (f"max {e.max:.4g}" if e.max is not None else "",
                                       f"min {e.min:.4g}" if e.min is not None else "") if b)
        below = (f"below {e.below_variant}'s {other:.4g} by {e.by_pct:g} % (bound {bound:.4g})"
                 if e.below_variant is not None else "")
        shown = f"{value:.4g} " + ", ".join(b for b in (f"within {limits}" if limits else "", below) if b)
        entry["message"] = f"{e.variant} {e.metric}: " + ("; ".join(reasons) if reasons else shown)
        out.append(entry)
    return out
