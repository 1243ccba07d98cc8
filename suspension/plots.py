"""PNG figures in the paper's manner (matplotlib, imported only when a plot is asked for)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_road_psd(path: Path, x: np.ndarray, z: np.ndarray, road_class: str | None, waviness: float) -> None:
    """Welch PSD of the exported profile against the ISO 8608 class boundaries."""
    from scipy import signal

    from .road import ISO8608_GD_N0, N0_CYCLES_PER_M

    plt = _plt()
    dx = float(x[1] - x[0])
    n, g = signal.welch(z, fs=1 / dx, nperseg=min(z.size, 2 ** 14))
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.loglog(n[1:], g[1:], label="profile (Welch)")
    band = np.logspace(np.log10(0.011), np.log10(2.83), 50)
    for cls, level in ISO8608_GD_N0.items():
        ax.loglog(band, level * 2 * (band / N0_CYCLES_PER_M) ** (-waviness), color="0.8", lw=0.8)
        ax.text(band[0], level * 2 * (band[0] / N0_CYCLES_PER_M) ** (-waviness), f" {cls}/{chr(ord(cls) + 1)}",
                fontsize=7, color="0.5")
    if road_class:
        ax.loglog(band, ISO8608_GD_N0[road_class] * (band / N0_CYCLES_PER_M) ** (-waviness), "k--",
                  label=f"class {road_class} mean")
    ax.set_xlabel("spatial frequency n (cycle/m)")
    ax.set_ylabel("Gd(n) (m³)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.savefig(path, format="png", dpi=120)
    plt.close(fig)


def plot_bench(directory: Path, test: str, amplitude: float, traces: dict) -> None:
    """Position tracking and tracking error of each variant (Figs. 7-9)."""
    plt = _plt()
    directory.mkdir(parents=True, exist_ok=True)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    first = next(iter(traces.values()))
    ax1.plot(first.time, first.command * 1e3, "k--", label="command")
    for name, r in traces.items():
        ax1.plot(r.time, r.position * 1e3, label=name)
        ax2.plot(r.time, (r.position - r.command) * 1e3, label=name)
    ax1.set_ylabel("position (mm)")
    ax2.set_ylabel("tracking error (mm)")
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.savefig(directory / f"bench_{test}_{amplitude * 1e3:g}mm.png", dpi=120)
    plt.close(fig)


def plot_bode(directory: Path, curves: dict) -> None:
    """Closed-loop position Bode plots, small and large signal (Figs. 4-5)."""
    plt = _plt()
    directory.mkdir(parents=True, exist_ok=True)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for name, (small, large) in curves.items():
        line, = ax1.semilogx(small["frequency_hz"], 20 * np.log10(small["gain"]), label=f"{name} small signal")
        ax1.semilogx(large["frequency_hz"], 20 * np.log10(large["gain"]), "--", color=line.get_color(),
                     label=f"{name} large signal")
        ax2.semilogx(small["frequency_hz"], small["phase_deg"], color=line.get_color())
        ax2.semilogx(large["frequency_hz"], large["phase_deg"], "--", color=line.get_color())
    ax1.axhline(-3, color="g", ls=":")
    ax2.axhline(-90, color="g", ls=":")
    ax1.set_ylabel("magnitude (dB)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax1.legend(fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
    fig.savefig(directory / "bode.png", dpi=120)
    plt.close(fig)


def plot_sweep(directory: Path, rows: list[dict], axes: list[str], metric: str, pareto: list[dict]) -> None:
    """Heatmap over inertia scale × peak torque, the comfort–energy Pareto front, each axis' marginal."""
    from .sweep import axis_groups, axis_levels

    plt = _plt()
    directory.mkdir(parents=True, exist_ok=True)
    ix, it = "eha.inertia_scale", "eha.peak_torque_nm"
    if ix in axes and it in axes:
        (xs, x_of), (ts, t_of) = axis_levels([r[ix] for r in rows]), axis_levels([r[it] for r in rows])
        cells: dict[tuple[int, int], list[float]] = {}
        for r in rows:
            cells.setdefault((t_of(r[it]), x_of(r[ix])), []).append(r[metric])
        grid = np.full((len(ts), len(xs)), np.nan)
        for (i, j), vals in cells.items():
            grid[i, j] = np.mean(vals)
        fig, ax = plt.subplots(figsize=(6, 5))
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), xs)
        ax.set_yticks(range(len(ts)), ts)
        for i in range(len(ts)):
            for j in range(len(xs)):
                if np.isfinite(grid[i, j]):
                    ax.text(j, i, f"{grid[i, j]:.3f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_xlabel("inertia scale (–)")
        ax.set_ylabel("peak torque (N·m)")
        fig.colorbar(im, label=f"{metric} (m/s²)")
        fig.savefig(directory / "heatmap.png", dpi=120)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.scatter([r["energy_electrical_j"] / 1e3 for r in rows], [r[metric] for r in rows], s=12, alpha=0.6,
               label="runs")
    ax.plot([r["energy_electrical_j"] / 1e3 for r in pareto], [r[metric] for r in pareto], "r.-", label="Pareto front")
    ax.set_xlabel("electrical energy (kJ)")
    ax.set_ylabel(f"{metric} (m/s²)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(directory / "pareto.png", dpi=120)
    plt.close(fig)
    for axis in axes:
        groups = axis_groups(rows, axis, metric)
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.plot([label for label, _ in groups], [np.mean(vals) for _, vals in groups], "o-")
        ax.set_xlabel(axis)
        ax.set_ylabel(f"mean {metric}")
        ax.grid(alpha=0.3)
        fig.savefig(directory / f"marginal_{axis.replace('.', '_')}.png", dpi=120)
        plt.close(fig)


def plot_load_characteristics(directory: Path, variants: dict) -> None:
    """Fig. 3: peak motor speed, inertial torque and power against frequency (1-10 Hz), and the
    load ellipses of Eq. 17 against each motor's torque limit. ``variants``: name → EHAParams."""
    from .eha.analysis import load_characteristic, power_demand

    plt = _plt()
    directory.mkdir(parents=True, exist_ok=True)
    f = np.linspace(1.0, 10.0, 91)
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    (a_speed, a_torque), (a_power, a_ellipse) = axes
    for name, params in variants.items():
        pd = [power_demand(params, fk) for fk in f]
        line, = a_speed.plot(f, [p["motor_speed_rpm"] for p in pd], label=name)
        a_torque.plot(f, [p["motor_torque_nm"] for p in pd], color=line.get_color(), label=name)
        a_torque.axhline(params.motor.peak_torque_nm, color=line.get_color(), ls=":")
        a_power.plot(f, [p["motor_power_w"] / 1e3 for p in pd], color=line.get_color(), label=name)
        for fk, ls in ((5.0, "--"), (10.0, "-")):
            n, t = load_characteristic(params, fk)
            a_ellipse.plot(n, t, ls, color=line.get_color(), label=f"{name}, {fk:g} Hz")
        a_ellipse.axhline(params.motor.peak_torque_nm, color=line.get_color(), ls=":")
        a_ellipse.axhline(-params.motor.peak_torque_nm, color=line.get_color(), ls=":")
    a_speed.set(xlabel="frequency (Hz)", ylabel="peak motor speed (r/min)", title="(a) Eq. 15")
    a_torque.set(xlabel="frequency (Hz)", ylabel="peak inertial torque (N·m)", title="(b) Eq. 16, limits dotted")
    a_power.set(xlabel="frequency (Hz)", ylabel="peak motor-pump power (kW)", title="(c) Eq. 18")
    a_ellipse.set(xlabel="motor speed (r/min)", ylabel="torque (N·m)", title="(d) Eq. 17 load ellipses")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(directory / "load_characteristics.png", dpi=120)
    plt.close(fig)
