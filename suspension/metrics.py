"""Ride-comfort and actuator metrics from a result's traces (SI units, plain float mappings).

Frequency weighting after ISO 2631-1:1997 Annex A: the analogue chain of band limiting
(high-pass f1, low-pass f2), acceleration-velocity transition (f3, f4, Q4) and upward step
(f5, Q5, f6, Q6), implemented from its definition; the digital filter is its bilinear transform
with the poles' frequencies prewarped, and must match |W(f)| within ±2 % from 0.5 to 80 Hz at
sample rates of 1 kHz and above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Mapping

import numpy as np

if TYPE_CHECKING:
    from .eha.model import BusAccount, DutyAccount, EnergyAccount

# ISO 2631-1 Table A.2: f in Hz; None = section absent. Wk: vertical (z), Wd: horizontal (x, y),
# We: rotational (roll, pitch, yaw), each at the seat.
WEIGHTINGS: dict[str, dict[str, float | None]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "q4": 0.63, "f5": 2.37, "q5": 0.91, "f6": 3.35, "q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "q4": 0.63, "f5": None, "q5": None, "f6": None, "q6": None},
    "We": {"f1": 0.4, "f2": 100.0, "f3": 1.0, "f4": 1.0, "q4": 0.63, "f5": None, "q5": None, "f6": None, "q6": None},
}

# ISO 2631-1 Annex C: comfort reactions for the overall weighted RMS (m/s²); the standard's bands
# overlap, so each label is assigned up to the upper end of the band below it.
COMFORT_LABELS = ((0.315, "not uncomfortable"), (0.63, "a little uncomfortable"), (1.0, "fairly uncomfortable"),
                  (1.6, "uncomfortable"), (2.5, "very uncomfortable"), (math.inf, "extremely uncomfortable"))


@dataclass
class Result:
    """Time (s, shape (n,)) and named signals (SI, each shape (n,)), scalar facts of the run and,
    from a simulation, its metrics accumulated as it ran."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    info: dict[str, float]
    metrics: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    @property
    def dt(self) -> float:
        return float(self.time[1] - self.time[0])


def _analogue_sections(weighting: str) -> list[tuple[list[float], list[float]]]:
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    p = WEIGHTINGS[weighting]
    w = {k: 2 * math.pi * v for k, v in p.items() if k.startswith("f") and v is not None}
    q1 = q2 = 1 / math.sqrt(2)
    sections = [
        ([1.0, 0.0, 0.0], [1.0, w["f1"] / q1, w["f1"] ** 2]),  # high-pass, band limit
        ([w["f2"] ** 2], [1.0, w["f2"] / q2, w["f2"] ** 2]),  # low-pass, band limit
        # acceleration-velocity transition: (1 + s/ω3) / (1 + s/(Q4·ω4) + s²/ω4²)
        ([w["f4"] ** 2 / w["f3"], w["f4"] ** 2], [1.0, w["f4"] / p["q4"], w["f4"] ** 2]),
    ]
    if p["f5"] is not None:  # upward step
        sections.append(([1.0, w["f5"] / p["q5"], w["f5"] ** 2], [1.0, w["f6"] / p["q6"], w["f6"] ** 2]))
    return sections


def weighting_gain(frequency_hz: np.ndarray | float, weighting: str = "Wk") -> np.ndarray | float:
    """|W(f)| of the standard's analogue definition (dimensionless)."""
    f = np.asarray(frequency_hz, float)
    s = 2j * np.pi * f
    h = np.ones_like(s)
    for num, den in _analogue_sections(weighting):
        h = h * np.polyval(num, s) / np.polyval(den, s)
    out = np.abs(h)
    return float(out) if out.ndim == 0 else out


