"""PNG figures in the paper's manner (matplotlib, imported only when a plot is asked for)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_road_psd(path: Path, x: np.ndarray, z: np.ndarray, road_class: str | None, waviness: float,
                  title: str = "") -> None:
    """Welch PSD of the exported profile against the ISO 8608 class boundaries; ``title`` names the
    scenario."""
    from scipy import signal

    from .road import ISO8608_GD_N0, N0_CYCLES_PER_M

    plt = _plt()
    dx = float(x[1] - x[0])
    n, g = signal.welch(z, fs=1 / dx, nperseg=min(z.size, 2 ** 14))
    fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
    keep = (n > 0) & (n <= 2.83)
    ax.loglog(n[keep], g[keep], label="profile (Welch)")
    band = np.logspace(np.log10(0.011), np.log10(2.83), 50)
    for cls, level in ISO8608_GD_N0.items():
        ax.loglog(band, level * 2 * (band / N0_CYCLES_PER_M) ** (-waviness), color="0.8", lw=0.8)
        # class labels at the right end of their boundary, where the lines are apart
        ax.annotate(f"{cls}/{chr(ord(cls) + 1)}", (band[-1], level * 2 * (band[-1] / N0_CYCLES_PER_M) ** (-waviness)),
                    xytext=(3, 0), textcoords="offset points", fontsize=7, color="0.45", va="center")
    if road_class:
        ax.loglog(band, ISO8608_GD_N0[road_class] * (band / N0_CYCLES_PER_M) ** (-waviness), "k--",
                  label=f"class {road_class} mean")
    # The band of the ISO classes A–H over the plotted frequencies, and the profile's own range.
    levels = [lv * 2 * (band / N0_CYCLES_PER_M) ** (-waviness) for lv in ISO8608_GD_N0.values()]
    low = min(float(np.min(levels[0])) / 4, float(np.min(g[keep])) if keep.any() else np.inf)
    ax.set_ylim(max(low, float(np.max(levels[-1])) * 1e-10), float(np.max(levels[-1])) * 2)
    ax.set_xlim(band[0], band[-1] * 1.6)
    ax.set(xlabel="spatial frequency n (cycle/m)", ylabel="Gd(n) (m³)",
           title=f"Road PSD{': ' + title if title else ''} (grey: ISO 8608 class boundaries)")
    ax.legend(loc="lower left")
    ax.grid(True, which="both", alpha=0.3)
    fig.savefig(path, format="png", dpi=120)
    plt.close(fig)


def plot_bench(directory: Path, test: str, amplitude: float, traces: dict, *, skipped_s: float = 0.0) -> None:
    """Position tracking and tracking error of each variant (Figs. 7-9); ``skipped_s``: the start-up
    time the KPIs leave out (the sine test's settling cycles), shaded."""
    plt = _plt()
    directory.mkdir(parents=True, exist_ok=True)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, layout="constrained")
    first = next(iter(traces.values()))
    ax1.plot(first.time, first.command * 1e3, "k--", label="command")
    for name, r in traces.items():
        ax1.plot(r.time, r.position * 1e3, label=name)
        ax2.plot(r.time, (r.position - r.command) * 1e3, label=name)
    if skipped_s > 0:
        for ax in (ax1, ax2):
            ax.axvspan(0.0, skipped_s, color="0.9", zorder=0, label="not in the KPIs (settling)")
    ax1.set_ylabel("position (mm)")
    ax2.set_ylabel("tracking error (mm)")
    ax2.set_xlabel("time (s)")
    ax1.set_title(f"Bench {test} test, {amplitude * 1e3:g} mm (Fig. 6 rig)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.savefig(directory / f"bench_{test}_{amplitude * 1e3:g}mm.png", dpi=120)
    plt.close(fig)


def plot_bode(directory: Path, curves: dict) -> None:
    """Closed-loop position Bode plots, small and large signal (Figs. 4-5)."""
    plt = _plt()
    directory.mkdir(parents=True, exist_ok=True)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, layout="constrained")
    for name, (small, large) in curves.items():
        line, = ax1.semilogx(small["frequency_hz"], 20 * np.log10(small["gain"]), label=f"{name} small signal")
        ax1.semilogx(large["frequency_hz"], 20 * np.log10(large["gain"]), "--", color=line.get_color(),
                     label=f"{name} large signal")
        ax2.semilogx(small["frequency_hz"], small["phase_deg"], color=line.get_color())
        ax2.semilogx(large["frequency_hz"], large["phase_deg"], "--", color=line.get_color())
    ax1.axhline(-3, color="g", ls=":", label="−3 dB (bandwidth)")
    ax2.axhline(-90, color="g", ls=":", label="−90°")
    ax1.set_ylabel("magnitude (dB)")
    ax2.set_ylabel("phase (deg)")
    ax2.set_xlabel("frequency (Hz)")
    ax1.set_title("Closed-loop position response (Figs. 4-5): small and large signal")
    for ax in (ax1, ax2):  # beside the axes, off the curves
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
    fig.savefig(directory / "bode.png", dpi=120)
    plt.close(fig)


