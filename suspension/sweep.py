"""Design-space sweeps over scenario fields, on local threads or a Dask cluster, resumable.

A sweep file (``roads/sweeps/*.yaml``) names a base scenario, fixed overrides and axes of dotted
scenario paths. Cases × variants that share model, physics step, duration, log rate and impact
sub-steps (``sim.fleet_key``) are grouped into batches; a batch is one task and runs as one fleet
of cars in lockstep (``sim.simulate_fleet``), each car's metrics those of its run alone. Locally
the batches run on worker threads of this process, which run the compiled loop without the GIL
(warm: no process start, no second numba import, no Dask), a simulated second of one fleet at a
time and the fleets in turn (``interleave``), so that all of them end together; ``--dask`` sends
each batch as one task to a ``dask.distributed`` scheduler. Each finished row is written
at once to ``RESULTS.parquet.parts/`` and the Parquet file is rebuilt from those parts as the
sweep runs, so an interrupted sweep keeps every finished batch and a rerun computes only the
missing cases; a batch lost with its worker loses only its own cases.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import scenario as sc
from .metrics import priced
from .provenance import code_identity


class SweepError(ValueError):
    """Bad sweep input; one line naming the field."""


MAX_CASES = 100_000  # cases per sweep: each is a row, a part file and a task


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Linspace(_Strict):
    linspace: tuple[float, float, int]

    @field_validator("linspace")
    @classmethod
    def _count(cls, v):
        if not 1 <= v[2] <= MAX_CASES:
            raise ValueError(f"linspace needs [start, stop, count] with 1 <= count <= {MAX_CASES}, got count {v[2]}")
        return v


class Bounds(_Strict):
    range: tuple[float, float]

    @field_validator("range")
    @classmethod
    def _order(cls, v):
        if not v[0] < v[1]:
            raise ValueError(f"range needs [low, high] with low < high, got {list(v)}")
        return v


class RandomSample(_Strict):
    random: int = Field(gt=0, le=MAX_CASES)
    seed: int = Field(0, ge=0)


class LHSSample(_Strict):
    lhs: int = Field(gt=0, le=MAX_CASES)
    seed: int = Field(0, ge=0)


AxisValues = Union[list[Any], Linspace, Bounds]


def _axis(path: str, values: Any) -> AxisValues:
    """One axis: a list of numbers or of strings (one kind), {linspace: [a, b, n]} or {range: [lo, hi]}."""
    for key, model in (("linspace", Linspace), ("range", Bounds)):
        if isinstance(values, dict) and set(values) == {key}:
            try:
                return model.model_validate(values)
            except ValidationError as exc:
                reason = exc.errors()[0]["msg"].removeprefix("Value error, ")
                raise ValueError(f"axes.{path}.{key}: {reason}") from None
    if not isinstance(values, list):
        raise ValueError(f"axes.{path}: give a list of values, {{linspace: [start, stop, count]}} or "
                         f"{{range: [low, high]}}, got {values!r}")
    if not values:
        raise ValueError(f"axes.{path}: the list of values is empty")
    numbers = [isinstance(v, (int, float)) and not isinstance(v, bool) for v in values]
    if not (all(numbers) or all(isinstance(v, str) for v in values)):
        raise ValueError(f"axes.{path}: the values must be all numbers or all strings, got {values!r}")
    if all(numbers) and not all(math.isfinite(v) for v in values):
        raise ValueError(f"axes.{path}: every value must be a finite number, got {values!r}")
    twice = sc.listed_twice(values)
    if twice is not None:  # the same case twice: one row (rows are identified by their content)
        raise ValueError(f"axes.{path}: {twice!r} is listed twice; list each value once")
    return values


class SweepSpec(_Strict):
    base: str
    variants: list[str] | None = None
    set: dict[str, Any] = {}
    axes: dict[str, AxisValues]
    sample: Literal["grid"] | RandomSample | LHSSample = "grid"

    @field_validator("sample", mode="before")
    @classmethod
    def _sample(cls, value: Any) -> Any:
        if value == "grid":
            return value
        for key, model in (("random", RandomSample), ("lhs", LHSSample)):
            if isinstance(value, dict) and key in value:
                try:
                    return model.model_validate(value)
                except ValidationError as exc:
                    err = exc.errors()[0]
                    where = ".".join(str(p) for p in err["loc"])
                    raise ValueError(f"sample.{where}: {err['msg']}") from None
        raise ValueError(f"sample: give grid, {{random: N, seed: S}} or {{lhs: N, seed: S}}, got {value!r}")

    @field_validator("axes", mode="before")
    @classmethod
    def _axes(cls, value: Any) -> Any:
        if not isinstance(value, dict):
            raise ValueError("axes: a mapping of dotted scenario paths to values")
        return {str(path): _axis(str(path), values) for path, values in value.items()}

    @model_validator(mode="after")
    def _check(self) -> "SweepSpec":
        if not self.axes:
            raise ValueError("axes: at least one axis is needed")
        if self.sample == "grid":
            size = math.prod(len(_grid(v)) if not isinstance(v, Bounds) else 1 for v in self.axes.values())
            if size > MAX_CASES:
                raise ValueError(f"the grid has {size:,} cases; at most {MAX_CASES:,} are allowed")
        for path, values in self.axes.items():
            if isinstance(values, Bounds) and self.sample == "grid":
                raise ValueError(f"axes.{path}: a range needs sample: {{random: N}} or {{lhs: N}}; "
                                 "use a list or linspace for a grid")
        return self


def load_sweep(path: str | Path, sets: list[str] | None = None) -> tuple[SweepSpec, Path]:
    """The validated sweep and its base scenario's path; ``sets`` (``KEY=VALUE``) join its ``set:``."""
    path = Path(path)
    if not path.is_file():
        shipped = ", ".join(sorted(p.stem for p in (sc.scenario_dir() / "sweeps").glob("*.yaml")))
        raise SweepError(f"sweep file {path} not found; give a path or one of {shipped}")
    try:
        raw = sc.load_raw(path)
        if sets:
            fixed = raw.get("set") if isinstance(raw.get("set"), dict) else {}
            raw = {**raw, "set": {**fixed, **{k.strip(): v for k, v in
                                              (_split_set(item) for item in sets)}}}
    except sc.ScenarioError as exc:
        raise SweepError(str(exc)) from None
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"] if not str(p).startswith("function-"))
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = f"unknown key; allowed: {', '.join(SweepSpec.model_fields)}"
        raise SweepError(f"{path}: field {loc!r}: {msg}") from None
    for axis in spec.axes:
        fixed = _set_by(spec.set, axis)
        if fixed is not None:
            raise SweepError(f"{path}: set: {fixed} is also set by the axis {axis}, whose values every case "
                             f"takes; drop it from set: (or --set)")
    base = (path.parent / spec.base).resolve()
    if not base.is_file():  # a shipped scenario's stem
        try:
            base = sc.resolve_path(spec.base).resolve()
        except sc.ScenarioError as exc:
            raise SweepError(f"{path}: base: {exc}") from None
    # Validate the base and every value of every axis now (the others at their first value).
    first = {k: _first_value(v) for k, v in spec.axes.items()}
    probes = [(None, first)] + [(axis, {**first, axis: value}) for axis, values in spec.axes.items()
                                for value in _probe_values(values)[1:]]
    probed = []
    for axis, probe in probes:
        try:
            probed.append((axis, sc.load_spec(str(base), _assignments({**spec.set, **probe}))))
        except sc.ScenarioError as exc:
            raise SweepError(f"{path}: {exc}") from None
    for v in spec.variants or []:
        if v not in sc.variant_names():
            raise SweepError(f"{path}: unknown variant {v!r}; allowed: {', '.join(sc.variant_names())}")
    twice = sc.listed_twice(spec.variants or [])
    if twice is not None:
        raise SweepError(f"{path}: variants: {twice!r} is listed twice; list each variant once")
    # An axis that none of the variants reads (an EHA parameter swept on the passive car) would give
    # rows that differ only in their labels.
    start = probed[0][1]
    variants = spec.variants or start.variants
    physics = set(sc.NOT_PHYSICS)
    start_dump = start.model_dump(exclude=physics)
    for axis in spec.axes:
        others = [s for a, s in probed if a == axis]
        if others and all(s.model_dump(exclude=physics) == start_dump for s in others):
            raise SweepError(f"{path}: axes.{axis}: its values give one and the same scenario "
                             f"({', '.join(map(str, _probe_values(spec.axes[axis])))}); give values that differ")
        readers = {v for s in others for v in sc.variants_reading(start, s)}
        if others and not readers & set(variants):
            raise SweepError(f"{path}: axes.{axis}: not read by the sweep's variants ({', '.join(variants)}), so its "
                             f"rows would differ only in their labels"
                             f"{sc.reader_hint([v for v in sc.variant_names() if v in readers])}")
    return spec, base