@lru_cache(maxsize=32)
def weighting_sos(fs_hz: float, weighting: str = "Wk") -> np.ndarray:
    """Digital second-order sections of the weighting at sample rate ``fs_hz``."""
    if fs_hz < 1000.0:
        raise ValueError(f"weighting filters need a sample rate of at least 1000 Hz, got {fs_hz:g}")
    sos = []
    for num, den in _analogue_sections(weighting):
        # Prewarp: scale the section's frequencies so its natural frequency maps exactly.
        w0 = math.sqrt(den[-1])
        warp = 2 * fs_hz * math.tan(w0 / (2 * fs_hz)) / w0
        n = len(den) - 1
        # H(s/warp): the coefficient of s^j is divided by warp^j.
        num_w = [c / warp ** (len(num) - 1 - k) for k, c in enumerate(num)]
        den_w = [c / warp ** (n - k) for k, c in enumerate(den)]
        b, a = _bilinear_biquad(num_w, fs_hz), _bilinear_biquad(den_w, fs_hz)
        sos.append([c / a[0] for c in b + a])
    return np.array(sos)


def _bilinear_biquad(poly_s: list[float], fs_hz: float) -> list[float]:
    """Coefficients in z⁻¹ of (z+1)²·P(s) at s = 2·fs·(z−1)/(z+1), for P of degree ≤ 2."""
    p2, p1, p0 = [0.0] * (3 - len(poly_s)) + list(poly_s)
    k = 2.0 * fs_hz
    return [p2 * k * k + p1 * k + p0, 2.0 * (p0 - p2 * k * k), p2 * k * k - p1 * k + p0]


