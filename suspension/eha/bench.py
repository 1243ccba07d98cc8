"""The paper's test rig (Fig. 6): a 2000 kg load on the piston under position control.

Step tests (20 and 40 mm, 5 kN load disturbance at 2.5 s, Tables 3-4), sine tests (10 mm, 2 Hz,
Table 5) and closed-loop position frequency responses (Figs. 4-5), each with KPIs in SI units
(the JSON layer converts to mm/deg where the key says so).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .model import EHA, BusAccount
from .params import EHAParams

BENCH_LOAD_MASS_KG = 2000.0  # Table 1, "load equivalent mass"
BENCH_DT_S = 1.0e-4
DISTURBANCE_TIME_S = 2.5
DISTURBANCE_FORCE_N = 5.0e3
SINE_SETTLE_CYCLES = 2  # the sine KPIs leave out the start-up cycles


@dataclass
class BenchResult:
    """Traces of one bench run, each an array of shape (n,) sampled at the end of every step."""

    time: np.ndarray
    command: np.ndarray  # m
    position: np.ndarray  # m
    current: np.ndarray  # A
    speed: np.ndarray  # rad/s
    torque: np.ndarray  # N·m
    pressure: np.ndarray  # Pa
    voltage: np.ndarray  # V
    winding_temperature_c: np.ndarray  # °C
    bus_voltage: np.ndarray  # V, the rig's DC bus
    electrical_power: np.ndarray  # W, the step's mean U·i (what the bus carries)
    energy: dict[str, float] = field(default_factory=dict)
    time_at_current_limit_fraction: float = 0.0
    relief_active_fraction: float = 0.0
    bus: BusAccount = field(default_factory=BusAccount)


def run_bench(params: EHAParams, command: Callable[[float], float], duration_s: float, *,
              dt: float = BENCH_DT_S, load_force: Callable[[float], float] | None = None) -> BenchResult:
    """Simulate the rig in position mode; ``command(t)`` in m, ``load_force(t)`` in N."""
    from .. import engine, step

    eha = EHA(params, dt, mode="position", load_mass_kg=BENCH_LOAD_MASS_KG)
    n = int(round(duration_s / dt))
    t = (np.arange(n) + 1) * dt
    starts = np.arange(n) * dt  # inputs are held over each step from its start
    commands = np.array([command(ts) for ts in starts], float)
    loads = np.array([load_force(ts) for ts in starts], float) if load_force else np.zeros(n)
    out = np.zeros((len(step.BENCH_ROWS), n))
    engine.fastest().bench_run(eha.coef, eha.record, commands, loads, out)
    rows = dict(zip(step.BENCH_ROWS, out))
    cols = {k: rows[k] for k in ("position", "current", "speed", "pressure", "voltage", "winding_temperature_c",
                                 "bus_voltage", "electrical_power")}
    return BenchResult(time=t, command=commands, torque=eha.drive.kt * rows["current"], energy=eha.energy.as_dict(),
                       time_at_current_limit_fraction=float(np.mean(rows["at_current_limit"])),
                       relief_active_fraction=float(np.mean(rows["relief_active"])), bus=BusAccount.of(eha.record[0]),
                       **cols)


def step_test(params: EHAParams, amplitude_m: float, *, duration_s: float = 4.0, dt: float = BENCH_DT_S,
              disturbance_n: float = DISTURBANCE_FORCE_N) -> tuple[BenchResult, dict[str, float]]:
    """Position step at t = 0 and a load step at 2.5 s; KPIs as in Tables 3-4."""
    result = run_bench(params, lambda t: amplitude_m, duration_s, dt=dt,
                       load_force=lambda t: disturbance_n if t >= DISTURBANCE_TIME_S else 0.0)
    return result, step_kpis(result.time, result.position, amplitude_m)


def step_kpis(time: np.ndarray, position: np.ndarray, amplitude: float,
              t_disturbance: float = DISTURBANCE_TIME_S) -> dict[str, float]:
    """Rise time (10-90 %), overshoot (%), 2 % settling time (s) before the disturbance, and the
    disturbance's peak deviation (m). The response is interpolated between samples."""
    before = time < t_disturbance
    tb, xb = time[before], position[before] / amplitude

    def crossing(level: float) -> float:
        k = int(np.argmax(xb >= level))
        if xb[k] < level:
            return math.nan
        if k == 0:
            return float(tb[0])
        return float(tb[k - 1] + (level - xb[k - 1]) / (xb[k] - xb[k - 1]) * (tb[k] - tb[k - 1]))

    outside = np.nonzero(np.abs(xb - 1.0) > 0.02)[0]
    settling = float(tb[outside[-1] + 1]) if outside.size and outside[-1] + 1 < tb.size else (
        math.nan if outside.size else float(tb[0]))
    after = ~before
    return {
        "rise_time_s": crossing(0.9) - crossing(0.1),
        "overshoot_pct": max(0.0, float(xb.max()) - 1.0) * 100.0,
        "settling_time_s": settling,
        "disturbance_peak_m": float(np.max(np.abs(position[after] - amplitude))) if after.any() else math.nan,
    }


def sine_test(params: EHAParams, amplitude_m: float, frequency_hz: float, *, cycles: int = 6,
              dt: float = BENCH_DT_S) -> tuple[BenchResult, dict[str, float]]:
    """Sinusoidal position command (Table 5); KPIs over the last cycles, after the start-up transient."""
    duration = cycles / frequency_hz
    w = 2 * math.pi * frequency_hz
    result = run_bench(params, lambda t: amplitude_m * math.sin(w * t), duration, dt=dt)
    return result, sine_kpis(result.time, result.command, result.position, frequency_hz,
                             settle_cycles=SINE_SETTLE_CYCLES)


