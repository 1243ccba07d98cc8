"""Rerun recordings of runs: time series on a ``sim_time`` timeline, a 3-D scene, a blueprint.

Layout: every variant under ``/variants/<name>/`` — ``road``, ``body``, ``comfort``,
``suspension``, ``tyre``, ``force``, ``eha`` series and ``scene`` geometry — plus ``/scenario``
and ``/metrics`` text documents. Scalars go out with the columnar API (``send_columns``), one
call per series; static geometry is logged once. Reads a run's result objects; holds no physics.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .metrics import Result, weighted

VARIANT_COLOURS = {"passive": (128, 128, 128), "ideal": (40, 170, 60), "baseline": (220, 60, 50),
                   "improved": (40, 100, 230)}
OTHER_COLOURS = [(230, 150, 20), (150, 60, 200), (20, 180, 180), (200, 90, 150)]
VARIANT_SPACING_M = 2.5  # side-by-side offset of the variants' cars in the 3-D view


WRITE_TIMEOUT_S = 120.0  # far above the 0.1 s a 60 s run's recording takes to write


RECORDING_BYTES_PER_SAMPLE = 12.0  # measured: 6.5 MB for the 60 s default run, 23 series at 250 Hz, with the scene


def recording_size_bytes(duration_s: float, n_variants: int, scalar_hz: float, n_series: int = 40) -> float:
    """An upper estimate of a vehicle recording's size (bytes), for a free-space check before the run."""
    return 1e6 + RECORDING_BYTES_PER_SAMPLE * n_series * n_variants * duration_s * max(scalar_hz, 60.0)


class RecordingWriter:
    """Writes a vehicle recording from a child process that imports Rerun (~0.7 s) while the
    simulation runs in this one, on another core and without sharing the GIL. Start it before the
    run, call ``write`` after; ``close`` ends the child if the run fails."""

    def __init__(self) -> None:
        import multiprocessing as mp
        import threading

        # fork shares the imports already done (the child only adds Rerun's); but forking a process
        # that runs other threads can deadlock the child, so then a fresh interpreter is spawned.
        single = threading.active_count() == 1
        fork = single and "fork" in mp.get_all_start_methods()
        ctx = mp.get_context("fork" if fork else "spawn")
        self._conn, child = ctx.Pipe()
        # A forked child inherits this end too: it must close it, or it never sees EOF when we die.
        self._proc = ctx.Process(target=_serve_recording, args=(child, self._conn if fork else None), daemon=True)
        self._proc.start()
        child.close()

    def write(self, path: Path, timeout_s: float = WRITE_TIMEOUT_S, **kwargs) -> None:
        """``write_vehicle_recording(path, **kwargs)`` in the child; its error, if any, raised here.
        A child that neither answers nor ends within ``timeout_s`` (a full disk can block Rerun's
        writer for ever) is killed and reported as an error."""
        try:
            self._conn.send((str(path), kwargs))
            deadline = time.monotonic() + timeout_s
            while not self._conn.poll(0.2):
                if not self._proc.is_alive():
                    raise EOFError
                if time.monotonic() > deadline:
                    error = f"no answer from the recording process within {timeout_s:g} s (is the disk full?)"
                    break
            else:
                error = self._conn.recv()
        except (EOFError, OSError):
            error = "the recording process ended unexpectedly"
        finally:
            self.close()
        if error:
            raise RuntimeError(f"recording failed: {error}")

    def close(self) -> None:
        self._conn.close()  # the child's recv() sees EOF and returns at once
        self._proc.join(timeout=2)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout=2)


def _serve_recording(conn, inherited=None) -> None:
    import os
    import signal

    if inherited is not None:
        inherited.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to report, in one line
    _die_with_parent()
    os.environ["RUST_LOG"] = "off"  # Rerun's own log lines would break the one-line error on stderr
    import rerun  # noqa: F401  (the import is why this process exists: it runs during the simulation)

    _warm_up()

    try:
        path, kwargs = conn.recv()
    except EOFError:  # the run failed: nothing to write
        return
    try:
        write_vehicle_recording(Path(path), **kwargs)
        conn.send("")
    except Exception as exc:  # noqa: BLE001  (reported to the parent, which raises it)
        conn.send(f"{type(exc).__name__}: {exc}")