def plot_sweep(directory: Path, rows: list[dict], axes: list[str], metric: str, pareto: list[dict],
               title: str = "", points: list[dict] | None = None, named: list[str] | None = None,
               points_label: str = "runs") -> None:
    """Heatmap over inertia scale × peak torque, the comfort–energy Pareto front of ``points``
    (default: the rows; shown as ``points_label``; each front point labelled with its ``named``
    axes, default all), each axis' marginal (mean with the min–max spread); ``title`` names the
    sweep."""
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
        fig, ax = plt.subplots(figsize=(6, 5), layout="constrained")
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_title(f"{title}: mean over the other axes" if title else "mean over the other axes", fontsize=10)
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
    unit = "m/s²" if metric.startswith("body_accel") else ("rad/s²" if metric.startswith("pitch") else "SI")
    points, named = (rows if points is None else points), (axes if named is None else named)
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    ax.scatter([r["energy_electrical_j"] / 1e3 for r in points], [r[metric] for r in points], s=12, alpha=0.6,
               label=points_label)
    ax.plot([r["energy_electrical_j"] / 1e3 for r in pareto], [r[metric] for r in pareto], "r.-", label="Pareto front")
    for r in pareto:  # each front point named by its design
        ax.annotate(", ".join(f"{a.split('.')[-1]}={r[a]:g}" if isinstance(r[a], (int, float)) else f"{r[a]}"
                              for a in named), (r["energy_electrical_j"] / 1e3, r[metric]), xytext=(4, 4),
                    textcoords="offset points", fontsize=6, color="r")
    ax.set_xlabel("electrical energy (kJ)")
    ax.set_ylabel(f"{metric} ({unit})")
    ax.set_title(f"{title}: comfort against energy" if title else "comfort against energy", fontsize=10)
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    fig.savefig(directory / "pareto.png", dpi=120)
    plt.close(fig)
    for axis in axes:
        groups = axis_groups(rows, axis, metric)
        fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
        labels = [label for label, _ in groups]
        means = [np.mean(vals) for _, vals in groups]
        ax.fill_between(range(len(groups)), [np.min(v) for _, v in groups], [np.max(v) for _, v in groups],
                        color="C0", alpha=0.2, label="min–max over the other axes")
        ax.plot(range(len(groups)), means, "o-", label="mean")
        ax.set_xticks(range(len(groups)), labels)
        ax.set_xlabel(axis)
        ax.set_ylabel(f"{metric} ({unit})")
        ax.set_title(f"{title}: effect of {axis}" if title else f"effect of {axis}", fontsize=10)
        ax.legend(fontsize=8)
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
        ax.legend(fontsize=7, loc="best", framealpha=0.6)
    fig.tight_layout()
    fig.savefig(directory / "load_characteristics.png", dpi=120)
    plt.close(fig)


