"""Design-space sweeps over scenario fields, on local processes or a Dask cluster, resumable.

A sweep file (``roads/sweeps/*.yaml``) names a base scenario, fixed overrides and axes of dotted
scenario paths. Every case × variant is one task on a ``dask.distributed`` client — a
``LocalCluster`` of worker processes by default, or the scheduler given by ``--dask`` — so one
code path serves a laptop and a cluster. Each finished row is written at once to
``RESULTS.parquet.parts/`` and the Parquet file is rebuilt from those parts as the sweep runs, so
an interrupted sweep keeps every finished case and a rerun computes only the missing ones.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import scenario as sc


class SweepError(ValueError):
    """Bad sweep input; one line naming the field."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Linspace(_Strict):
    linspace: tuple[float, float, int]

    @field_validator("linspace")
    @classmethod
    def _count(cls, v):
        if v[2] < 1:
            raise ValueError("linspace needs [start, stop, count] with count >= 1")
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
    random: int = Field(gt=0)
    seed: int = 0


class LHSSample(_Strict):
    lhs: int = Field(gt=0)
    seed: int = 0


AxisValues = Union[list[Any], Linspace, Bounds]


class SweepSpec(_Strict):
    base: str
    variants: list[str] | None = None
    set: dict[str, Any] = {}
    axes: dict[str, AxisValues]
    sample: Literal["grid"] | RandomSample | LHSSample = "grid"

    @model_validator(mode="after")
    def _check(self) -> "SweepSpec":
        if not self.axes:
            raise ValueError("axes: at least one axis is needed")
        for path, values in self.axes.items():
            if isinstance(values, list) and not values:
                raise ValueError(f"axes.{path}: the list of values is empty")
            if isinstance(values, Bounds) and self.sample == "grid":
                raise ValueError(f"axes.{path}: a range needs sample: {{random: N}} or {{lhs: N}}; "
                                 "use a list or linspace for a grid")
        return self


def load_sweep(path: str | Path) -> tuple[SweepSpec, Path]:
    path = Path(path)
    raw = sc.load_raw(path) if path.is_file() else None
    if raw is None:
        raise SweepError(f"sweep file {path} not found")
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = f"unknown key; allowed: {', '.join(SweepSpec.model_fields)}"
        raise SweepError(f"{path}: field {loc!r}: {msg}") from None
    base = (path.parent / spec.base).resolve()
    # Validate the base and every axis path now, with the first value of each axis.
    probe = {**spec.set, **{k: _first_value(v) for k, v in spec.axes.items()}}
    try:
        sc.load(str(base), _assignments(probe))
    except sc.ScenarioError as exc:
        raise SweepError(f"{path}: {exc}") from None
    for v in spec.variants or []:
        if v not in sc.variant_names():
            raise SweepError(f"{path}: unknown variant {v!r}; allowed: {', '.join(sc.variant_names())}")
    return spec, base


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