def _warm_up() -> None:
    """Write a tiny recording to a temporary folder while the simulation runs: Rerun's first
    recording in a process costs ~0.15 s of set-up (its sink, archetypes, blueprint), which would
    otherwise fall on the real one, after the run."""
    import tempfile

    names = {series.format(c="") for series, *_ in VEHICLE_SERIES} | {"body_accel_wk"}
    zeros = Result(time=np.arange(1, 5) * 1e-3, signals={n: np.zeros(4) for n in names},
                   info={"tyre_load_static_n": 1.0})
    with tempfile.TemporaryDirectory() as d:
        try:
            write_vehicle_recording(Path(d) / "warm.rrd", scenario_name="warm-up", scenario_text="", model="quarter_car",
                                    results={"warm-up": zeros}, metrics={"warm-up": {}}, eha_variants=["warm-up"],
                                    stroke_half_m=0.05, relief_pa=1.0, speed_m_s=1.0, wheelbase_m=1.0)
        except Exception:  # noqa: BLE001  (only a warm-up: the real write reports its own errors)
            pass


def _die_with_parent() -> None:
    """Linux: have the kernel kill this process when its parent dies (it would live on, orphaned)."""
    import ctypes
    import os
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return  # not Linux: the closed pipe still ends the child when the parent exits
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(0)


def variant_colour(name: str, index: int) -> tuple[int, int, int]:
    return VARIANT_COLOURS.get(name, OTHER_COLOURS[index % len(OTHER_COLOURS)])


# (signal, entity under the variant, display name, unit)
VEHICLE_SERIES = [
    ("road_height{c}", "road/height{c}", "road height{c}", "m"),
    ("body_height", "body/heave", "body heave", "m"),
    ("wheel_height{c}", "body/wheel_height{c}", "wheel height{c}", "m"),
    ("body_accel", "comfort/body_accel", "body acceleration", "m/s²"),
    ("pitch_accel", "comfort/pitch_accel", "pitch acceleration", "rad/s²"),
    ("suspension_travel{c}", "suspension/travel{c}", "suspension travel{c}", "m"),
    ("tyre_load{c}", "tyre/load{c}", "tyre load{c}", "N"),
    ("force_demand{c}", "force/demand{c}", "force demand{c}", "N"),
    ("force_delivered{c}", "force/delivered{c}", "force delivered{c}", "N"),
    ("eha_current{c}", "eha/current{c}", "motor current{c}", "A"),
    ("eha_voltage{c}", "eha/voltage{c}", "motor voltage{c}", "V"),
    ("eha_speed{c}", "eha/speed{c}", "motor speed{c}", "rad/s"),
    ("eha_torque{c}", "eha/torque{c}", "motor torque{c}", "N·m"),
    ("eha_torque_limit{c}", "eha/torque_limit{c}", "torque limit{c}", "N·m"),
    ("eha_pressure{c}", "eha/pressure{c}", "load pressure{c}", "Pa"),
    ("eha_pump_flow{c}", "eha/pump_flow{c}", "pump flow{c}", "m³/s"),
    ("eha_power{c}", "eha/electrical_power{c}", "electrical power{c}", "W"),
    ("eha_temperature{c}", "eha/winding_temperature{c}", "winding temperature{c}", "°C"),
]


def _corner_suffixes(result: Result) -> list[str]:
    return ["_front", "_rear"] if "suspension_travel_front" in result.signals else [""]


def _series(rec, path: str, time: np.ndarray, values: np.ndarray, name: str, colour, *, dashed=False) -> None:
    import rerun as rr

    rec.log(path, rr.SeriesLines(colors=[colour], names=[name], widths=[1.0 if dashed else 1.5]), static=True)
    rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=time)],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, float)))