def sine_kpis(time: np.ndarray, command: np.ndarray, position: np.ndarray, frequency_hz: float,
              settle_cycles: int = 2) -> dict[str, float]:
    """Gain, phase lag (deg, + = lagging) from a least-squares fit at the test frequency, and the
    max / RMS tracking error (m) over the whole cycles after ``settle_cycles``."""
    keep = time >= settle_cycles / frequency_hz
    gain, phase = harmonic_response(time[keep], command[keep], position[keep], frequency_hz)
    err = position[keep] - command[keep]
    return {"gain": gain, "phase_lag_deg": -math.degrees(phase),
            "max_tracking_error_m": float(np.max(np.abs(err))), "rms_tracking_error_m": float(np.sqrt(np.mean(err ** 2)))}


def harmonic_response(time: np.ndarray, u: np.ndarray, y: np.ndarray, frequency_hz: float) -> tuple[float, float]:
    """Gain |Y/U| and phase ∠(Y/U) (rad, in (−2π, 0] for a lag) of y against u at one frequency."""
    w = 2 * math.pi * frequency_hz
    basis = np.column_stack([np.sin(w * time), np.cos(w * time), np.ones_like(time)])
    (us, uc, _), *_ = np.linalg.lstsq(basis, u, rcond=None)
    (ys, yc, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    ratio = complex(ys, yc) / complex(us, uc)  # phasor as (sin, cos) coefficients: a·sin + b·cos ↔ a + jb
    phase = math.atan2(ratio.imag, ratio.real)
    if phase > 1e-9:
        phase -= 2 * math.pi
    return abs(ratio), phase


def frequency_response(params: EHAParams, amplitude_m: float, frequencies_hz: np.ndarray, *,
                       dt: float = BENCH_DT_S, cycles: int = 8, min_duration_s: float = 1.5,
                       on_frequency=None) -> dict[str, np.ndarray]:
    """Stepped-sine closed-loop position response at each frequency (Hz); gain (–) and phase (deg).

    Each frequency runs long enough (``min_duration_s``, at least ``cycles``) for the loop to settle;
    the fit uses the second half. ``current_limit_fraction`` tells whether a limit acted.
    ``on_frequency()`` is called after each frequency (a progress bar).
    """
    gains, phases, limited = [], [], []
    for f in frequencies_hz:
        n_cycles = max(cycles, math.ceil(min_duration_s * f))
        duration = n_cycles / f
        w = 2 * math.pi * f
        r = run_bench(params, lambda t, w=w: amplitude_m * math.sin(w * t), duration, dt=dt)
        keep = r.time >= duration / 2
        g, ph = harmonic_response(r.time[keep], r.command[keep], r.position[keep], f)
        gains.append(g)
        phases.append(math.degrees(ph))
        limited.append(r.time_at_current_limit_fraction)
        if on_frequency is not None:
            on_frequency()
    return {"frequency_hz": np.asarray(frequencies_hz, float), "gain": np.array(gains),
            "phase_deg": np.unwrap(np.array(phases), period=360.0), "current_limit_fraction": np.array(limited)}


def refined_response(params: EHAParams, amplitude_m: float, frequencies_hz: np.ndarray, *, points: int = 4,
                     on_frequency=None) -> dict[str, np.ndarray]:
    """``frequency_response`` on the grid, then ``points`` more frequencies (geometric) inside each
    interval where the gain crosses −3 dB or the phase −90°, so the corners are resolved."""
    coarse = frequency_response(params, amplitude_m, frequencies_hz, on_frequency=on_frequency)
    f = coarse["frequency_hz"]
    extra: list[float] = []
    for values, level in ((20 * np.log10(coarse["gain"]), -3.0), (coarse["phase_deg"], -90.0)):
        below = np.nonzero(values <= level)[0]
        if below.size and below[0] > 0:
            k = int(below[0])
            extra += list(np.geomspace(f[k - 1], f[k], points + 2)[1:-1])
    if not extra:
        return coarse
    fine = frequency_response(params, amplitude_m, np.array(sorted(set(extra))), on_frequency=on_frequency)
    order = np.argsort(np.concatenate([f, fine["frequency_hz"]]))
    merged = {k: np.concatenate([coarse[k], fine[k]])[order] for k in coarse}
    merged["phase_deg"] = np.unwrap(merged["phase_deg"], period=360.0)
    return merged


def bandwidths(response: dict[str, np.ndarray]) -> dict[str, float]:
    """−3 dB bandwidth and −90° frequency (Hz) by log-linear interpolation; NaN when not crossed."""
    f = response["frequency_hz"]
    mag_db = 20 * np.log10(response["gain"])
    return {"bandwidth_hz": _first_crossing(f, mag_db, -3.0), "phase_90_hz": _first_crossing(f, response["phase_deg"], -90.0)}


def _first_crossing(f: np.ndarray, y: np.ndarray, level: float) -> float:
    below = np.nonzero(y <= level)[0]
    if not below.size:
        return math.nan
    k = int(below[0])
    if k == 0:
        return float(f[0])
    lf0, lf1 = math.log(f[k - 1]), math.log(f[k])
    return float(math.exp(lf0 + (level - y[k - 1]) / (y[k] - y[k - 1]) * (lf1 - lf0)))