def _set_by(fixed: dict[str, Any], axis: str) -> str | None:
    """The first leaf path of the overrides ``fixed`` that the axis ``axis`` writes over, or None:
    cases apply their axes after their fixed overrides, so that value would be dropped."""
    return next((f for f in _leaf_paths(fixed) if f == axis or f.startswith(axis + ".")), None)


def _leaf_paths(mapping: dict[str, Any], prefix: str = "") -> list[str]:
    """The dotted paths of a nested mapping's leaves: {"road": {"seed": 1}, "a.b": 2} → road.seed, a.b."""
    out = []
    for key, value in mapping.items():
        here = f"{prefix}{str(key).strip()}"
        out += _leaf_paths(value, here + ".") if isinstance(value, dict) and value else [here]
    return out


def _split_set(item: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with the value parsed as YAML, as ``--set`` does for scenarios."""
    if "=" not in item:
        raise sc.ScenarioError(f"--set needs KEY=VALUE, got {item!r}")
    key, value = item.split("=", 1)
    return key, sc.parse_yaml(value, f"--set {key}")


def _probe_values(values: AxisValues) -> list[Any]:
    """The values that validate an axis: every listed one, or the two ends."""
    if isinstance(values, Linspace):
        return [values.linspace[0], values.linspace[1]]
    if isinstance(values, Bounds):
        return list(values.range)
    return list(values)


def _first_value(values: AxisValues) -> Any:
    if isinstance(values, Linspace):
        return values.linspace[0]
    if isinstance(values, Bounds):
        return values.range[0]
    return values[0]


def _assignments(case: dict[str, Any]) -> list[str]:
    return [f"{k}={json.dumps(v)}" for k, v in case.items()]


def expand_cases(spec: SweepSpec) -> list[dict[str, Any]]:
    """Every case as {dotted path: value}, in a stable order."""
    names = list(spec.axes)
    if spec.sample == "grid":
        grids = [_grid(spec.axes[n]) for n in names]
        return [dict(zip(names, combo)) for combo in itertools.product(*grids)]
    n = spec.sample.random if isinstance(spec.sample, RandomSample) else spec.sample.lhs
    rng = np.random.default_rng(spec.sample.seed)
    if isinstance(spec.sample, RandomSample):
        unit = rng.random((n, len(names)))
    else:  # Latin hypercube: one point per stratum in every dimension
        unit = (np.argsort(rng.random((len(names), n)), axis=1).T + rng.random((n, len(names)))) / n
    cases = []
    for row in unit:
        case = {}
        for name, u in zip(names, row):
            values = spec.axes[name]
            if isinstance(values, Bounds):
                lo, hi = values.range
                case[name] = float(lo + u * (hi - lo))
            else:
                grid = _grid(values)
                case[name] = grid[min(int(u * len(grid)), len(grid) - 1)]
        cases.append(case)
    return cases


def _grid(values: AxisValues) -> list[Any]:
    if isinstance(values, Linspace):
        a, b, n = values.linspace
        return [float(v) for v in np.linspace(a, b, int(n))]
    if isinstance(values, Bounds):
        raise SweepError("a range axis needs random or lhs sampling")
    return list(values)


def case_id(resolved: str, variant: str) -> str:
    """A row's identity: the content of the fully resolved case (the scenario after every override,
    and a CSV road's bytes), the variant, and what computes it: the package version, its source's
    fingerprint and MuJoCo's version (``provenance.code_identity``). Same content and code, same row."""
    from . import __version__

    text = json.dumps({"scenario": resolved, "variant": variant, "version": __version__, "code": code_identity()},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def resolve_case(base_raw: dict[str, Any], assignments: list[str]) -> str:
    """The case's scenario after its overrides, validated, as canonical JSON; an invalid case's
    identity is its overrides (it becomes an error row)."""
    try:
        spec = sc.validate(sc.apply_sets(base_raw, assignments))
    except sc.ScenarioError:
        return json.dumps({"invalid": assignments})
    resolved = spec.model_dump(mode="json", by_alias=True)
    if spec.road.csv:
        try:
            resolved["road"]["csv_sha256"] = hashlib.sha256(Path(spec.road.csv).read_bytes()).hexdigest()
        except OSError:
            pass
    return json.dumps(resolved, sort_keys=True)


# -- one case (runs on a worker) -------------------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _roads(road_json: str, model: str, duration_s: float, wheelbase_m: float, track_width_m: float):
    """Roads are reused within a worker: cases that differ only in the actuator share them."""
    spec = sc.ScenarioSpec.model_validate({"name": "road", "model": model, "duration_s": duration_s,
                                           "vehicle": {"wheelbase_m": wheelbase_m, "track_width_m": track_width_m},
                                           "road": json.loads(road_json)})
    return sc.build_roads(spec)


def run_case(base: str, assignments: list[str], variant: str) -> dict[str, Any]:
    """Run one case of one variant; errors come back as data, never as exceptions."""
    from .sim import simulate

    t0 = time.perf_counter()
    try:
        res = simulate(*_case_inputs(base, assignments, variant), keep_traces=False)
        metrics = {k: v for k, v in res.metrics.items() if isinstance(v, float)}
        return {"status": "ok", "error": "", "wall_s": time.perf_counter() - t0, **metrics}
    except Exception as exc:  # a failed case is a result too
        return _error_row(exc, time.perf_counter() - t0)


def _case_inputs(base: str, assignments: list[str], variant: str):
    """The run inputs of one case: its config and variant (raises what the case's faults raise).
    Only the case's variant is built and checked: a row does not fail for a variant it does not run."""
    spec = sc.load_spec(base, [*assignments, f"variants=[{variant}]", "expect=[]"])
    roads = _roads(json.dumps(spec.road.model_dump(by_alias=True), sort_keys=True), spec.model, spec.duration_s,
                   spec.vehicle.wheelbase_m, spec.vehicle.track_width_m)
    return sc.build_config(spec, roads=roads), sc.build_variant(spec, variant)


def run_batch(base: str, cases: list[tuple[list[str], str]]) -> list[dict[str, Any]]:
    """Run cases (assignments, variant) of one fleet key as one fleet; a result per case, as
    ``run_case`` gives. A case that cannot be built is an error row; if the fleet fails (a car
    diverges), every case runs alone, so each gets its own row or its own error."""
    from .sim import run_to_end

    return run_to_end(batch_chunks(base, cases))


def batch_chunks(base: str, cases: list[tuple[list[str], str]]):
    """``run_batch`` as a generator that yields after each chunk of its fleet (``sim.fleet_chunks``)
    the fraction of the fleet's run done, and returns the results. A row's ``wall_s`` is the time
    spent in this batch (between its yields) over its cases, not the time it waited while other
    batches ran."""
    from .sim import fleet_chunks

    busy, t0 = 0.0, time.perf_counter()
    built, results = [], [None] * len(cases)
    for k, (assignments, variant) in enumerate(cases):
        try:
            built.append((k, *_case_inputs(base, assignments, variant)))
        except Exception as exc:
            results[k] = _error_row(exc, 0.0)
    if built:
        chunks = fleet_chunks([c for _, c, _ in built], [v for _, _, v in built])
        while True:
            try:
                fraction = next(chunks)
            except StopIteration as done:
                runs = done.value
                break
            except Exception:
                runs = None
                break
            busy += time.perf_counter() - t0
            yield fraction
            t0 = time.perf_counter()
        wall = (busy + time.perf_counter() - t0) / len(built)
        for i, (k, _, _) in enumerate(built):
            if runs is None:
                results[k] = run_case(base, *cases[k])
            else:
                metrics = {key: v for key, v in runs[i].metrics.items() if isinstance(v, float)}
                results[k] = {"status": "ok", "error": "", "wall_s": wall, **metrics}
    return results


def _run_batch_signed(base: str, cases: list[tuple[list[str], str]]) -> tuple[str, list[dict[str, Any]]]:
    """``run_batch`` on a worker, with the identity of the code that ran it (``code_identity``): a
    Dask worker may run another install, or another MuJoCo, than the process that names the rows."""
    return code_identity(), run_batch(base, cases)


def _error_row(exc: Exception, wall_s: float) -> dict[str, Any]:
    return {"status": "error", "error": f"{type(exc).__name__}: {exc}".splitlines()[0], "wall_s": wall_s}


def fleet_group(resolved: str) -> str:
    """The batch group of a resolved case (``sim.fleet_key``'s fields), or "" for an invalid one."""
    doc = json.loads(resolved)
    if "invalid" in doc:
        return ""
    return json.dumps([doc.get(k) for k in ("model", "physics_dt_s", "duration_s", "log_hz", "impact_substeps")])


def batches(tasks: list[tuple], batch_size: int | None, workers: int, extra: int = 0) -> list[list[tuple]]:
    """``tasks`` (case id, index, case, variant, group) cut into batches of one group each: at most
    ``batch_size`` tasks, or by default each group in ``workers + extra`` even batches where that
    leaves MIN_SHARED_FLEET cars a fleet (fewer, down to one a worker, where it does not), at most
    MAX_BATCH cars each. Invalid cases run one by one."""
    groups: dict[str, list[tuple]] = {}
    for t in tasks:
        groups.setdefault(t[4], []).append(t)
    out = []
    for group, members in groups.items():
        fleets = max(workers, 1) + extra
        while fleets > max(workers, 1) and len(members) < MIN_SHARED_FLEET * fleets:
            fleets -= 1
        size = 1 if not group else batch_size or min(MAX_BATCH, max(1, math.ceil(len(members) / fleets)))
        out += [members[i:i + size] for i in range(0, len(members), size)]
    return out


def _batch_cases(spec: SweepSpec, batch: list[tuple]) -> list[tuple[list[str], str]]:
    """A batch's cases as ``run_batch`` takes them: (assignments, variant)."""
    return [(_assignments({**spec.set, **case}), v) for _, _, case, v, _ in batch]


def _outcome(future) -> tuple[str, list[dict[str, Any]]] | BaseException:
    """A Dask batch's (code identity, results), or the exception of the worker lost under it."""
    try:
        return future.result()
    except Exception as exc:
        return exc


MAX_BATCH = 256  # cars per fleet at most by default: 256 cost the same per car-step as 128 (below)
# Local threads take the fleets in turn (``interleave``), a simulated second at a time, so a thread
# that a slowed core holds back hands its share of chunks to the others: that needs a fleet more
# than there are threads. More fleets than that would cost more than they balance: a group cut
# into 86-car fleets costs 2 % more than into 128-car ones, into 64-car ones 4.5 % (the 256 cases
# of ``throughput_256`` × 5 s at the 0.2 ms step, one thread pinned to one core, 6–8 rounds in
# turn). A group is cut so only where each fleet keeps MIN_SHARED_FLEET cars.
EXTRA_LOCAL_FLEETS = 1
MIN_SHARED_FLEET = 32


# -- the sweep -------------------------------------------------------------------------------------------
def parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


MANIFEST = "sweep.manifest"  # in the parts folder (JSON): which sweep the folder belongs to


def done_rows(out: Path) -> dict[str, dict[str, Any]]:
    """The rows on disk. A part that is not a row of its own name (cut short by a crash, emptied,
    overwritten) is ignored: that case runs again and its part is replaced."""
    rows = {}
    d = parts_dir(out)
    if d.is_dir():
        for f in d.glob("*.json"):
            try:
                row = json.loads(f.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if isinstance(row, dict) and row.get("case_id") == f.stem and row.get("status") in ("ok", "error"):
                rows[row["case_id"]] = row
    return rows


def _claim_folder(out: Path, sweep_id: str, source: str, fresh: bool) -> None:
    """One results folder belongs to one sweep: refuse another sweep's, unless ``fresh``."""
    d = parts_dir(out)
    manifest = d / MANIFEST
    if d.exists() and not d.is_dir():
        raise SweepError(f"--out {out}: {d} exists and is not a folder")
    owner = None
    if manifest.is_file():
        try:
            owner = json.loads(manifest.read_text(encoding="utf-8")).get("sweep_id")
        except (OSError, ValueError, AttributeError):
            owner = "unreadable"
    elif d.is_dir() and any(d.glob("*.json")):
        owner = "unknown"  # parts without a manifest: from an older version or another tool
    if owner is not None and owner != sweep_id:
        if not fresh:
            raise SweepError(f"--out {out}: its results belong to another sweep (or another version of this one); "
                             f"use another --out, or --fresh to delete them and start again")
        for f in d.iterdir():
            if f.is_file():
                f.unlink()
        out.unlink(missing_ok=True)
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / f".{MANIFEST}.tmp"
    tmp.write_text(json.dumps({"sweep_id": sweep_id, "sweep": source}))
    os.replace(tmp, manifest)


def _write_part(out: Path, row: dict[str, Any]) -> None:
    d = parts_dir(out)
    tmp = d / f".{row['case_id']}.tmp"
    tmp.write_text(json.dumps(row))
    os.replace(tmp, d / f"{row['case_id']}.json")


def write_table(out: Path, rows: list[dict[str, Any]]) -> None:
    """All rows, sorted by case and variant, as one Parquet file (atomic rename)."""
    from .tables import write_rows

    write_rows(out, sorted(rows, key=lambda r: (r["case_index"], r["variant"])))


def read_table(path: str | Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path).to_pylist()
    except (OSError, ValueError) as exc:
        raise SweepError(f"cannot read results {path}: {exc}") from None


def run_sweep(sweep_path: str | Path, out: str | Path, *, workers: int | None = None, dask_address: str | None = None,
              progress: bool = True, log=print, fresh: bool = False, sets: list[str] | None = None,
              batch_size: int | None = None) -> list[dict[str, Any]]:
    """Run (or finish) a sweep; returns every row. Rows already on disk are not recomputed; a
    results folder of another sweep is refused unless ``fresh``. ``sets``: ``--set`` overrides
    added to the file's ``set:``. ``batch_size``: cars per fleet (default: see ``batches``); the
    rows do not depend on it, nor on ``workers``."""
    if batch_size is not None and not (isinstance(batch_size, int) and batch_size >= 1):
        raise SweepError(f"--batch-size must be an integer >= 1, got {batch_size!r}")
    spec, base = load_sweep(sweep_path, sets or [])
    out = Path(out)
    if out.is_dir():
        raise SweepError(f"--out {out}: is a folder; give a file path such as results.parquet")
    base_spec = sc.load_spec(str(base), _assignments(spec.set))
    base_raw = sc.load_raw(base)
    variants = spec.variants or base_spec.variants
    cases = expand_cases(spec)
    tasks, seen = [], set()
    for index, case in enumerate(cases):
        resolved = resolve_case(base_raw, _assignments({**spec.set, **case}))
        for v in variants:
            cid = case_id(resolved, v)
            if cid not in seen:  # random picks from a list axis can draw a case twice: one run, one row
                seen.add(cid)
                tasks.append((cid, index, case, v, fleet_group(resolved)))
    repeated = len(cases) * len(variants) - len(tasks)
    sweep_id = hashlib.sha256("".join(sorted(t[0] for t in tasks)).encode()).hexdigest()[:20]
    out.parent.mkdir(parents=True, exist_ok=True)
    _claim_folder(out, sweep_id, str(Path(sweep_path).resolve()), fresh)
    rows = done_rows(out)
    todo = [t for t in tasks if t[0] not in rows]
    log(f"sweep {Path(sweep_path).name}: {len(cases)} cases × {len(variants)} variants = "
        f"{len(cases) * len(variants)} runs"
        f"{f' ({repeated} the same as an earlier one: {len(tasks)} distinct, a row each)' if repeated else ''}; "
        f"{len(tasks) - len(todo)} on disk, {len(todo)} to run")
    if todo:
        n = workers or os.cpu_count() or 1
        client = runner = None
        here = code_identity()
        try:
            if dask_address:
                from dask.distributed import as_completed

                client = _connect(dask_address)
                n = max(1, len(client.scheduler_info().get("workers", {})))
                todo_batches = batches(todo, batch_size, n)
                futures = {client.submit(_run_batch_signed, str(base), _batch_cases(spec, batch),
                                         key=f"batch-{batch[0][0]}-{len(batch)}", pure=False): i
                           for i, batch in enumerate(todo_batches)}
                finished = ((futures[fut], _outcome(fut)) for fut in as_completed(futures))
                counted = Progress(_bar(progress, len(todo)), [len(b) for b in todo_batches])
            else:
                # Threads of this process: the compiled loop releases the GIL, the code is already warm,
                # and nothing starts (no cluster, no worker processes, no second numba import). The
                # fleets advance a simulated second at a time in turn, one more of them than threads.
                from .interleave import Interleaved

                todo_batches = batches(todo, batch_size, n, EXTRA_LOCAL_FLEETS)
                counted = Progress(_bar(progress, len(todo)), [len(b) for b in todo_batches])
                runner = Interleaved([(i, functools.partial(batch_chunks, str(base), _batch_cases(spec, batch)))
                                      for i, batch in enumerate(todo_batches)],
                                     threads=n, live=n + EXTRA_LOCAL_FLEETS, on_chunk=counted.chunk)
                finished = ((i, value if isinstance(value, BaseException) else (here, value)) for i, value in runner)
            last_write = time.monotonic()
            lost = 0
            for k, outcome in finished:
                batch = todo_batches[k]
                if isinstance(outcome, BaseException):  # the worker died under this batch: not the cases' fault
                    lost += len(batch)
                    continue
                source, results = outcome
                if source != here:  # its rows would carry this code's identity: none is kept
                    raise SweepError(f"a worker runs other code than this process ({source}; here {here}): "
                                     "install the same suspension and mujoco on the cluster's workers as here")
                for (cid, index, case, v, _), result in zip(batch, results):
                    row = {"case_id": cid, "case_index": index, "variant": v, **case, **result}
                    _write_part(out, row)
                    rows[cid] = row
                counted.done(k)
                if time.monotonic() - last_write > 2.0:
                    write_table(out, list(rows.values()))
                    last_write = time.monotonic()
            if counted.bar is not None:
                counted.bar.close()
            if lost:
                log(f"{lost} runs were lost with their workers; run the same command again to compute them")
        finally:
            if rows:
                write_table(out, list(rows.values()))
            if client is not None:
                client.close()
            if runner is not None:  # Ctrl-C: the threads stop after their chunks; unfinished batches are dropped
                runner.stop()
    else:
        write_table(out, list(rows.values()))
    final = [rows[t[0]] for t in tasks if t[0] in rows]
    failed = sum(r["status"] != "ok" for r in final)
    log(f"wrote {out}: {len(final)} rows, {failed} failed")
    return final


DASK_CONNECT_TIMEOUT_S = 10.0


def _connect(address: str):
    """A client of the scheduler at ``address``, or SweepError naming it within the timeout."""
    from dask.distributed import Client

    try:
        return Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
    except Exception as exc:  # noqa: BLE001  (dask raises OSError, TimeoutError, ValueError, …)
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SweepError(f"--dask {address}: cannot reach a Dask scheduler there within "
                         f"{DASK_CONNECT_TIMEOUT_S:g} s ({reason})") from None


class Progress:
    """A sweep's progress bar (or None), counted in runs: a batch's runs as its fleet's run goes, a
    fraction at each chunk (``chunk``, called from the worker threads), the rest when it ends
    (``done``)."""

    def __init__(self, bar, sizes: list[int]) -> None:
        self.bar, self.sizes = bar, sizes
        self.counted = [0.0] * len(sizes)  # runs counted so far of each batch
        self._lock = threading.Lock()

    def chunk(self, index: int, fraction: float) -> None:
        self._count(index, self.sizes[index] * fraction)

    def done(self, index: int) -> None:
        self._count(index, float(self.sizes[index]))

    def _count(self, index: int, runs: float) -> None:
        with self._lock:
            self.counted[index] = runs
            if self.bar is not None:  # the sum, not increments: it ends at the runs exactly
                self.bar.n = sum(self.counted)
                self.bar.update(0)


def _bar(enabled: bool, total: int):
    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    # The count moves by fractions of a fleet's runs (``Progress``): shown whole.
    return tqdm(total=total, unit="run", desc="sweep",
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total_fmt} runs [{elapsed}<{remaining}]")


# -- report ------------------------------------------------------------------------------------------------
def report(path: str | Path, plot_dir: str | Path | None = None, metric: str = "body_accel_wk_rms") -> str:
    """Tables (and PNG plots): heatmap over inertia × torque, comfort vs energy Pareto, marginals."""
    rows = [r for r in read_table(path) if r.get("status") == "ok"]
    if not rows:
        raise SweepError(f"{path}: no successful rows to report")
    axes = [k for k in rows[0] if "." in k]
    if metric not in rows[0]:
        allowed = [k for k, v in rows[0].items() if isinstance(v, float) and "." not in k and k != "wall_s"]
        raise SweepError(f"--metric {metric!r} is not in {path}; allowed: {', '.join(allowed)}")
    lines = [f"{len(rows)} successful rows; axes: {', '.join(axes) or '(none)'}; metric: {metric}"]
    for axis in axes:
        lines.append(f"\nmarginal effect of {axis} on {metric} (mean over the other axes):")
        for label, vals in axis_groups(rows, axis, metric):
            lines.append(f"  {label:>12}: {np.mean(vals):.4g}  (n={len(vals)}, min {np.min(vals):.4g}, max {np.max(vals):.4g})")
    # The ideal actuator has no electrical model: its 0 J is no energy cost, and it would dominate.
    costed = [r for r in rows if priced(sc.variant_kind(str(r.get("variant"))), "energy_electrical_j")]
    left_out = (f"; the {len(rows) - len(costed)} ideal rows left out: no electrical model" if len(costed) < len(rows)
                else "")
    # A front compares designs on the same roads: a design on an easier road (a gentler seed) would
    # otherwise take the front's place for its road, not for itself.
    roads = road_axes(axes)
    designs = [a for a in axes if a not in roads]
    means = design_means(costed, roads, designs, [metric, "energy_electrical_j"]) if roads else None
    points, named = (means, designs) if means is not None else (costed, axes)
    pareto = pareto_front(points, metric, "energy_electrical_j")
    if means is not None:
        lines.append(f"\nPareto front over the designs, {metric} vs energy_electrical_j, each the mean over the "
                     f"{means[0]['roads']} roads it met ({', '.join(roads)}) ({len(pareto)} points"
                     f"{left_out}):")
    else:
        lines.append(f"\nPareto front, {metric} vs energy_electrical_j ({len(pareto)} points{left_out}"
                     + (f"; the rows differ in {', '.join(roads)} as well as in design, so a point may owe its "
                        "place to an easier road" if roads else "") + "):")
    for r in pareto:
        desc = ", ".join(f"{a}={r[a]}" for a in named)
        lines.append(f"  {r[metric]:.4g}  {r['energy_electrical_j'] / 1e3:.1f} kJ  {r['variant']}  {desc}")
    if plot_dir is not None:
        from .plots import plot_sweep

        # A front of rows (no road axes, or designs on different roads) is drawn among the rows it was taken of.
        label = "runs" if means is None else "designs (each the mean over its roads)"
        plot_sweep(Path(plot_dir), rows, axes, metric, pareto, title=Path(path).stem, points=points, named=named,
                   points_label=label)
        lines.append(f"\nwrote plots to {plot_dir}")
    return "\n".join(lines)


def axis_levels(values: list[Any], max_levels: int = 12) -> tuple[list[str], Any]:
    """Tick labels and a value -> index map: the distinct values of a grid axis, or 8 equal bins
    (labelled by their centres) of a randomly sampled one."""
    distinct = sorted(set(values), key=lambda v: (isinstance(v, str), v))
    if len(distinct) <= max_levels or any(isinstance(v, str) for v in distinct):
        return [f"{v:g}" if isinstance(v, float) else str(v) for v in distinct], distinct.index
    edges = np.linspace(distinct[0], distinct[-1], 9)
    centres = 0.5 * (edges[1:] + edges[:-1])
    return [f"{c:.3g}" for c in centres], lambda v: min(int(np.searchsorted(edges, v, side="right")) - 1, 7)


def axis_groups(rows: list[dict[str, Any]], axis: str, metric: str) -> list[tuple[str, list[float]]]:
    """The metric's values per level of an axis (see ``axis_levels``), in axis order."""
    labels, index_of = axis_levels([r[axis] for r in rows])
    groups: list[list[float]] = [[] for _ in labels]
    for r in rows:
        groups[index_of(r[axis])].append(r[metric])
    return [(label, vals) for label, vals in zip(labels, groups) if vals]


def road_axes(axes: list[str]) -> list[str]:
    """The axes that set the road the car meets (its profile, seed and speed), not the car."""
    return [a for a in axes if a.split(".")[0] == "road"]


def design_means(rows: list[dict[str, Any]], roads: list[str], designs: list[str],
                 figures: list[str]) -> list[dict[str, Any]] | None:
    """Each design's (its variant and ``designs`` axes') mean of each of ``figures`` over the roads it
    met (the values of the ``roads`` axes), with ``roads`` its number of them; None unless every design
    met the same two or more roads (a grid, not a random sample)."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["variant"], *(r[a] for a in designs)), []).append(r)
    met = {frozenset(tuple(r[a] for a in roads) for r in members) for members in groups.values()}
    if len(met) != 1:
        return None
    shared = next(iter(met))
    if len(shared) < 2 or any(len(members) != len(shared) for members in groups.values()):
        return None
    return [{"variant": members[0]["variant"], **{a: members[0][a] for a in designs}, "roads": len(members),
             **{f: float(np.mean([r[f] for r in members])) for f in figures}} for members in groups.values()]


def pareto_front(rows: list[dict[str, Any]], a: str, b: str) -> list[dict[str, Any]]:
    """Rows not dominated in (a, b), both minimised, sorted by a."""
    pts = sorted((r for r in rows if math.isfinite(r.get(a, math.nan)) and math.isfinite(r.get(b, math.nan))),
                 key=lambda r: (r[a], r[b]))
    front, best_b = [], math.inf
    for r in pts:
        if r[b] < best_b:
            front.append(r)
            best_b = r[b]
    return front


# -- inverse design -----------------------------------------------------------------------------------------
def design(scenario: str, target: str, vary: str, *, variant: str | None = None, sets: list[str] | None = None,
           tol: float | None = None, log=print) -> dict[str, Any]:
    """The value of a monotone axis nearest ``lo`` (e.g. the smallest peak torque) whose run meets
    ``metric=bound``.

    ``target``: ``metric=value`` (the metric must be at most value); ``vary``: ``path=lo:hi``.
    Bisection: the metric is assumed to fall as the axis goes from ``lo`` to ``hi`` (give ``hi:lo``
    where less is better). If even ``hi`` misses, ``lo`` is run too: a metric that does not fall
    between them is refused (SweepError), not reported as infeasible. A bisection whose runs show the
    metric rising somewhere says so (``monotone`` False). Returns the threshold and every run.
    """
    try:
        metric, bound_text = target.split("=")
        bound = float(bound_text)
        path, rng = vary.split("=")
        lo, hi = (float(x) for x in rng.split(":"))
    except ValueError:
        raise SweepError("--target needs METRIC=VALUE and --vary needs PATH=LOW:HIGH") from None
    for name, value in (("--target", bound), ("--vary LOW", lo), ("--vary HIGH", hi)):
        if not math.isfinite(value):
            raise SweepError(f"{name} must be a finite number, got {value}")
    if lo == hi:
        raise SweepError(f"--vary needs LOW != HIGH, got {lo:g}:{hi:g}")
    if tol is not None and not (math.isfinite(tol) and tol > 0):
        raise SweepError(f"--tol must be a finite number > 0, got {tol}")
    for item in sets or []:
        if _set_by(dict([_split_set(item)]), path) is not None:
            raise SweepError(f"--set {item}: {path} is the --vary axis; drop one")
    spec, _ = sc.load(scenario, sets or [])
    variant = variant or next((v for v in spec.variants if sc.variant_kind(v) == "eha"), spec.variants[-1])
    if variant not in sc.variant_names():
        raise SweepError(f"--variant: unknown variant {variant!r}; allowed: {', '.join(sc.variant_names())}")
    allowed = sc.metrics_of(spec, variant)
    if metric not in allowed:
        what = (f"{metric!r} means nothing for {variant} (no electrical model)"
                if not priced(sc.variant_kind(variant), metric) else
                f"unknown metric {metric!r} for {variant}")
        raise SweepError(f"--target: {what}; allowed: {', '.join(allowed)}")
    # Both ends must be valid scenarios before the first run, and differ for this variant: an axis it
    # does not read would "meet" a target at its low end whatever the design.
    ends = [sc.load(scenario, list(sets or []) + [f"{path}={x!r}"])[0] for x in (lo, hi)]
    readers = sc.variants_reading(*ends)
    if variant not in readers:
        raise SweepError(f"--vary {path}: the {variant} variant does not read it (its run is the same at {lo:g} "
                         f"and {hi:g}){sc.reader_hint(readers)}")
    tol = tol if tol is not None else abs(hi - lo) / 200
    runs: list[dict[str, float]] = []

    def evaluate(x: float) -> float:
        row = run_case(scenario, list(sets or []) + [f"{path}={x!r}"], variant)
        if row["status"] != "ok":
            raise SweepError(f"run at {path}={x:g} failed: {row['error']}")
        if metric not in row:
            raise SweepError(f"unknown metric {metric!r}")
        runs.append({path: x, metric: row[metric]})
        log(f"  {path}={x:.6g}: {metric}={row[metric]:.5g}")
        return row[metric]

    at_hi = evaluate(hi)
    if at_hi > bound:
        # The low end too: a metric that does not fall towards HIGH means the axis was given the
        # wrong way round (or is not monotone), and "even HIGH misses" would then be a wrong answer.
        at_lo = evaluate(lo)
        if at_lo <= at_hi:
            raise SweepError(f"--vary {path}={lo:g}:{hi:g}: {metric} does not fall from {lo:g} ({at_lo:.5g}) to "
                             f"{hi:g} ({at_hi:.5g}); design bisects towards HIGH, the end where {metric} is least: "
                             f"give {path}={hi:g}:{lo:g} if less is better")
        return {"feasible": False, "metric": metric, "target": bound, "variant": variant, "path": path,
                "runs": runs, "message": f"even {path}={hi:g} gives {at_hi:.4g} > {bound:g}"}
    if evaluate(lo) <= bound:
        same = runs[0][metric] == runs[1][metric]  # met whatever the design: say so, not only "met"
        return {"feasible": True, "threshold": lo, "metric": metric, "target": bound, "variant": variant,
                "path": path, "runs": runs, "metric_moves": not same,
                "message": f"already met at the low end {path}={lo:g}"
                           + (f" ({metric} is the same at both ends: it does not depend on {path} here)" if same else "")}
    a, b = lo, hi  # f(a) > bound >= f(b)
    while abs(b - a) > tol:
        mid = 0.5 * (a + b)
        if mid in (a, b):  # the bracket is one float wide: a finer --tol cannot be met
            break
        if evaluate(mid) <= bound:
            b = mid
        else:
            a = mid
    # Bisection finds a crossing; it is the one nearest LOW only if the metric falls all the way
    # there. Where the runs that missed (all between LOW and the bracket) show it rising, it does not,
    # and a value nearer LOW may meet the target too.
    missed = sorted((r for r in runs if r[metric] > bound), key=lambda r: (r[path] - lo) / (hi - lo))
    rises = [(p[path], q[path]) for p, q in zip(missed, missed[1:]) if q[metric] > p[metric]]
    nearest = "smallest" if lo < hi else "largest"
    message = f"{nearest} {path} meeting {metric} <= {bound:g}: {b:.6g} (bracket {a:.6g}..{b:.6g})"
    if rises:
        message += (f"; but {metric} rises from {path}={rises[0][0]:.6g} to {rises[0][1]:.6g}: it is not monotone "
                    f"there, so a value nearer {lo:g} may meet the target too (scan it with a sweep)")
    return {"feasible": True, "threshold": b, "bracket": [a, b], "metric": metric, "target": bound,
            "variant": variant, "path": path, "runs": runs, "monotone": not rises, "message": message}