def _limit_line(rec, path: str, t0: float, t1: float, value: float, name: str) -> None:
    _series(rec, path, np.array([t0, t1]), np.array([value, value]), name, (90, 90, 90), dashed=True)


def log_vehicle_variant(rec, name: str, index: int, result: Result, *, scalar_hz: float, view_hz: float,
                        stroke_half_m: float, relief_pa: float | None, speed_m_s: float, model: str,
                        wheelbase_m: float) -> None:
    """All series and the moving 3-D scene of one variant under ``/variants/<name>``."""
    base = f"/variants/{name}"
    colour = variant_colour(name, index)
    fs = 1.0 / result.dt
    stride = max(1, int(round(fs / scalar_hz)))
    t = result.time[::stride]
    suffixes = _corner_suffixes(result)
    for signal, entity, label, unit in VEHICLE_SERIES:
        for c in (suffixes if "{c}" in signal else [""]):
            key = signal.format(c=c)
            if key not in result.signals:
                continue
            _series(rec, f"{base}/{entity.format(c=c)}", t, result[key][::stride],
                    f"{name} {label.format(c=c.replace('_', ' '))} [{unit}]", colour)
    aw = result["body_accel_wk"] if "body_accel_wk" in result.signals else weighted(result["body_accel"], fs, "Wk")
    _series(rec, f"{base}/comfort/body_accel_wk", t, aw[::stride], f"{name} body acceleration Wk [m/s²]", colour)
    t0, t1 = float(result.time[0]), float(result.time[-1])
    for sign in (1, -1):
        _limit_line(rec, f"{base}/suspension/stroke_limit_{'plus' if sign > 0 else 'minus'}", t0, t1,
                    sign * stroke_half_m, "end stop [m]")
        if relief_pa is not None:
            _limit_line(rec, f"{base}/eha/relief_{'plus' if sign > 0 else 'minus'}", t0, t1, sign * relief_pa,
                        "relief pressure [Pa]")
    for c in suffixes:
        static = result.info.get("tyre_load_static_corner_n" + c, result.info["tyre_load_static_n"] / len(suffixes))
        _limit_line(rec, f"{base}/tyre/static_load{c}", t0, t1, static, "static tyre load [N]")
    _log_scene(rec, base, index, result, view_hz=view_hz, colour=colour, speed=speed_m_s, model=model,
               wheelbase=wheelbase_m, suffixes=suffixes)


def _log_scene(rec, base: str, index: int, result: Result, *, view_hz: float, colour, speed: float, model: str,
               wheelbase: float, suffixes: list[str]) -> None:
    import rerun as rr

    y = index * VARIANT_SPACING_M
    stride = max(1, int(round(1.0 / (view_hz * result.dt))))
    t = result.time[::stride]
    x = speed * t
    arms = [0.0] if model == "quarter_car" else [wheelbase / 2, -wheelbase / 2]
    body_len = 1.0 if model == "quarter_car" else wheelbase + 1.0
    # Road strip under the car: logged once, in world coordinates.
    for k, c in enumerate(suffixes):
        zr = result["road_height" + c]
        xr = speed * result.time - (0.0 if k == 0 else wheelbase) + arms[k]
        keep = slice(None, None, max(1, int(round(0.05 / max(speed * result.dt, 1e-9)))))
        pts = np.column_stack([xr[keep], np.full(xr[keep].size, y), zr[keep]])
        rec.log(f"{base}/scene/road{c}", rr.LineStrips3D([pts], colors=[(70, 70, 70)], radii=[0.15]), static=True)
    rec.log(f"{base}/scene/body", rr.Boxes3D(half_sizes=[[body_len / 2, 0.5, 0.15]], colors=[colour]), static=True)
    pitch = result["pitch"][::stride] if "pitch" in result.signals else np.zeros_like(t)
    body_z = 1.0 + result["body_height"][::stride]
    quats = np.column_stack([np.zeros_like(t), np.sin(pitch / 2), np.zeros_like(t), np.cos(pitch / 2)])  # xyzw
    times = [rr.TimeColumn("sim_time", duration=t)]
    rec.send_columns(f"{base}/scene/body", indexes=times,
                     columns=rr.Transform3D.columns(translation=np.column_stack([x, np.full_like(t, y), body_z]),
                                                    quaternion=quats))
    for k, c in enumerate(suffixes):
        wz = 0.5 + result["wheel_height" + c][::stride]
        wx = x + arms[k] * np.cos(pitch)
        rec.log(f"{base}/scene/wheel{c}", rr.Ellipsoids3D(half_sizes=[[0.5, 0.15, 0.5]], colors=[(30, 30, 30)],
                                                          fill_mode="solid"), static=True)
        rec.send_columns(f"{base}/scene/wheel{c}", indexes=times,
                         columns=rr.Transform3D.columns(translation=np.column_stack([wx, np.full_like(t, y), wz])))
        top = np.column_stack([wx, np.full_like(t, y), body_z - arms[k] * np.sin(pitch) - 0.15])
        bottom = np.column_stack([wx, np.full_like(t, y), wz])
        rec.log(f"{base}/scene/actuator{c}", rr.Arrows3D.from_fields(colors=[(200, 200, 210)], radii=[0.04]),
                static=True)
        rec.send_columns(f"{base}/scene/actuator{c}", indexes=times,
                         columns=rr.Arrows3D.columns(origins=top, vectors=bottom - top))


