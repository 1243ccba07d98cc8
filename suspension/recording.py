"""Rerun recordings of runs: time series on a ``sim_time`` timeline, a 3-D scene, a blueprint.

Layout: every variant under ``/variants/<name>/`` — ``road``, ``body``, ``comfort``,
``suspension``, ``tyre``, ``force``, ``eha`` series and ``scene`` geometry — plus ``/scenario``
and ``/metrics`` text documents. Scalars go out with the columnar API (``send_columns``), one
call per series; static geometry is logged once. Reads a run's result objects; holds no physics.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .metrics import Result, weighted
from .signals import SUFFIXES

VARIANT_COLOURS = {"passive": (128, 128, 128), "ideal": (40, 170, 60), "baseline": (220, 60, 50),
                   "improved": (40, 100, 230)}
OTHER_COLOURS = [(230, 150, 20), (150, 60, 200), (20, 180, 180), (200, 90, 150)]
VARIANT_SPACING_M = 2.5  # side-by-side offset of the variants' cars in the 3-D view


WRITE_TIMEOUT_S = 120.0  # far above the 0.1 s a 60 s run's recording takes to write
SEND_QUEUE_BLOCKS = 16  # merged blocks a recording may lag behind the run (the child imports Rerun): ~8 MB
# The child's cost is per Rerun call, not per sample (~0.35 ms a series): blocks are merged in the
# parent until a series or the scene has this many rows, and sent as one. One-second blocks cost the
# child 0.54 s for the 60 s default run, more than the run; merged to 10 s, 0.07 s (docs/performance.md).
CHUNK_ROWS = 2500


# Bytes of the file per series sample, the scene, road strip and Rerun's row ids included. Measured
# 2026-12-15 (`suspension compare … --rrd`, four variants): 13.9 (quarter car), 15.4 (half car) and
# 16.6 (full car) at 250 Hz over 60 s, 15.7 (full car) at 1000 Hz over 20 s, 10.1 (full car) at 10 Hz.
RECORDING_BYTES_PER_SAMPLE = 20.0


def recording_size_bytes(duration_s: float, n_variants: int, scalar_hz: float, model: str) -> float:
    """An upper estimate of a vehicle recording's size (bytes), for a free-space check before the
    run: every variant counted with the EHA series of each of the model's corners, and the scene at
    no less than its 60 Hz."""
    n_corners = len(SUFFIXES[model])
    n_series = sum(n_corners if "{c}" in signal else 1 for signal, *_ in VEHICLE_SERIES) + 1  # + the Wk series
    return 1e6 + RECORDING_BYTES_PER_SAMPLE * n_series * n_variants * duration_s * max(scalar_hz, 60.0)


class RecordingWriter:
    """Streams a vehicle recording to a child process that imports Rerun (~0.7 s) and writes the
    file while the simulation runs in this one, on another core and without sharing the GIL.

    ``begin(path, …)``; for each variant ``block(name, first, time, signals)`` as the run goes (a
    simulated second at a time, so neither process holds the whole run) and ``end_variant(name,
    info)``; then ``finish(metrics)``, which waits for the file and raises RuntimeError with the
    child's error. ``write(path, results=…)`` does all of it for finished runs. ``close`` ends the
    child (also when the run fails)."""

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
        self._broken = False
        # Blocks go out from a thread, so the run does not wait while the child imports Rerun or
        # writes; the queue is bounded, so memory stays flat if the child falls behind.
        self._queue: queue.Queue = queue.Queue(maxsize=SEND_QUEUE_BLOCKS)
        self._sender = threading.Thread(target=self._drain, daemon=True)
        self._sender.start()
        self._thin: dict[str, float] = {}
        self._pending: dict[str, list[dict]] = {}  # each variant's thinned blocks not yet sent
        self._path: Path | None = None

    def _drain(self) -> None:
        while (item := self._queue.get()) is not None:
            if not self._broken:
                try:
                    self._conn.send(item)
                except OSError:  # the child is gone; finish() reports it
                    self._broken = True

    def _send(self, kind: str, **payload) -> None:
        self._queue.put((kind, payload))

    def begin(self, path: Path, **static) -> None:
        """Open the recording at ``path``; ``static``: the other arguments of ``VehicleRecording``."""
        self._path = Path(path)
        self._thin = {"scalar_hz": static.get("scalar_hz", 250.0), "view_hz": static.get("view_hz", 60.0),
                      "speed_m_s": static.get("speed_m_s", 0.0)}
        self._send("begin", path=str(path), **static)

    def block(self, name: str, first: int, time_s: np.ndarray, signals: Mapping[str, np.ndarray]) -> None:
        """Log samples ``first`` … of variant ``name``: ``time_s`` (s) and its signals (SI); only what
        the recording keeps is sent (``thin_block``), once ``CHUNK_ROWS`` rows are pending."""
        if np.size(time_s):
            pending = self._pending.setdefault(name, [])
            pending.append(thin_block(first, time_s, signals, **self._thin))
            if max(sum(part[key][0].size for part in pending) for key in ("series", "view")) >= CHUNK_ROWS:
                self._send_pending(name)

    def _send_pending(self, name: str) -> None:
        if pending := self._pending.pop(name, None):
            self._send("thinned", name=name, thinned=merge_thinned(pending))

    def end_variant(self, name: str, info: Mapping[str, float]) -> None:
        self._send_pending(name)
        self._send("end_variant", name=name, info=dict(info))

    def finish(self, metrics: Mapping[str, Mapping[str, object]], timeout_s: float = WRITE_TIMEOUT_S) -> None:
        """Complete the file; the child's error, if any, raised here. A child that neither answers
        nor ends within ``timeout_s`` (a full disk can block Rerun's writer for ever) is killed."""
        for name in list(self._pending):
            self._send_pending(name)
        self._send("finish", metrics={k: dict(v) for k, v in metrics.items()})
        self._queue.put(None)
        self._sender.join(timeout=timeout_s)
        error = "the recording process ended unexpectedly" if self._broken else ""
        try:
            start = time.monotonic()
            while not error and not self._conn.poll(0.2):
                if not self._proc.is_alive():
                    raise EOFError
                waited = time.monotonic() - start
                if waited > 1.0 and self._path is not None and _disk_full(self._path):
                    error = f"no space left on the disk of {self._path.parent}"  # Rerun's writer may hang on it
                elif waited > timeout_s:
                    error = f"no answer from the recording process within {timeout_s:g} s"
            if not error:
                error = self._conn.recv()
        except (EOFError, OSError):
            error = "the recording process ended unexpectedly"
        finally:
            self.close(wait=True)
        if error:
            raise RuntimeError(f"recording failed: {error}")

    def write(self, path: Path, *, results: Mapping[str, Result], metrics: Mapping[str, Mapping[str, object]],
              timeout_s: float = WRITE_TIMEOUT_S, **static) -> None:
        """The recording of finished runs (``results`` with traces), in one go."""
        self.begin(path, variants=list(results), **static)
        for name, res in results.items():
            self.block(name, 0, res.time, res.signals)
            self.end_variant(name, res.info)
        self.finish(metrics, timeout_s)

    def close(self, wait: bool = False) -> None:
        """End the child: after ``finish`` (``wait``) it is already leaving; otherwise the run
        failed and its file is of no use, so it is killed at once rather than waited for."""
        if self._sender.is_alive():  # a failed run: drop what is queued and stop the sender
            self._broken = True
            while True:
                try:
                    self._queue.get_nowait()
                except queue.Empty:
                    break
            self._queue.put(None)
            self._sender.join(timeout=2)
        self._conn.close()  # the child's recv() sees EOF and returns
        self._proc.join(timeout=2 if wait else 0.05)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout=2)


