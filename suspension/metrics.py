"""Ride-comfort and actuator metrics from a result's traces (SI units, plain float mappings).

Frequency weighting after ISO 2631-1:1997 Annex A: the analogue chain of band limiting
(high-pass f1, low-pass f2), acceleration-velocity transition (f3, f4, Q4) and upward step
(f5, Q5, f6, Q6), implemented from its definition; the digital filter is its bilinear transform
with the poles' frequencies prewarped, and must match |W(f)| within ±2 % from 0.5 to 80 Hz at
sample rates of 1 kHz and above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Mapping

import numpy as np
from scipy import signal

# ISO 2631-1 Table A.2: f in Hz; None = section absent.
WEIGHTINGS: dict[str, dict[str, float | None]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "q4": 0.63, "f5": 2.37, "q5": 0.91, "f6": 3.35, "q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "q4": 0.63, "f5": None, "q5": None, "f6": None, "q6": None},
}

# ISO 2631-1 Annex C: comfort reactions for the overall weighted RMS (m/s²); the standard's bands
# overlap, so each label is assigned up to the upper end of the band below it.
COMFORT_LABELS = ((0.315, "not uncomfortable"), (0.63, "a little uncomfortable"), (1.0, "fairly uncomfortable"),
                  (1.6, "uncomfortable"), (2.5, "very uncomfortable"), (math.inf, "extremely uncomfortable"))


@dataclass
class Result:
    """Time (s, shape (n,)) and named signals (SI, each shape (n,)), plus scalar facts of the run."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    info: dict[str, float]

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
        b, a = signal.bilinear(num_w, den_w, fs_hz)
        b = np.pad(b, (3 - len(b), 0)) if len(b) < 3 else b
        a = np.pad(a, (3 - len(a), 0)) if len(a) < 3 else a
        sos.append(np.concatenate([b / a[0], a / a[0]]))
    return np.array(sos)


def weighted(accel: np.ndarray, fs_hz: float, weighting: str = "Wk") -> np.ndarray:
    """Frequency-weighted acceleration (m/s²), causal filter from rest."""
    return signal.sosfilt(weighting_sos(float(fs_hz), weighting), accel)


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


def comfort_metrics(result: Result, accel: str = "body_accel", prefix: str = "body_accel",
                    weighting: str = "Wk") -> dict[str, float]:
    """RMS, weighted RMS, VDV, crest factor and MTVV of one acceleration signal."""
    a = result[accel]
    aw = weighted(a, 1.0 / result.dt, weighting)
    w = weighting.lower()
    aw_rms = rms(aw)
    return {
        f"{prefix}_rms": rms(a),
        f"{prefix}_{w}_rms": aw_rms,
        f"{prefix}_vdv": vdv(aw, result.dt),
        f"{prefix}_crest_factor": float(np.max(np.abs(aw)) / aw_rms) if aw_rms > 0 else 0.0,
        f"{prefix}_mtvv": mtvv(aw, result.dt),
        f"{prefix}_peak": float(np.max(np.abs(a))),
    }


def vehicle_metrics(result: Result) -> dict[str, float]:
    """Comfort, travel, tyre-load (and pitch, where present) metrics of a vehicle run."""
    out = comfort_metrics(result)
    travel = result["suspension_travel"]
    stroke = result.info.get("stroke_half_m", math.inf)
    out["suspension_travel_rms"] = rms(travel)
    out["suspension_travel_max"] = float(np.max(np.abs(travel)))
    out["end_stop_time_fraction"] = float(np.mean(np.abs(travel) >= 0.999 * stroke))
    load = result["tyre_load"]
    static = result.info["tyre_load_static_n"]
    dyn = load - static
    out["tyre_load_rms"] = rms(dyn)
    out["tyre_load_rms_ratio"] = rms(dyn) / static
    out["tyre_liftoff_fraction"] = float(np.mean(load <= 0.0))
    if "pitch_accel" in result.signals:
        out["pitch_accel_rms"] = rms(result["pitch_accel"])
        out["pitch_accel_wd_rms"] = rms(weighted(result["pitch_accel"], 1.0 / result.dt, "Wd"))
    out["comfort_label"] = comfort_label(out["body_accel_wk_rms"])  # type: ignore[assignment]
    return out


def actuator_metrics(result: Result, prefix: str = "eha") -> dict[str, float]:
    """Energy and limit figures of the actuator traces (zeros for an unpowered variant)."""
    dt = result.dt
    power = result.signals.get(f"{prefix}_power")
    if power is None:
        return {"energy_electrical_j": 0.0, "power_mean_w": 0.0, "power_peak_w": 0.0, "energy_regenerated_j": 0.0}
    torque, current = result[f"{prefix}_torque"], result[f"{prefix}_current"]
    duration = dt * power.size
    e_in = float(np.sum(power) * dt)
    return {
        "energy_electrical_j": e_in,
        "power_mean_w": e_in / duration,
        "power_peak_w": float(np.max(power)),
        "energy_regenerated_j": float(-np.sum(np.minimum(power, 0.0)) * dt),
        "motor_torque_peak_nm": float(np.max(np.abs(torque))),
        "motor_torque_rms_nm": rms(torque),
        "motor_current_peak_a": float(np.max(np.abs(current))),
        "motor_current_rms_a": rms(current),
        "current_limit_time_fraction": float(np.mean(result[f"{prefix}_at_current_limit"])),
        "speed_limit_time_fraction": float(np.mean(result[f"{prefix}_at_speed_limit"])),
        "pressure_peak_pa": float(np.max(np.abs(result[f"{prefix}_pressure"]))),
        "relief_active_fraction": float(np.mean(result[f"{prefix}_relief_flow"] > 0)),
        "winding_temperature_peak_c": float(np.max(result[f"{prefix}_temperature"])),
    }