def sosfilt(sos: np.ndarray, x: np.ndarray, zi: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Cascade of biquads, transposed direct form II — the recursion of ``scipy.signal.sosfilt``,
    bit for bit (``step.biquad_cascade``, compiled when numba is there), without the 0.8 s import
    of ``scipy.signal``. Returns the output and the final state (n_sections, 2)."""
    from . import engine

    x = np.ascontiguousarray(x, float)
    state = np.zeros((len(sos), 2)) if zi is None else np.array(zi, float)
    y = np.empty_like(x)
    engine.fastest().biquad_cascade(np.ascontiguousarray(sos, float), x, state, y)
    return y, state


def weighted(accel: np.ndarray, fs_hz: float, weighting: str = "Wk") -> np.ndarray:
    """Frequency-weighted acceleration (m/s²), causal filter from rest."""
    return sosfilt(weighting_sos(float(fs_hz), weighting), accel)[0]


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def vdv(x: np.ndarray, dt: float) -> float:
    """Vibration dose value (∫x⁴ dt)^¼, m/s^1.75."""
    return float(np.sum(np.asarray(x) ** 4) * dt) ** 0.25


def mtvv(x: np.ndarray, dt: float, window_s: float = 1.0) -> float:
    """Maximum transient vibration value: the peak of the running RMS over ``window_s`` (m/s²)."""
    n = max(1, int(round(window_s / dt)))
    if x.size < n:
        return rms(x)
    c = np.concatenate([[0.0], np.cumsum(np.square(x))])
    return float(np.sqrt(np.max(c[n:] - c[:-n]) / n))


def comfort_label(weighted_rms: float) -> str:
    for upper, label in COMFORT_LABELS:
        if weighted_rms < upper:
            return label
    return COMFORT_LABELS[-1][1]


# ISO 2631-1:1997 §6.3: where a signal passes any of these, the basic evaluation (the weighted RMS,
# and so the Annex C label read from it) may understate it, and the running RMS (MTVV, Eq. 9) and
# the fourth-power dose (VDV, Eq. 10) are to be reported with it: shocks such as bumps and potholes.
BASIC_METHOD_LIMITS = {"crest factor": 9.0, "MTVV/a_w": 1.5, "VDV/(a_w·T^¼)": 1.75}


def basic_method_exceeded(metrics: dict, duration_s: float, prefix: str = "body_accel") -> dict[str, float]:
    """The ISO 2631-1 §6.3 ratios of one channel's metrics (``prefix``: body_accel, seat_accel)
    that pass ``BASIC_METHOD_LIMITS``, by name; empty where the basic method suffices."""
    aw = metrics[f"{prefix}_wk_rms"]
    if not aw > 0:
        return {}
    ratios = {"crest factor": metrics[f"{prefix}_crest_factor"], "MTVV/a_w": metrics[f"{prefix}_mtvv"] / aw,
              "VDV/(a_w·T^¼)": metrics[f"{prefix}_vdv"] / (aw * duration_s ** 0.25)}
    return {name: value for name, value in ratios.items() if value > BASIC_METHOD_LIMITS[name]}


class _Channel:
    """Streaming statistics of one acceleration signal: raw RMS and peak, weighted RMS, VDV,
    crest factor and MTVV (1 s running RMS), exact across block boundaries (``step.comfort_block``,
    compiled when numba is there)."""

    def __init__(self, fs_hz: float, weighting: str, window_s: float = 1.0) -> None:
        from . import records

        self.sos = np.ascontiguousarray(weighting_sos(float(fs_hz), weighting))
        self.zi = np.zeros((self.sos.shape[0], 2))
        self.last_weighted = np.zeros(0)  # the latest block's weighted signal, for runs that keep traces
        self.dt = 1.0 / fs_hz
        self.window = max(1, int(round(window_s * fs_hz)))
        self.tail = np.zeros(self.window - 1)  # the last aw² values, for the windows that span blocks
        self.stats = np.zeros(1, records.COMFORT)
        self.running = np.empty(0)  # scratch for the MTVV's running sums (``comfort_block``)

    def update(self, a: np.ndarray) -> None:
        from . import engine

        a = np.ascontiguousarray(a, float)
        self.last_weighted = np.empty_like(a)
        if self.running.shape[0] < self.window + a.shape[0]:
            self.running = np.empty(self.window + a.shape[0])
        engine.fastest().comfort_block(self.sos, self.zi, a, self.last_weighted, self.tail, self.window,
                                       self.stats[0], self.running)

    def finish(self, prefix: str, w: str) -> dict[str, float]:
        st = self.stats[0]
        n = int(st["n"])
        aw_rms = math.sqrt(st["sum_w_sq"] / n)
        mtvv_value = math.sqrt(st["mtvv_sq"]) if n >= self.window else aw_rms
        return {
            f"{prefix}_rms": math.sqrt(st["sum_sq"] / n),
            f"{prefix}_{w}_rms": aw_rms,
            f"{prefix}_vdv": float(st["sum_w4"] * self.dt) ** 0.25,
            f"{prefix}_crest_factor": float(st["peak_w"] / aw_rms) if aw_rms > 0 else 0.0,
            f"{prefix}_mtvv": mtvv_value,
            f"{prefix}_peak": float(st["peak"]),
        }


class ComfortBank:
    """The comfort channels of a fleet's cars as rows of arrays, which one compiled call
    (``step.comfort_channels``) updates from the fleet's log, a block at a time: one call per block
    where each channel's ``update`` was a Python call (in a sweep's worker thread, holding the GIL
    that the other threads' fleets wait for). The channels keep views of their rows, so each one's
    ``finish`` reads its figures as before; the arithmetic is ``comfort_block``'s, on the same
    numbers. ``channels``: (car, its log row, channel), the channels still unused."""

    def __init__(self, channels: list[tuple[int, int, _Channel]]) -> None:
        from . import records

        (window,) = {channel.window for _, _, channel in channels}  # one log rate: one MTVV window
        n, most = len(channels), max(channel.sos.shape[0] for _, _, channel in channels)
        self.window = window
        self.car = np.array([car for car, _, _ in channels], np.int64)
        self.row = np.array([row for _, row, _ in channels], np.int64)
        self.sections = np.array([channel.sos.shape[0] for _, _, channel in channels], np.int64)
        self.sos = np.zeros((n, most, 6))
        self.state = np.zeros((n, most, 2))
        self.tail = np.zeros((n, window - 1))
        self.stats = np.zeros(n, records.COMFORT)
        self.aw = self.running = np.zeros(0)
        for c, (_, _, channel) in enumerate(channels):
            k = self.sections[c]
            self.sos[c, :k] = channel.sos
            self.state[c, :k], self.tail[c], self.stats[c] = channel.zi, channel.tail, channel.stats[0]
            channel.zi, channel.tail, channel.stats = self.state[c, :k], self.tail[c], self.stats[c:c + 1]

    def update(self, log: np.ndarray, start: int, m: int) -> None:
        """Samples ``start`` … ``start + m`` of every channel's row of ``log`` (car × row × sample)."""
        from . import engine

        if self.aw.shape[0] < m:
            self.aw, self.running = np.zeros(m), np.zeros(self.window + m)
        engine.fastest().comfort_channels(self.sos, self.sections, self.state, log, self.car, self.row, start, m,
                                          self.aw, self.tail, self.window, self.stats, self.running)


@dataclass
class StrutTotals:
    """Sums over every physics step of one strut corner: its travel (m) and its tyre's load (N)."""

    steps: float = 0.0
    travel_sq: float = 0.0  # Σ x², m²
    travel_peak: float = 0.0  # max |x|, m
    end_stop_steps: float = 0.0  # steps that end with |x| ≥ END_STOP_FRACTION · stroke
    tyre_dynamic_sq: float = 0.0  # Σ (F − F_static)², N²
    liftoff_steps: float = 0.0  # steps that end with the tyre off the road (F ≤ 0)


@dataclass
class CarTotals:
    """Whole-car sums and extremes over every step. An acceleration here is a physics step's mean,
    its velocity change over the step divided by the step (exact, impact sub-steps included)."""

    body_accel_sq: float = 0.0  # Σ a² of the body's vertical acceleration at its CG, (m/s²)²
    body_accel_peak: float = 0.0  # max |a|, m/s²
    pitch_accel_sq: float = 0.0  # Σ of the squared pitch acceleration, (rad/s²)²
    roll_accel_sq: float = 0.0  # Σ of the squared roll acceleration, (rad/s²)² (full car)
    roll_sq: float = 0.0  # Σ of the squared roll angle, rad² (full car)
    power_peak: float = -math.inf  # max over EHA steps of the motors' summed electrical power, W


@dataclass(frozen=True)
class Motor:
    """One actuator's accounts at the end of a run, and its torque constant (N·m/A)."""

    duty: "DutyAccount"
    energy: "EnergyAccount"
    torque_constant_nm_per_a: float


END_STOP_FRACTION = 0.999  # |travel| at or beyond this share of the half-stroke counts as "at the end stop"

# Per-corner metrics and how the car-level figure is formed from them on a car with several corners.
CORNER_WORST = ("suspension_travel_rms", "suspension_travel_max", "end_stop_time_fraction", "tyre_load_rms",
                "tyre_load_rms_ratio", "tyre_liftoff_fraction", "motor_torque_peak_nm", "motor_torque_rms_nm",
                "motor_current_peak_a", "motor_current_rms_a", "current_limit_time_fraction",
                "speed_limit_time_fraction", "speed_reference_clamped_fraction", "pressure_peak_pa",
                "relief_active_fraction", "winding_temperature_peak_c", "derated_time_fraction")
CORNER_SUMMED = ("energy_electrical_j", "energy_regenerated_j", "inverter_loss_j")
# An actuator's electrical figures. The ideal actuator has no electrical model: its 0 is no energy
# cost, so tables show "–" and the sweep report's Pareto front leaves it out (its metrics keep 0.0).
ELECTRICAL = ("energy_electrical_j", "energy_regenerated_j", "power_mean_w", "power_peak_w", "inverter_loss_j")


def priced(kind: str, key: str) -> bool:
    """Whether ``key`` means what it says for a variant of ``kind`` (passive, ideal or eha)."""
    return not (kind == "ideal" and key in ELECTRICAL)


def strut_metrics(t: StrutTotals, tyre_static_n: float) -> dict[str, float]:
    """Travel and tyre-load figures of one corner from its per-step totals."""
    load_rms = math.sqrt(t.tyre_dynamic_sq / t.steps)
    return {"suspension_travel_rms": math.sqrt(t.travel_sq / t.steps), "suspension_travel_max": t.travel_peak,
            "end_stop_time_fraction": t.end_stop_steps / t.steps, "tyre_load_rms": load_rms,
            "tyre_load_rms_ratio": load_rms / tyre_static_n, "tyre_liftoff_fraction": t.liftoff_steps / t.steps}


def motor_metrics(m: Motor) -> dict[str, float]:
    """One actuator's figures from its per-EHA-step duty and energy accounts."""
    d, kt = m.duty, m.torque_constant_nm_per_a
    current_rms = math.sqrt(d.current_sq / d.steps)
    return {"energy_electrical_j": m.energy.electrical_in, "energy_regenerated_j": d.regenerated,
            "inverter_loss_j": d.inverter_loss,
            "power_peak_w": d.power_peak,
            "motor_torque_peak_nm": kt * d.current_peak, "motor_torque_rms_nm": kt * current_rms,
            "motor_current_peak_a": d.current_peak, "motor_current_rms_a": current_rms,
            "current_limit_time_fraction": d.current_limit_steps / d.steps,
            "speed_limit_time_fraction": d.speed_limit_steps / d.steps,
            "speed_reference_clamped_fraction": d.speed_reference_clamped_steps / d.steps,
            "pressure_peak_pa": d.pressure_peak, "relief_active_fraction": d.relief_steps / d.steps,
            "winding_temperature_peak_c": d.temperature_peak, "derated_time_fraction": d.derated_steps / d.steps,
            "eha_energy_residual_fraction": m.energy.residual_fraction}


class MetricsAccumulator:
    """Vehicle and actuator metrics of a run.

    Weighted comfort figures (Wk/Wd RMS, VDV, MTVV, crest factor) are streamed from the log
    (``update``, block by block): the body's vertical acceleration (and pitch acceleration) as the
    mean over each log interval, through the ISO 2631-1 filters at ``log_hz``. Everything else
    comes, in ``finish``, from totals kept at every physics step (unweighted acceleration RMS and
    peak, travel, tyre load) or every EHA step (the motors' duty and energy accounts), so no figure
    depends on where the log's samples fall. Memory does not grow with duration.
    """

    def __init__(self, fs_hz: float) -> None:
        self.fs = fs_hz
        self.body = _Channel(fs_hz, "Wk")
        # By signal: its channels, each (weighting, the metric's prefix); made at the first block.
        self.rotations: dict[str, list[tuple[str, _Channel]]] = {}
        self.seat: _Channel | None = None

    # The body's rotations through ISO 2631-1's rotational weighting We (rad/s²), and the pitch
    # also through Wd (the figure reported before We was: ``pitch_accel_wd_rms``).
    ROTATION_WEIGHTINGS = {"pitch_accel": ("Wd", "We"), "roll_accel": ("We",)}

    SIGNALS = ("body_accel", *ROTATION_WEIGHTINGS, "seat_accel")  # what ``update`` reads, where present

    def channels(self, name: str) -> list[_Channel]:
        """The channels that signal ``name`` (one of ``SIGNALS``) feeds, made at its first use."""
        if name == "body_accel":
            return [self.body]
        if name == "seat_accel":
            if self.seat is None:
                self.seat = _Channel(self.fs, "Wk")
            return [self.seat]
        weightings = self.ROTATION_WEIGHTINGS[name]
        return [c for _, c in self.rotations.setdefault(name, [(w, _Channel(self.fs, w)) for w in weightings])]

    def update(self, s: Mapping[str, np.ndarray]) -> None:
        """``s["body_accel"]`` (and ``s["pitch_accel"]`` on a car that pitches, ``s["roll_accel"]``
        and ``s["seat_accel"]``, the vertical acceleration at the seat, on the full car): interval
        means."""
        for name in self.SIGNALS:
            if name in s:
                for channel in self.channels(name):
                    channel.update(s[name])

    def finish(self, struts: list[StrutTotals], tyre_static_n: list[float], car: CarTotals, duration_s: float,
               motors: list[Motor] | None = None, suffixes: list[str] | tuple[str, ...] = ("",),
               bus: "BusAccount | None" = None) -> dict[str, float]:
        """Every metric key (SI). Corners carry ``suffixes``; with more than one corner, the
        car-level key is the worst corner (``CORNER_WORST``) or the sum (``CORNER_SUMMED``).
        ``bus``: the motors' DC bus (``eha.model.BusAccount``)."""
        out = self.body.finish("body_accel", "wk")
        steps = struts[0].steps
        out["body_accel_rms"] = math.sqrt(car.body_accel_sq / steps)
        out["body_accel_peak"] = car.body_accel_peak
        corners = [strut_metrics(t, f) for t, f in zip(struts, tyre_static_n)]
        if motors:
            for c, m in zip(corners, motors):
                c.update(motor_metrics(m))
        out.update({k: max(c[k] for c in corners) for k in CORNER_WORST if k in corners[0]})
        if "pitch_accel" in self.rotations:
            out["pitch_accel_rms"] = math.sqrt(car.pitch_accel_sq / steps)
        for name, channels in self.rotations.items():
            for weighting, channel in channels:
                key = f"{name}_{weighting.lower()}_rms"
                out[key] = channel.finish(name, weighting.lower())[key]
        if self.seat is not None:  # the full car: roll, and the comfort figures at the seat
            out["roll_accel_rms"] = math.sqrt(car.roll_accel_sq / steps)
            out["roll_angle_rms"] = math.sqrt(car.roll_sq / steps)
            seat = self.seat.finish("seat_accel", "wk")
            out.update({key: seat[key] for key in ("seat_accel_wk_rms", "seat_accel_vdv", "seat_accel_mtvv",
                                                   "seat_accel_crest_factor")})
        out["comfort_label"] = comfort_label(out["body_accel_wk_rms"])  # type: ignore[assignment]
        out.update({k: sum(c[k] for c in corners) if motors else 0.0 for k in CORNER_SUMMED})
        out["power_mean_w"] = out["energy_electrical_j"] / duration_s
        out["power_peak_w"] = car.power_peak if motors else 0.0
        if motors:
            out["eha_energy_residual_fraction"] = max(c["eha_energy_residual_fraction"] for c in corners)
        if motors and bus is not None:
            out.update({"bus_voltage_min_v": bus.voltage_min, "bus_energy_j": bus.energy_source,
                        "braking_resistor_energy_j": bus.energy_braking, "bus_source_loss_j": bus.loss_source,
                        "battery_loss_j": bus.loss_battery, "bus_energy_residual_fraction": bus.residual_fraction,
                        "bus_overload_fraction": bus.overload_fraction})
        if len(corners) > 1:
            for suffix, c in zip(suffixes, corners):
                for key, value in c.items():
                    if key != "eha_energy_residual_fraction":
                        out[key + suffix] = value
        return out


def comfort_metrics(result: Result, accel: str = "body_accel", prefix: str = "body_accel",
                    weighting: str = "Wk") -> dict[str, float]:
    """RMS, weighted RMS, VDV, crest factor and MTVV of one acceleration signal."""
    channel = _Channel(1.0 / result.dt, weighting)
    channel.update(result[accel])
    return channel.finish(prefix, weighting.lower())


@lru_cache(maxsize=8)
def _metric_names(model: str, motors: bool) -> tuple[str, ...]:
    from .eha.model import BusAccount, DutyAccount, EnergyAccount  # the accounts a run hands to finish()
    from .signals import SUFFIXES, comfort_rows

    suffixes = SUFFIXES[model]
    acc = MetricsAccumulator(1000.0)
    acc.update({name: np.zeros(1) for name in comfort_rows(model)})
    struts = [StrutTotals(steps=1.0) for _ in suffixes]
    motor = [Motor(DutyAccount(steps=1.0), EnergyAccount(), 1.0) for _ in suffixes] if motors else None
    out = acc.finish(struts, [1.0] * len(suffixes), CarTotals(), 1.0, motor, suffixes, BusAccount(voltage_min=1.0))
    return tuple(k for k, v in out.items() if isinstance(v, float))


def metric_names(model: str, eha: bool) -> list[str]:
    """The numeric metric keys a run of ``model`` reports, with (``eha``) or without actuator figures:
    the keys ``MetricsAccumulator.finish`` makes, so there is one list."""
    return list(_metric_names(model, eha))