def _disk_full(path: Path) -> bool:
    import shutil

    try:
        return shutil.disk_usage(path.parent).free < 1 << 20
    except OSError:
        return False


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
    recording, error = None, ""
    while True:
        try:
            kind, payload = conn.recv()
        except EOFError:  # the run failed or the parent died: the parent removes the file
            return
        if error and kind != "finish":
            continue  # the first error is the one reported
        try:
            if kind == "begin":
                recording = VehicleRecording(Path(payload.pop("path")), **payload)
            elif kind == "thinned":
                recording.thinned(**payload)
            elif kind == "end_variant":
                recording.end_variant(**payload)
            elif kind == "finish":
                if not error:
                    recording.finish(**payload)
                conn.send(error)
                return
        except Exception as exc:  # noqa: BLE001  (reported to the parent, which raises it)
            error = f"{type(exc).__name__}: {exc}"
            if kind == "finish":
                conn.send(error)
                return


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
    ("roll_accel", "comfort/roll_accel", "roll acceleration", "rad/s²"),
    ("roll", "body/roll", "body roll", "rad"),
    ("seat_accel", "comfort/seat_accel", "seat acceleration", "m/s²"),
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
    ("eha_derated{c}", "eha/derated{c}", "thermal derating{c}", "on/off"),
    ("eha_bus_voltage{c}", "eha/bus_voltage{c}", "bus voltage{c}", "V"),
]


