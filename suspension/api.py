"""The Python face of the simulator: load a scenario, run a variant or compare them, read named
results. A thin layer over ``scenario`` and ``sim`` (nothing is computed here twice).

    import suspension
    sc = suspension.load_scenario("iso8608_c_72kmh", {"duration_s": 20})
    runs = suspension.compare(sc, ["passive", "improved"])
    runs["improved"].metrics["body_accel_wk_rms"]

Trace names are the recording's entity paths under ``/variants/<name>/`` (``comfort/body_accel``,
``eha/current``, …; SI units); on the half car each corner's carry ``_front`` / ``_rear``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from . import scenario as _scenario
from .provenance import versions
from .recording import VEHICLE_SERIES
from .signals import SUFFIXES


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: ``spec`` (the schema object), ``text`` (its YAML after the overrides),
    the file it came from and the overrides (``--set`` form) applied to it."""

    spec: _scenario.ScenarioSpec
    text: str
    source: str
    sets: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def variants(self) -> list[str]:
        return list(self.spec.variants)


@dataclass(frozen=True)
class RunInfo:
    """How a run was computed."""

    engine: str  # "compiled" or "python"
    eha_substeps: int  # EHA steps per physics step (5 at the 1 ms multirate step)
    physics_dt_s: float
    duration_s: float
    versions: Mapping[str, str]  # suspension, source (its fingerprint), mujoco, numpy, python
    details: Mapping[str, Any] = field(default_factory=dict)  # every other fact of the run (energy terms, …)


@dataclass(frozen=True)
class Result:
    """One variant's run: metrics (floats; see the README's glossary), the comfort label, and with
    ``traces=True`` the time (s) and traces (name → array, SI) at the scenario's ``log_hz``."""

    variant: str
    metrics: Mapping[str, float]
    comfort_label: str
    time: np.ndarray
    traces: Mapping[str, np.ndarray]
    scenario: Scenario
    info: RunInfo

    def to_pandas(self):
        """The traces as a DataFrame indexed by ``time_s`` (needs pandas: ``pip install pandas``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Result.to_pandas needs pandas: pip install pandas") from None
        return pd.DataFrame(dict(self.traces), index=pd.Index(self.time, name="time_s"))


def load_scenario(name_or_path: str, sets: Mapping[str, Any] | list[str] | None = None) -> Scenario:
    """A shipped scenario (its stem, e.g. ``"iso8608_c_72kmh"``) or a YAML path, with ``--set``-style
    overrides: ``{"duration_s": 20, "road.seed": 3}`` or ``["duration_s=20"]``. Bad input raises
    ``ScenarioError`` naming the field."""
    if isinstance(sets, Mapping):
        import json

        sets = [f"{key}={json.dumps(value)}" for key, value in sets.items()]
    elif isinstance(sets, str) or not (sets is None or isinstance(sets, (list, tuple))):
        # A lone "duration_s=20" would otherwise be read as one override per character.
        raise _scenario.ScenarioError(f"sets: a mapping of key to value or a list of 'KEY=VALUE' strings is needed, "
                                      f"got {type(sets).__name__} {sets!r}")
    sets = list(sets or [])
    spec, text = _scenario.load(name_or_path, sets)
    return Scenario(spec, text, str(_scenario.resolve_path(name_or_path)), tuple(sets))


def trace_names(signals: Mapping[str, np.ndarray]) -> dict[str, str]:
    """Signal name (``sim``) → trace name (the recording's entity path) for the signals present."""
    model = next((m for m, c in SUFFIXES.items() if c[0] and "suspension_travel" + c[0] in signals), "quarter_car")
    out = {}
    for signal, entity, _, _ in VEHICLE_SERIES:
        # A corner signal on a car of several corners: its corners only (not the log's worst-corner aggregate).
        corners = SUFFIXES[model] if "{c}" in signal else ("",)
        for corner in corners:
            if signal.format(c=corner) in signals:
                out[signal.format(c=corner)] = entity.format(c=corner)
    out["body_accel_wk"] = "comfort/body_accel_wk"
    return {k: v for k, v in out.items() if k in signals}


def simulate(scenario: Scenario | str, variant: str = "improved", *, duration_s: float | None = None,
             traces: bool = True) -> Result:
    """Run one variant of ``scenario`` (a ``Scenario`` or what ``load_scenario`` takes)."""
    from .sim import simulate as _simulate

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if duration_s is not None:
        scenario = load_scenario(scenario.source, [*scenario.sets, f"duration_s={duration_s!r}"])
    spec = scenario.spec
    if variant not in _scenario.variant_names():
        raise _scenario.ScenarioError(f"unknown variant {variant!r}; allowed: {', '.join(_scenario.variant_names())}")
    if variant not in spec.variants:
        _scenario.check_rates(spec.model_copy(update={"variants": [variant]}), scenario.source)
    roads = _scenario.build_roads(spec)  # the run's, and the notes' (a road off level at the start)
    cfg = _scenario.build_config(spec, roads=roads)
    run = _simulate(cfg, _scenario.build_variant(spec, variant), keep_traces=traces)
    alone = spec.model_copy(update={"variants": [variant]})
    for note in (_scenario.result_notes(spec, {variant: run.metrics})
                 + _scenario.notes(scenario.source, list(scenario.sets), alone, roads=roads)):
        warnings.warn(note, UserWarning, stacklevel=2)
    metrics = {k: v for k, v in run.metrics.items() if isinstance(v, float)}
    names = trace_names(run.signals)
    info = RunInfo(engine=run.info["engine"], eha_substeps=int(run.info["eha_substeps"]),
                   physics_dt_s=float(run.info["physics_dt_s"]), duration_s=float(run.info["duration_s"]),
                   versions=versions(), details={k: v for k, v in run.info.items()
                                                 if k not in ("engine", "eha_substeps", "physics_dt_s", "duration_s")})
    return Result(variant=variant, metrics=metrics, comfort_label=str(run.metrics["comfort_label"]), time=run.time,
                  traces={names[k]: v for k, v in run.signals.items() if k in names}, scenario=scenario, info=info)


def compare(scenario: Scenario | str, variants: list[str] | None = None, **same) -> dict[str, Result]:
    """Every variant (default: the scenario's) on the same road; ``same``: ``simulate``'s keywords."""
    if variants is not None and (isinstance(variants, str) or not isinstance(variants, (list, tuple)) or not variants):
        # A lone "improved" would otherwise be read as the variants "i", "m", …, and [] as every variant.
        raise _scenario.ScenarioError(f"variants: a non-empty list of variant names (or None for the scenario's) is "
                                      f"needed, got {variants!r}; allowed: {', '.join(_scenario.variant_names())}")
    if variants is not None and (twice := _scenario.listed_twice(list(variants))) is not None:
        raise _scenario.ScenarioError(f"variants: {twice!r} is listed twice; list each variant once")
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    return {v: simulate(scenario, v, **same) for v in (variants if variants is not None else scenario.variants)}