def blueprint(variants: Iterable[str], eha_variants: Iterable[str], half_car: bool):
    """3-D view, a comfort panel and an actuator panel; the scenario and metrics as text."""
    import rerun.blueprint as rrb

    variants, eha_variants = list(variants), list(eha_variants)
    c = "_front" if half_car else ""

    def plot(title: str, paths: list[str]):
        return rrb.TimeSeriesView(name=title, origin="/", contents=[f"+ {p}" for p in paths])

    comfort = rrb.Vertical(
        plot("body acceleration", [f"/variants/{v}/comfort/body_accel" for v in variants]),
        plot("body acceleration, Wk weighted", [f"/variants/{v}/comfort/body_accel_wk" for v in variants]),
        plot("suspension travel (end stops dashed)", [f"/variants/{v}/suspension/**" for v in variants]),
        plot("tyre load", [f"/variants/{v}/tyre/**" for v in variants]),
        name="comfort")
    actuator = rrb.Vertical(
        plot("force: demand vs delivered", [f"/variants/{v}/force/**" for v in variants if v != "passive"]),
        plot("motor torque and limit", [f"/variants/{v}/eha/torque{c}" for v in eha_variants]
             + [f"/variants/{v}/eha/torque_limit{c}" for v in eha_variants]),
        plot("motor current", [f"/variants/{v}/eha/current{c}" for v in eha_variants]),
        plot("load pressure (relief dashed)", [f"/variants/{v}/eha/pressure{c}" for v in eha_variants]
             + [f"/variants/{v}/eha/relief_*" for v in eha_variants]),
        plot("electrical power", [f"/variants/{v}/eha/electrical_power{c}" for v in eha_variants]),
        plot("winding temperature", [f"/variants/{v}/eha/winding_temperature{c}" for v in eha_variants]),
        name="actuator")
    scene = rrb.Vertical(rrb.Spatial3DView(name="vehicle", origin="/", contents=["+ /variants/*/scene/**"]),
                         rrb.Tabs(rrb.TextDocumentView(name="metrics", origin="/metrics"),
                                  rrb.TextDocumentView(name="scenario", origin="/scenario")),
                         row_shares=[3, 1])
    return rrb.Blueprint(rrb.Horizontal(scene, comfort, actuator, column_shares=[2, 2, 2]), collapse_panels=True)