def report_figures(results: dict, stroke_half_m: float, corners: list[str]) -> dict[str, bytes]:
    """The comparison report's figures as PNG bytes, by title. ``results``: variant → a result with
    traces (``sim.simulate(..., keep_traces=True)``); ``corners``: the signal suffixes
    (``signals.SUFFIXES`` of the model)."""
    import io

    from scipy.signal import welch  # the report's only scipy.signal use

    from .metrics import weighting_gain

    plt = _plt()
    out: dict[str, bytes] = {}

    def save(title: str, fig) -> None:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
        plt.close(fig)
        out[title] = buf.getvalue()

    def legend(ax) -> None:  # outside the axes, so no trace is hidden under it
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)

    names = list(results)
    eha = [n for n in names if "eha_current" + corners[0] in results[n].signals]
    fig, ax = plt.subplots(figsize=(9, 3))
    for n in names:
        r = results[n]
        ax.plot(r.time, r.signals["body_accel"], lw=0.7, label=n)
    ax.set(xlabel="time (s)", ylabel="m/s²", title="Body vertical acceleration (CG)")
    legend(ax)
    save("Body acceleration", fig)

    if "roll_accel" in results[names[0]].signals:  # the full car: its roll and the seat
        fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True, layout="constrained")
        for n in names:
            r = results[n]
            axes[0].plot(r.time, r.signals["roll_accel"], lw=0.7, label=n)
            axes[1].plot(r.time, r.signals["seat_accel"], lw=0.7, label=n)
        axes[0].set(ylabel="rad/s²", title="Roll acceleration")
        axes[1].set(xlabel="time (s)", ylabel="m/s²", title="Vertical acceleration at the seat")
        legend(axes[0])
        save("Roll and seat acceleration", fig)

    fig, ax = plt.subplots(figsize=(9, 3.2))
    peak = 0.0
    for n in names:
        r = results[n]
        fs = 1.0 / r.dt
        f, p = welch(r.signals["body_accel"], fs=fs, nperseg=min(4096, r.time.size))
        ax.loglog(f[1:], p[1:], lw=0.9, label=n)
        peak = max(peak, float(np.max(p[1:])))
    ax.set_ylim(peak * 1e-6, peak * 3)  # six decades: the band that matters, not the filter's floor
    f_w = np.logspace(np.log10(0.5), np.log10(80.0), 200)
    ax2 = ax.twinx()
    ax2.semilogx(f_w, weighting_gain(f_w, "Wk"), "k--", lw=1.0, label="ISO 2631-1 Wk |W(f)|")
    ax2.set_ylabel("Wk gain")
    ax.set(xlabel="frequency (Hz)", ylabel="(m/s²)²/Hz", title="Body acceleration PSD with the Wk weighting",
           xlim=(0.3, 100))
    lines = ax.get_legend_handles_labels()
    wk = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + wk[0], lines[1] + wk[1], loc="upper left", bbox_to_anchor=(1.12, 1.0), fontsize=8,
              frameon=False)
    save("Body acceleration PSD", fig)

    for title, signal, unit, limits in (("Suspension travel", "suspension_travel", "m", stroke_half_m),
                                        ("Tyre load", "tyre_load", "N", None)):
        fig, axes = plt.subplots(len(corners), 1, figsize=(9, 2.6 * len(corners)), squeeze=False, sharex=True,
                                 layout="constrained")
        for ax, c in zip(axes[:, 0], corners):
            for n in names:
                r = results[n]
                ax.plot(r.time, r.signals[signal + c], lw=0.7, label=n)
            if limits is not None:
                for y in (limits, -limits):
                    ax.axhline(y, color="k", ls="--", lw=0.8)
            ax.set(ylabel=unit, title=f"{title}{' ' + c.strip('_') if c else ''}"
                   + (" (dashed: the end stops)" if limits is not None else ""))
            legend(ax)
        axes[-1, 0].set_xlabel("time (s)")
        save(title, fig)

    for n in eha:
        r = results[n]
        panels = (("eha_torque", "motor torque (N·m)"), ("eha_current", "current (A)"),
                  ("eha_pressure", "load pressure (Pa)"), ("eha_power", "electrical power (W)"),
                  ("eha_temperature", "winding temperature (°C)"), ("eha_bus_voltage", "bus voltage (V)"))
        fig, axes = plt.subplots(len(panels), 1, figsize=(9, 1.9 * len(panels)), sharex=True, layout="constrained")
        for ax, (signal, label) in zip(axes, panels):
            for c in corners:
                ax.plot(r.time, r.signals[signal + c], lw=0.7, label=signal.removeprefix("eha_") + c)
                if signal == "eha_torque":
                    ax.plot(r.time, r.signals["eha_torque_limit" + c], "k--", lw=0.7, label="limit" + c)
                    ax.plot(r.time, -r.signals["eha_torque_limit" + c], "k--", lw=0.7)
            ax.set_ylabel(label, fontsize=8)
            legend(ax)
        axes[0].set_title(f"{n}: the actuator")
        axes[-1].set_xlabel("time (s)")
        save(f"Actuator: {n}", fig)

    if eha:
        keys = (("current_limit_time_fraction", "current limit"), ("speed_limit_time_fraction", "speed limit"),
                ("relief_active_fraction", "relief valve"), ("derated_time_fraction", "thermal derating"),
                ("end_stop_time_fraction", "end stop"))
        fig, ax = plt.subplots(figsize=(9, 3))
        width = 0.8 / len(names)
        for i, n in enumerate(names):
            m = results[n].metrics
            ax.bar(np.arange(len(keys)) + i * width, [100 * m.get(k, 0.0) for k, _ in keys], width, label=n)
        ax.set_xticks(np.arange(len(keys)) + 0.4 - width / 2, [label for _, label in keys])
        ax.set(ylabel="% of the run", title="Time at each limit")
        legend(ax)
        save("Time at each limit", fig)
    return out