def _style(rec, path: str, label: str, colour, *, dashed: bool = False) -> None:
    import rerun as rr

    rec.log(path, rr.SeriesLines(colors=[colour], names=[label], widths=[1.0 if dashed else 1.5]), static=True)


def _columns(rec, path: str, time: np.ndarray, values: np.ndarray) -> None:
    import rerun as rr

    rec.send_columns(path, indexes=[rr.TimeColumn("sim_time", duration=time)],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, float)))


def _series(rec, path: str, time: np.ndarray, values: np.ndarray, name: str, colour, *, dashed=False) -> None:
    _style(rec, path, name, colour, dashed=dashed)
    _columns(rec, path, time, values)


def _limit_line(rec, path: str, t0: float, t1: float, value: float, name: str) -> None:
    _series(rec, path, np.array([t0, t1]), np.array([value, value]), name, (90, 90, 90), dashed=True)


def _every(first: int, n: int, stride: int) -> slice:
    """The samples of a block (global indices ``first`` … ``first + n``) whose global index is a
    multiple of ``stride``: decimating block by block gives what decimating the whole run gives."""
    return slice((-first) % stride, n, stride)


ALL_SUFFIXES = tuple(sorted({c for model in SUFFIXES.values() for c in model}))  # every model's corners


def thin_block(first: int, time_s: np.ndarray, signals: Mapping[str, np.ndarray], *, scalar_hz: float,
               view_hz: float, speed_m_s: float) -> dict:
    """What a recording keeps of a block of log samples ``first`` … (times ``time_s``, s): the series
    at ``scalar_hz``, the scene's poses at ``view_hz`` and the road under the wheels every 5 cm, each
    on the global sample grid (so thinning block by block equals thinning the whole run)."""
    time_s = np.asarray(time_s, float)
    dt = float(time_s[0]) / (first + 1)  # log sample k is at (k + 1)·dt

    def pick(stride: int, keys) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        keep = _every(first, time_s.size, stride)
        return time_s[keep], {k: np.asarray(signals[k])[keep] for k in keys if k in signals}

    suffixes = ALL_SUFFIXES
    series = [s.format(c=c) for s, *_ in VEHICLE_SERIES for c in suffixes] + ["body_accel_wk"]
    return {"series": pick(max(1, int(round(1.0 / (scalar_hz * dt)))), dict.fromkeys(series)),
            "view": pick(max(1, int(round(1.0 / (view_hz * dt)))),
                         ["body_height", "pitch", "roll", *("wheel_height" + c for c in suffixes)]),
            "road": pick(max(1, int(round(0.05 / max(speed_m_s * dt, 1e-9)))), ["road_height" + c for c in suffixes])}