def metrics_markdown(metrics: Mapping[str, Mapping[str, object]]) -> str:
    names = list(metrics)
    keys = [k for k in next(iter(metrics.values())) if isinstance(next(iter(metrics.values()))[k], float)]
    lines = ["| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for k in keys:
        cells = []
        for n in names:
            v = metrics[n].get(k)
            cells.append(f"{v:.4g}" if isinstance(v, float) and math.isfinite(v) else "–")
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_vehicle_recording(path: Path, *, scenario_name: str, scenario_text: str, model: str,
                            results: Mapping[str, Result], metrics: Mapping[str, Mapping[str, object]],
                            eha_variants: Iterable[str], stroke_half_m: float, relief_pa: float | None,
                            speed_m_s: float, wheelbase_m: float, scalar_hz: float = 250.0,
                            view_hz: float = 60.0) -> None:
    """One recording holding every variant of a run or a comparison, written to ``path``."""
    import rerun as rr

    rec = rr.RecordingStream(application_id="suspension", recording_id=scenario_name)
    rec.save(str(path), default_blueprint=blueprint(results, eha_variants, model == "half_car"))
    rec.log("/scenario", rr.TextDocument(f"```yaml\n{scenario_text}\n```", media_type=rr.MediaType.MARKDOWN),
            static=True)
    rec.log("/metrics", rr.TextDocument(metrics_markdown(metrics), media_type=rr.MediaType.MARKDOWN), static=True)
    for i, (name, res) in enumerate(results.items()):
        log_vehicle_variant(rec, name, i, res, scalar_hz=scalar_hz, view_hz=view_hz, stroke_half_m=stroke_half_m,
                            relief_pa=relief_pa if name in set(eha_variants) else None, speed_m_s=speed_m_s,
                            model=model, wheelbase_m=wheelbase_m)
    rec.flush()
    rec.disconnect()


BENCH_SERIES = [("command", "position/command", "command", "m"), ("position", "position/actual", "position", "m"),
                ("current", "eha/current", "motor current", "A"), ("speed", "eha/speed", "motor speed", "rad/s"),
                ("torque", "eha/torque", "motor torque", "N·m"), ("pressure", "eha/pressure", "load pressure", "Pa"),
                ("voltage", "eha/voltage", "motor voltage", "V"),
                ("winding_temperature_c", "eha/winding_temperature", "winding temperature", "°C")]


def write_bench_recording(path: Path, *, title: str, traces: Mapping[str, object], peak_torques: Mapping[str, float],
                          scalar_hz: float = 1000.0) -> None:
    """The bench runs (``BenchResult`` per variant) under ``/variants/<name>/``."""
    import rerun as rr
    import rerun.blueprint as rrb

    names = list(traces)

    def plot(title_: str, leaf: str):
        return rrb.TimeSeriesView(name=title_, origin="/", contents=[f"+ /variants/{n}/{leaf}" for n in names])

    bp = rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(plot("position", "position/**"), plot("tracking error", "position/error"), name="tracking"),
        rrb.Vertical(plot("motor torque", "eha/torque*"), plot("motor speed", "eha/speed"),
                     plot("load pressure", "eha/pressure"), plot("current", "eha/current"), name="actuator")),
        collapse_panels=True)
    rec = rr.RecordingStream(application_id="suspension-bench", recording_id=title)
    rec.save(str(path), default_blueprint=bp)
    for i, (name, r) in enumerate(traces.items()):
        colour = variant_colour(name, i)
        stride = max(1, int(round(1.0 / (scalar_hz * (r.time[1] - r.time[0])))))
        t = r.time[::stride]
        for attr, entity, label, unit in BENCH_SERIES:
            _series(rec, f"/variants/{name}/{entity}", t, getattr(r, attr)[::stride], f"{name} {label} [{unit}]", colour)
        _series(rec, f"/variants/{name}/position/error", t, (r.position - r.command)[::stride],
                f"{name} tracking error [m]", colour)
        for sign in (1, -1):
            _limit_line(rec, f"/variants/{name}/eha/torque_limit_{'plus' if sign > 0 else 'minus'}",
                        float(t[0]), float(t[-1]), sign * peak_torques[name], "peak torque [N·m]")
    rec.flush()
    rec.disconnect()