def case_id(base: Path, fixed: dict[str, Any], case: dict[str, Any], variant: str) -> str:
    text = json.dumps({"base": base.name, "set": fixed, "case": case, "variant": variant}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


# -- one case (runs on a worker) -------------------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _road(road_json: str, model: str, duration_s: float, wheelbase_m: float):
    """Roads are reused within a worker: cases that differ only in the actuator share one."""
    spec = sc.ScenarioSpec.model_validate({"name": "road", "model": model, "duration_s": duration_s,
                                           "vehicle": {"wheelbase_m": wheelbase_m},
                                           "road": json.loads(road_json)})
    return sc.build_road(spec)


def run_case(base: str, assignments: list[str], variant: str) -> dict[str, Any]:
    """Run one case of one variant; errors come back as data, never as exceptions."""
    from .sim import simulate

    t0 = time.perf_counter()
    try:
        spec, _ = sc.load(base, assignments)
        if variant not in spec.variants:
            spec = spec.model_copy(update={"variants": [variant], "expect": []})
        road = _road(json.dumps(spec.road.model_dump(by_alias=True), sort_keys=True), spec.model, spec.duration_s,
                     spec.vehicle.wheelbase_m)
        cfg = sc.build_config(spec, road=road)
        res = simulate(cfg, sc.build_variant(spec, variant), keep_traces=False)
        metrics = {k: v for k, v in res.metrics.items() if isinstance(v, float)}
        return {"status": "ok", "error": "", "wall_s": time.perf_counter() - t0, **metrics}
    except Exception as exc:  # a failed case is a result too
        return {"status": "error", "error": f"{type(exc).__name__}: {exc}".splitlines()[0],
                "wall_s": time.perf_counter() - t0}


# -- the sweep -------------------------------------------------------------------------------------------
def parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


def done_rows(out: Path) -> dict[str, dict[str, Any]]:
    rows = {}
    d = parts_dir(out)
    if d.is_dir():
        for f in d.glob("*.json"):
            try:
                row = json.loads(f.read_text())
            except (OSError, json.JSONDecodeError):
                continue  # a part cut short by a crash: that case runs again
            rows[row["case_id"]] = row
    return rows


def _write_part(out: Path, row: dict[str, Any]) -> None:
    d = parts_dir(out)
    tmp = d / f".{row['case_id']}.tmp"
    tmp.write_text(json.dumps(row))
    os.replace(tmp, d / f"{row['case_id']}.json")


def write_table(out: Path, rows: list[dict[str, Any]]) -> None:
    """All rows, sorted by case and variant, as one Parquet file (atomic rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = sorted(rows, key=lambda r: (r["case_index"], r["variant"]))
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    table = pa.Table.from_pylist([{k: r.get(k) for k in keys} for r in rows])
    tmp = out.with_name(f".{out.name}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, out)


def read_table(path: str | Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path).to_pylist()
    except (OSError, ValueError) as exc:
        raise SweepError(f"cannot read results {path}: {exc}") from None


def run_sweep(sweep_path: str | Path, out: str | Path, *, workers: int | None = None, dask_address: str | None = None,
              progress: bool = True, log=print) -> list[dict[str, Any]]:
    """Run (or finish) a sweep; returns every row. Rows already on disk are not recomputed."""
    from dask.distributed import Client, LocalCluster, as_completed

    spec, base = load_sweep(sweep_path)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    parts_dir(out).mkdir(exist_ok=True)
    base_spec, _ = sc.load(str(base), _assignments(spec.set))
    variants = spec.variants or base_spec.variants
    cases = expand_cases(spec)
    tasks = []
    for index, case in enumerate(cases):
        for v in variants:
            cid = case_id(base, spec.set, case, v)
            tasks.append((cid, index, case, v))
    rows = done_rows(out)
    todo = [t for t in tasks if t[0] not in rows]
    log(f"sweep {Path(sweep_path).name}: {len(cases)} cases × {len(variants)} variants = {len(tasks)} runs; "
        f"{len(tasks) - len(todo)} on disk, {len(todo)} to run")
    if todo:
        cluster = None
        if dask_address:
            client = Client(dask_address)
        else:
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            client = Client(cluster)
        try:
            futures = {}
            for cid, index, case, v in todo:
                fut = client.submit(run_case, str(base), _assignments({**spec.set, **case}), v, key=f"case-{cid}",
                                    pure=False)
                futures[fut] = (cid, index, case, v)
            bar = _bar(progress, len(todo))
            last_write = time.monotonic()
            lost = 0
            for fut in as_completed(futures):
                cid, index, case, v = futures[fut]
                try:
                    result = fut.result()
                except Exception:  # the worker died under this run: not the case's fault, so not a row
                    lost += 1
                    continue
                row = {"case_id": cid, "case_index": index, "variant": v, **case, **result}
                _write_part(out, row)
                rows[cid] = row
                if bar is not None:
                    bar.update(1)
                if time.monotonic() - last_write > 2.0:
                    write_table(out, list(rows.values()))
                    last_write = time.monotonic()
            if bar is not None:
                bar.close()
            if lost:
                log(f"{lost} runs were lost with their workers; run the same command again to compute them")
        finally:
            if rows:
                write_table(out, list(rows.values()))
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        write_table(out, list(rows.values()))
    final = [rows[t[0]] for t in tasks if t[0] in rows]
    failed = sum(r["status"] != "ok" for r in final)
    log(f"wrote {out}: {len(final)} rows, {failed} failed")
    return final


def _bar(enabled: bool, total: int):
    if not enabled or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="sweep")


# -- report ------------------------------------------------------------------------------------------------
def report(path: str | Path, plot_dir: str | Path | None = None, metric: str = "body_accel_wk_rms") -> str:
    """Tables (and PNG plots): heatmap over inertia × torque, comfort vs energy Pareto, marginals."""
    rows = [r for r in read_table(path) if r.get("status") == "ok"]
    if not rows:
        raise SweepError(f"{path}: no successful rows to report")
    axes = [k for k in rows[0] if "." in k]
    if metric not in rows[0]:
        raise SweepError(f"metric {metric!r} not in {path}")
    lines = [f"{len(rows)} successful rows; axes: {', '.join(axes) or '(none)'}; metric: {metric}"]
    for axis in axes:
        lines.append(f"\nmarginal effect of {axis} on {metric} (mean over the other axes):")
        for label, vals in axis_groups(rows, axis, metric):
            lines.append(f"  {label:>12}: {np.mean(vals):.4g}  (n={len(vals)}, min {np.min(vals):.4g}, max {np.max(vals):.4g})")
    pareto = pareto_front(rows, metric, "energy_electrical_j")
    lines.append(f"\nPareto front, {metric} vs energy_electrical_j ({len(pareto)} points):")
    for r in pareto:
        desc = ", ".join(f"{a}={r[a]}" for a in axes)
        lines.append(f"  {r[metric]:.4g}  {r['energy_electrical_j'] / 1e3:.1f} kJ  {r['variant']}  {desc}")
    if plot_dir is not None:
        from .plots import plot_sweep

        plot_sweep(Path(plot_dir), rows, axes, metric, pareto)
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
    """Smallest value of a monotone axis (e.g. peak torque) whose run meets ``metric=bound``.

    ``target``: ``metric=value`` (the metric must be at most value); ``vary``: ``path=lo:hi``.
    Bisection: the metric is assumed to fall as the axis grows (say ``decreasing`` otherwise by
    giving ``hi:lo``). Returns the threshold and every run it took.
    """
    try:
        metric, bound_text = target.split("=")
        bound = float(bound_text)
        path, rng = vary.split("=")
        lo, hi = (float(x) for x in rng.split(":"))
    except ValueError:
        raise SweepError("--target needs METRIC=VALUE and --vary needs PATH=LOW:HIGH") from None
    spec, _ = sc.load(scenario, sets or [])
    variant = variant or next((v for v in spec.variants if v not in ("passive", "ideal")), spec.variants[-1])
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

    if evaluate(hi) > bound:
        return {"feasible": False, "metric": metric, "target": bound, "variant": variant, "path": path,
                "runs": runs, "message": f"even {path}={hi:g} gives {runs[-1][metric]:.4g} > {bound:g}"}
    if evaluate(lo) <= bound:
        return {"feasible": True, "threshold": lo, "metric": metric, "target": bound, "variant": variant,
                "path": path, "runs": runs, "message": f"already met at the low end {path}={lo:g}"}
    a, b = lo, hi  # f(a) > bound >= f(b)
    while abs(b - a) > tol:
        mid = 0.5 * (a + b)
        if evaluate(mid) <= bound:
            b = mid
        else:
            a = mid
    return {"feasible": True, "threshold": b, "bracket": [a, b], "metric": metric, "target": bound,
            "variant": variant, "path": path, "runs": runs,
            "message": f"smallest {path} meeting {metric} <= {bound:g}: {b:.6g} (bracket {a:.6g}..{b:.6g})"}