def merge_thinned(parts: list[dict]) -> dict:
    """Consecutive blocks as ``thin_block`` returns them, as one: what thinning their samples
    together gives."""
    def joined(key: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        times, first = [part[key][0] for part in parts], parts[0][key][1]
        return np.concatenate(times), {k: np.concatenate([part[key][1][k] for part in parts]) for k in first}

    return {key: joined(key) for key in parts[0]}


class VehicleRecording:
    """A vehicle recording written block by block: every variant under ``/variants/<name>`` —
    series at ``scalar_hz``, the moving 3-D scene at ``view_hz`` — plus ``/scenario`` and
    ``/metrics`` text documents. Memory stays flat in the run's duration but for the road strip
    under the scene (a point every 5 cm: 24 bytes per 5 cm of road)."""

    def __init__(self, path: Path, *, scenario_name: str, scenario_text: str, model: str, variants: list[str],
                 eha_variants: Iterable[str], stroke_half_m: float, relief_pa: float | None, speed_m_s: float,
                 wheelbase_m: float, front_arm_m: float | None = None, wheels: list | None = None,
                 scalar_hz: float = 250.0, view_hz: float = 60.0) -> None:
        """``wheels``: each strut's (x, y) from the CG (m, x forward, y left; ``vehicle.corners``), where
        the wheels are drawn; default on the axles ``front_arm_m`` (default mid-wheelbase) ahead of and
        ``wheelbase_m`` − that behind the CG, on the centre line."""
        import rerun as rr

        self.model, self.variants, self.eha = model, list(variants), set(eha_variants)
        self.stroke, self.relief, self.speed, self.wheelbase = stroke_half_m, relief_pa, speed_m_s, wheelbase_m
        self.scalar_hz, self.view_hz = scalar_hz, view_hz
        front = wheelbase_m / 2 if front_arm_m is None else front_arm_m
        self.wheels = ([tuple(w) for w in wheels] if wheels is not None else
                       [(0.0, 0.0)] if model == "quarter_car" else [(front, 0.0), (-(wheelbase_m - front), 0.0)])
        self.rec = rr.RecordingStream(application_id="suspension", recording_id=scenario_name)
        self.rec.save(str(path), default_blueprint=blueprint(self.variants, self.eha, model,
                                                             wheelbase_m=0.0 if model == "quarter_car" else wheelbase_m))
        self.rec.log("/scenario", rr.TextDocument(f"```yaml\n{scenario_text}\n```", media_type=rr.MediaType.MARKDOWN),
                     static=True)
        self.state: dict[str, dict] = {}

    def _start(self, name: str, thinned: dict) -> dict:
        """A variant's first block: its series styles and static geometry."""
        import rerun as rr

        signals = thinned["series"][1]
        suffixes = list(SUFFIXES[self.model])
        index = self.variants.index(name)
        base, colour = f"/variants/{name}", variant_colour(name, index)
        st = {"base": base, "suffixes": suffixes, "y": index * VARIANT_SPACING_M, "road_points": [[] for _ in suffixes],
              "t0": None, "t1": None, "series": []}
        for signal, entity, label, unit in VEHICLE_SERIES:
            for c in (suffixes if "{c}" in signal else [""]):
                if signal.format(c=c) in signals:
                    path = f"{base}/{entity.format(c=c)}"
                    st["series"].append((signal.format(c=c), path))
                    _style(self.rec, path, f"{name} {label.format(c=c.replace('_', ' '))} [{unit}]", colour)
        st["series"].append(("body_accel_wk", f"{base}/comfort/body_accel_wk"))
        _style(self.rec, f"{base}/comfort/body_accel_wk", f"{name} body acceleration Wk [m/s²]", colour)
        # The body box spans the wheels (the CG, its origin, need not be mid-wheelbase or mid-track).
        xs, ys = [w[0] for w in self.wheels], [w[1] for w in self.wheels]
        self.rec.log(f"{base}/scene/body", rr.Boxes3D(centers=[[(max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2, 0.0]],
                                                      half_sizes=[[(max(xs) - min(xs) + 1.0) / 2,
                                                                   max(0.5, (max(ys) - min(ys) - 0.3) / 2), 0.15]],
                                                      colors=[colour]),
                     static=True)
        for c in suffixes:
            self.rec.log(f"{base}/scene/wheel{c}", rr.Ellipsoids3D(half_sizes=[[0.5, 0.15, 0.5]], colors=[(30, 30, 30)],
                                                                   fill_mode="solid"), static=True)
            self.rec.log(f"{base}/scene/actuator{c}", rr.Arrows3D.from_fields(colors=[(200, 200, 210)], radii=[0.04]),
                         static=True)
        self.state[name] = st
        return st

    def block(self, name: str, first: int, time_s: np.ndarray, signals: Mapping[str, np.ndarray]) -> None:
        """Samples ``first`` … of one variant: ``time_s`` (s) and its signals (``sim`` names, SI)."""
        if np.size(time_s):
            self.thinned(name, thin_block(first, time_s, signals, scalar_hz=self.scalar_hz, view_hz=self.view_hz,
                                          speed_m_s=self.speed))

    def thinned(self, name: str, thinned: dict) -> None:
        """A block as ``thin_block`` returns it."""
        import rerun as rr

        st = self.state.get(name) or self._start(name, thinned)
        t, series = thinned["series"]
        if t.size:
            st["t0"] = float(t[0]) if st["t0"] is None else st["t0"]
            st["t1"] = float(t[-1])
        for key, path in st["series"]:
            _columns(self.rec, path, t, series[key])
        # The road strip under each wheel (the rear wheel runs the wheelbase behind), logged at the end.
        t_road, road = thinned["road"]
        for k, c in enumerate(st["suffixes"]):
            wheel_x, wheel_y = self.wheels[k]
            behind = self.wheelbase if wheel_x < 0 else 0.0  # the rear wheels run the wheelbase behind
            xr = self.speed * t_road - behind + wheel_x
            st["road_points"][k].append(np.column_stack([xr, np.full(xr.size, st["y"] + wheel_y),
                                                         road["road_height" + c]]))
        t, view = thinned["view"]
        x, y = self.speed * t, st["y"]
        pitch = view["pitch"] if "pitch" in view else np.zeros_like(t)
        roll = view["roll"] if "roll" in view else np.zeros_like(t)
        body_z = 1.0 + view["body_height"]
        # The body turns by pitch about y, then roll about x: q = q_y(θ)·q_x(φ), as xyzw.
        cy, sy, cx, sx = np.cos(pitch / 2), np.sin(pitch / 2), np.cos(roll / 2), np.sin(roll / 2)
        quats = np.column_stack([cy * sx, sy * cx, -sy * sx, cy * cx])
        times = [rr.TimeColumn("sim_time", duration=t)]
        base = st["base"]
        self.rec.send_columns(f"{base}/scene/body", indexes=times,
                              columns=rr.Transform3D.columns(translation=np.column_stack([x, np.full_like(t, y), body_z]),
                                                             quaternion=quats))
        for k, c in enumerate(st["suffixes"]):
            wheel_x, wheel_y = self.wheels[k]
            wz = 0.5 + view["wheel_height" + c]
            wx = x + wheel_x * np.cos(pitch)
            wy = np.full_like(t, y) + wheel_y * np.cos(roll)
            self.rec.send_columns(f"{base}/scene/wheel{c}", indexes=times,
                                  columns=rr.Transform3D.columns(translation=np.column_stack([wx, wy, wz])))
            top = np.column_stack([wx, wy, body_z - wheel_x * np.sin(pitch) + wheel_y * np.sin(roll) * np.cos(pitch)
                                   - 0.15])
            bottom = np.column_stack([wx, wy, wz])
            self.rec.send_columns(f"{base}/scene/actuator{c}", indexes=times,
                                  columns=rr.Arrows3D.columns(origins=top, vectors=bottom - top))

    def end_variant(self, name: str, info: Mapping[str, float]) -> None:
        """The variant's limit lines (over its whole time) and its road strip."""
        import rerun as rr

        st = self.state[name]
        base, t0, t1 = st["base"], st["t0"], st["t1"]
        for sign in (1, -1):
            side = "plus" if sign > 0 else "minus"
            _limit_line(self.rec, f"{base}/suspension/stroke_limit_{side}", t0, t1, sign * self.stroke, "end stop [m]")
            if self.relief is not None and name in self.eha:
                _limit_line(self.rec, f"{base}/eha/relief_{side}", t0, t1, sign * self.relief, "relief pressure [Pa]")
        for k, c in enumerate(st["suffixes"]):
            static = info.get("tyre_load_static_corner_n" + c, info["tyre_load_static_n"] / len(st["suffixes"]))
            _limit_line(self.rec, f"{base}/tyre/static_load{c}", t0, t1, static, "static tyre load [N]")
            self.rec.log(f"{base}/scene/road{c}", rr.LineStrips3D([np.concatenate(st["road_points"][k])],
                                                                  colors=[(70, 70, 70)], radii=[0.15]), static=True)
        st["road_points"] = []

    def finish(self, metrics: Mapping[str, Mapping[str, object]]) -> None:
        import rerun as rr

        self.rec.log("/metrics", rr.TextDocument(metrics_markdown(metrics), media_type=rr.MediaType.MARKDOWN),
                     static=True)
        self.rec.flush()
        self.rec.disconnect()


def view_contents(variants: Iterable[str], eha_variants: Iterable[str], model: str) -> dict[str, list[str]]:
    """Each view of the default blueprint and the entity paths it shows: exact paths, or a prefix with
    a trailing ``/**`` (the only wildcard Rerun's query expressions support). The actuator panels
    show the front (or only) corner; the full car adds a panel per corner of its travel, tyre load
    and motor torque."""
    variants, eha_variants = list(variants), list(eha_variants)
    suffixes = SUFFIXES[model]
    c = suffixes[0]
    views = {
        "vehicle": [f"/variants/{v}/scene/**" for v in variants],
        "body acceleration": [f"/variants/{v}/comfort/body_accel" for v in variants],
        "body acceleration, Wk weighted": [f"/variants/{v}/comfort/body_accel_wk" for v in variants],
        "suspension travel (end stops dashed)": [f"/variants/{v}/suspension/**" for v in variants],
        "tyre load": [f"/variants/{v}/tyre/**" for v in variants],
        "force: demand vs delivered": [f"/variants/{v}/force/**" for v in variants if v != "passive"],
        "motor torque and limit": [f"/variants/{v}/eha/torque{c}" for v in eha_variants]
        + [f"/variants/{v}/eha/torque_limit{c}" for v in eha_variants],
        "motor current": [f"/variants/{v}/eha/current{c}" for v in eha_variants],
        "load pressure (relief dashed)": [f"/variants/{v}/eha/pressure{c}" for v in eha_variants]
        + [f"/variants/{v}/eha/relief_{side}" for v in eha_variants for side in ("plus", "minus")],
        "electrical power": [f"/variants/{v}/eha/electrical_power{c}" for v in eha_variants],
        "winding temperature": [f"/variants/{v}/eha/winding_temperature{c}" for v in eha_variants],
        "bus voltage": [f"/variants/{v}/eha/bus_voltage{c}" for v in eha_variants],
    }
    if model == "full_car":
        views["roll acceleration"] = [f"/variants/{v}/comfort/roll_accel" for v in variants]
        views["seat acceleration"] = [f"/variants/{v}/comfort/seat_accel" for v in variants]
        for corner in suffixes:
            views[f"corner {corner[1:]}: travel, tyre load, motor torque"] = (
                [f"/variants/{v}/suspension/travel{corner}" for v in variants]
                + [f"/variants/{v}/tyre/load{corner}" for v in variants]
                + [f"/variants/{v}/eha/torque{corner}" for v in eha_variants])
    return views


def blueprint(variants: Iterable[str], eha_variants: Iterable[str], model: str, wheelbase_m: float = 0.0):
    """3-D view, a comfort panel and an actuator panel (and on the full car a panel per corner); the
    scenario and metrics as text.

    The 3-D eye tracks the first variant's body, from the side and a little behind and above, with
    every variant's car (side by side, ``VARIANT_SPACING_M`` apart) in frame as the road passes. A
    legend shows in the body-acceleration panel only (the variants' colours are the same in every
    panel); elsewhere the series are named on hover."""
    import rerun.blueprint as rrb

    variants = list(variants)
    views = view_contents(variants, eha_variants, model)

    def plot(title: str):
        # One legend names the variants' colours (the same in every panel); the others would cover
        # their traces, which are named on hover.
        return rrb.TimeSeriesView(name=title, origin="/", contents=[f"+ {p}" for p in views[title]],
                                  plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop,
                                                             visible=title == "body acceleration"))

    comfort_titles = ["body acceleration", "body acceleration, Wk weighted"]
    if model == "full_car":
        comfort_titles += ["roll acceleration", "seat acceleration"]
    comfort = rrb.Vertical(*(plot(t) for t in comfort_titles + ["suspension travel (end stops dashed)", "tyre load"]),
                           name="comfort")
    actuator = rrb.Vertical(*(plot(t) for t in ("force: demand vs delivered", "motor torque and limit",
                                                "motor current", "load pressure (relief dashed)",
                                                "electrical power", "winding temperature", "bus voltage")),
                            name="actuator")
    scene = rrb.Vertical(rrb.Spatial3DView(name="vehicle", origin="/", contents=[f"+ {p}" for p in views["vehicle"]],
                                           eye_controls=_eye(variants, wheelbase_m)),
                         rrb.Tabs(rrb.TextDocumentView(name="metrics", origin="/metrics"),
                                  rrb.TextDocumentView(name="scenario", origin="/scenario")),
                         row_shares=[3, 1])
    columns = [scene, comfort, actuator]
    if model == "full_car":
        columns.append(rrb.Grid(*(plot(t) for t in views if t.startswith("corner ")), grid_columns=2, name="corners"))
    return rrb.Blueprint(rrb.Horizontal(*columns, column_shares=[2] * len(columns)), collapse_panels=True)


def _eye(variants: list[str], wheelbase_m: float):
    """The 3-D eye on the first variant's car, or None (Rerun's default framing) with a rerun-sdk
    older than 0.27, whose ``EyeControls3D`` has no position, target or tracked entity."""
    import inspect

    import rerun.blueprint as rrb

    if "tracking_entity" not in inspect.signature(rrb.EyeControls3D.__init__).parameters:
        return None
    middle = (len(variants) - 1) * VARIANT_SPACING_M / 2
    distance = 8.0 + wheelbase_m + 3.0 * len(variants)
    return rrb.EyeControls3D(position=[-0.5 * distance, middle - 1.2 * distance, 0.45 * distance],
                             look_target=[0.0, middle, 0.8], eye_up=[0.0, 0.0, 1.0],
                             tracking_entity=f"/variants/{variants[0]}/scene/body")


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


def write_vehicle_recording(path: Path, *, results: Mapping[str, Result], metrics: Mapping[str, Mapping[str, object]],
                            **static) -> None:
    """One recording of every variant of finished runs (``results`` with traces), at ``path``;
    ``static``: the other arguments of ``VehicleRecording``."""
    recording = VehicleRecording(path, variants=list(results), **static)
    for name, res in results.items():
        signals = res.signals
        if "body_accel_wk" not in signals:
            signals = {**signals, "body_accel_wk": weighted(res["body_accel"], 1.0 / res.dt, "Wk")}
        recording.block(name, 0, res.time, signals)
        recording.end_variant(name, res.info)
    recording.finish(metrics)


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

    def plot(title_: str, *leaves: str):
        return rrb.TimeSeriesView(name=title_, origin="/",
                                  contents=[f"+ /variants/{n}/{leaf}" for n in names for leaf in leaves])

    bp = rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(plot("position", "position/**"), plot("tracking error", "position/error"), name="tracking"),
        rrb.Vertical(plot("motor torque", "eha/torque", "eha/torque_limit_plus", "eha/torque_limit_minus"), plot("motor speed", "eha/speed"),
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
