"""Command line: ``suspension run|compare|road|eha …`` (also ``python -m suspension``).

Exit codes: 0 all expectations hold, 1 an expectation failed, 2 bad input. Output files are
written to a temporary name and renamed when complete, so a failed run leaves none behind.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

EXIT_OK, EXIT_EXPECT, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(Exception):
    """Bad input at the CLI edge: printed as one line, exit code 2."""


def check_output_path(path: str | Path, flag: str, *, folder: bool = False) -> None:
    """Refuse, before any work, an output path that cannot be written: a directory where a file is
    wanted (or the reverse), a parent that is a file, a folder we may not create files in."""
    p = Path(path)
    if folder:
        if p.exists() and not p.is_dir():
            raise UsageError(f"{flag} {path}: exists and is not a folder")
    elif p.is_dir():
        raise UsageError(f"{flag} {path}: is a folder; give a file path")
    ancestor = p if folder and p.is_dir() else p.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise UsageError(f"{flag} {path}: {ancestor} is not a folder")
    try:  # the only sure test: create (and remove) a file there, as the atomic write will
        fd, probe = tempfile.mkstemp(dir=ancestor, prefix=".suspension-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(f"{flag} {path}: cannot write in {ancestor}: {exc.strerror or exc}") from None


def _check_free_space(path: str | Path, flag: str, nbytes: float) -> None:
    """Refuse before the run an output that will not fit on its disk."""
    import shutil

    folder = Path(path).resolve().parent
    while not folder.exists():
        folder = folder.parent
    free = shutil.disk_usage(folder).free
    if free < nbytes:
        raise UsageError(f"{flag} {path}: needs about {nbytes / 1e6:.3g} MB, {free / 1e6:.3g} MB free on {folder}")


@contextlib.contextmanager
def _atomic_output(path: str | Path):
    """A temporary path beside ``path``, renamed to it when the block completes and removed when it
    fails: an output is whole or absent."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise UsageError(f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would make the result private
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except OSError as exc:  # a full disk, a vanished folder: one line, and no half-written file
        Path(tmp).unlink(missing_ok=True)
        raise UsageError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _atomic_write(path: str | Path, writer: Callable[[Path], None]) -> None:
    with _atomic_output(path) as tmp:
        writer(tmp)


def _write_json(path: str | Path, payload: Any) -> None:
    _atomic_write(path, lambda p: p.write_text(json.dumps(_jsonable(payload), indent=2) + "\n"))


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if hasattr(x, "tolist"):
        return _jsonable(x.tolist())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# -- vehicle runs ------------------------------------------------------------------------------------
def _run_and_write(args: argparse.Namespace, sc, spec, text: str, cfg, variants,
                   recorder, notes: list[str]) -> tuple[dict, list, list[str]]:
    """Run every variant, streaming the recording (``--rrd``: ``recorder``, a ``RecordingWriter``,
    else None) as it goes, then write the output files; each output is renamed into place only
    when all of it succeeded. ``notes``: the scenario's (``scenario.notes``); returned after the
    run's own (``scenario.result_notes``), as the report shows them."""
    from .sim import simulate

    with contextlib.ExitStack() as stack:
        if recorder is not None:
            from .recording import recording_size_bytes
            from .vehicle import corners

            _check_free_space(args.rrd, "--rrd", recording_size_bytes(spec.duration_s, len(variants), args.rrd_hz,
                                                                         spec.model))
            rrd_tmp = stack.enter_context(_atomic_output(args.rrd))
            # On failure the child is ended first (it may still be opening the file), then the file removed.
            stack.callback(recorder.close)
            eha_names = [v.name for v in variants if v.kind == "eha"]
            relief = next((v.eha.hydraulic.relief_pressure for v in variants if v.kind == "eha"), None)
            recorder.begin(rrd_tmp, scenario_name=spec.name, scenario_text=text, model=spec.model,
                           variants=[v.name for v in variants], eha_variants=eha_names,
                           stroke_half_m=cfg.vehicle.stroke_half_m, relief_pa=relief, speed_m_s=cfg.speed_m_s,
                           wheelbase_m=cfg.vehicle.wheelbase_m,
                           wheels=[(c.x_m, c.y_m) for c in corners(spec.model, cfg.vehicle)], scalar_hz=args.rrd_hz)
        metrics, infos, traces, kept = {}, {}, {}, {}
        for v in variants:
            stream = (lambda first, t, sig, name=v.name: recorder.block(name, first, t, sig)) if recorder else None
            result = simulate(cfg, v, keep_traces=bool(args.traces or args.report), on_block=stream)
            metrics[v.name], infos[v.name] = result.metrics, result.info
            if args.report:
                kept[v.name] = result
            if args.traces:
                from .api import trace_names

                names = trace_names(result.signals)
                traces["time_s"] = result.time
                traces.update({f"{v.name}/{names[k]}": a for k, a in result.signals.items() if k in names})
            if recorder is not None:
                recorder.end_variant(v.name, result.info)
        expect = [] if args.skip_expect else sc.check_expectations(spec, metrics)
        said = sc.result_notes(spec, metrics) + notes
        from .provenance import versions

        payload = {"scenario": spec.model_dump(by_alias=True), "scenario_text": text, "versions": versions(),
                   "variants": {n: {"metrics": m, "info": infos[n]} for n, m in metrics.items()}, "expect": expect}
        # Files first, then the terminal: a reader that goes away (`| head`) cannot cost an output file.
        if args.json:
            _write_json(args.json, payload)
        if args.traces:
            _atomic_write(args.traces, lambda p: _write_traces(p, Path(args.traces).suffix, traces))
        if args.report:
            from .report import write_report

            facts = (f"{spec.model}, {spec.duration_s:g} s at {cfg.speed_m_s * 3.6:g} km/h, physics step "
                     f"{cfg.physics_dt:g} s, log {cfg.log_hz:g} Hz; {payload['versions']}")
            _atomic_write(args.report, lambda p: write_report(p, f"suspension: {spec.name}", kept, text,
                                                              cfg.vehicle.stroke_half_m, spec.model, facts, said))
        if recorder is not None:
            try:
                recorder.finish(metrics)
            except RuntimeError as exc:  # the recording process failed (full disk, …): one line, no file
                raise UsageError(f"--rrd {args.rrd}: {exc}") from None
        return metrics, expect, said


def _write_traces(path: Path, suffix: str, columns: dict[str, "object"]) -> None:
    """``columns`` (name → array, one row per log sample) as Parquet or CSV at ``path``."""
    if suffix == ".parquet":
        from .tables import write_columns

        write_columns(path, columns)
    else:
        import numpy as np

        np.savetxt(path, np.column_stack(list(columns.values())), delimiter=",", header=",".join(columns),
                   comments="", fmt="%.17g")


def _run_variants(args: argparse.Namespace, names: list[str] | None) -> int:
    """Run the variants ``names`` of the scenario (None: all of them; ``[None]``: its first)."""
    if not args.rrd:
        return _load_and_run(args, names, None)
    # The recording's child imports Rerun and warms it up (~0.7 s, on the other core). Started
    # before this process's own imports, the scenario and the compiled step's load, it is nearly ready when
    # the run's first block comes, and holds up the end of a short run far less (docs/performance.md,
    # the recording target).
    from .recording import RecordingWriter

    recorder = RecordingWriter()
    try:
        return _load_and_run(args, names, recorder)
    finally:
        recorder.close()  # at once if the input was bad or the run failed; after finish, it has left


def _load_and_run(args: argparse.Namespace, names: list[str] | None, recorder) -> int:
    from . import scenario as sc
    from .sim import DivergenceError, check_memory

    sets = list(args.set or [])
    if args.duration is not None:
        sets.append(f"duration_s={args.duration}")
    if args.seed is not None:
        sets.append(f"road.seed={args.seed}")
    spec, text = sc.load(args.scenario, sets)
    if names == [None]:
        names = spec.variants[:1]
    if names:
        unknown = [n for n in names if n not in sc.variant_names()]
        if unknown:
            raise UsageError(f"unknown variant {unknown[0]!r}; allowed: {', '.join(sc.variant_names())}")
        if (twice := sc.listed_twice(names)) is not None:
            raise UsageError(f"--variants: {twice!r} is listed twice; list each variant once")
        spec = spec.model_copy(update={"variants": names,
                                       "expect": [e for e in spec.expect if e.variant in names
                                                  and (e.below_variant is None or e.below_variant in names)]})
        sc.check_rates(spec, args.scenario)  # the variants asked for here, before any of them runs
    cfg = sc.build_config(spec, progress=True)
    variants = [sc.build_variant(spec, n) for n in spec.variants]
    if args.traces and Path(args.traces).suffix not in (".parquet", ".csv"):
        raise UsageError(f"--traces {args.traces}: give a .parquet or a .csv path")
    if args.report and Path(args.report).suffix.lower() not in (".html", ".htm"):
        raise UsageError(f"--report {args.report}: give an .html path")
    for v in variants:  # every variant's memory before the first step (a recording streams: no traces)
        check_memory(cfg, v, keep_traces=bool(args.traces or args.report))
    notes = sc.notes(args.scenario, sets, spec, roads=(cfg.road, cfg.road_right))  # printed after the run
    try:
        metrics, expect, notes = _run_and_write(args, sc, spec, text, cfg, variants, recorder, notes)
    except DivergenceError as exc:  # raised inside the outputs' context: no file is left
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_EXPECT
    _print_table(spec.name, metrics)
    for e in expect:
        print(("PASS " if e["passed"] else "FAIL ") + e["message"])
    if args.skip_expect and spec.expect:
        print(f"skipped {len(spec.expect)} expectation(s) of the scenario (--skip-expect)")
    _note_end_stops(spec, metrics)
    for note in notes:  # after the run: a note never precedes an error
        print(f"note: {note}", file=sys.stderr)
    if args.rrd:
        print(f"wrote {args.rrd}")
        _spawn(args)
    return EXIT_OK if all(e["passed"] for e in expect) else EXIT_EXPECT


END_STOP_STEP_S = 2.5e-5  # a step at which the stops' contact converges without sub-stepping
END_STOP_SUBSTEPPED_S = 2e-4  # the coarsest step at which impact sub-steps keep the unweighted RMS within 1 %


def _note_end_stops(spec, metrics: dict[str, dict[str, float]]) -> None:
    """One line on stderr when struts hit their end stops at a step too coarse for the impacts: over
    END_STOP_SUBSTEPPED_S, or over END_STOP_STEP_S without impact sub-steps."""
    hits = {name: m.get("end_stop_time_fraction", 0.0) for name, m in metrics.items()}
    worst = max(hits, key=hits.get)
    if hits[worst] <= 0:
        return
    dt, coarse = spec.physics_dt_s, None
    if spec.impact_substeps == 1 and dt > END_STOP_STEP_S * (1 + 1e-9):
        coarse = f"impact_substeps = 1 at physics_dt_s = {dt:g} s (keep 8, or use {END_STOP_STEP_S:g} s)"
    elif dt > END_STOP_SUBSTEPPED_S * (1 + 1e-9):
        coarse = f"physics_dt_s = {dt:g} s (use at most {END_STOP_SUBSTEPPED_S:g} s)"
    if coarse:
        print(f"note: the struts hit their end stops ({worst}: {hits[worst] * 100:.2g} % of the time); the unweighted "
              f"acceleration RMS and peaks are then off by more than 1 % at {coarse} "
              f"(README: Choosing the physics step)", file=sys.stderr)


def _check_outputs(args: argparse.Namespace) -> None:
    """Every output path of the command, checked before any work: writable, of the right kind,
    distinct from each other and from the input file."""
    command = getattr(args, "command", None)
    files = [(flag, getattr(args, attr, None)) for flag, attr in (("--json", "json"), ("--rrd", "rrd"),
                                                                     ("--traces", "traces"), ("--report", "report"))]
    if command in ("road", "sweep"):
        files.append(("--out", getattr(args, "out", None)))
    plot = getattr(args, "plot", None)
    if plot and command == "road":
        files.append(("--plot", plot))
    elif plot:
        check_output_path(plot, "--plot", folder=True)
    files = [(flag, path) for flag, path in files if path]
    rrd = getattr(args, "rrd", None)
    if rrd and Path(rrd).exists() and not getattr(args, "force", False):  # never overwritten silently
        raise UsageError(f"--rrd {rrd} exists; pass --force to overwrite it")
    hz = getattr(args, "rrd_hz", None)
    if hz is not None and not 1.0 <= hz <= 1000.0:
        raise UsageError(f"--rrd-hz must be in [1, 1000] Hz, got {hz:g}")
    for flag, path in files:
        check_output_path(path, flag)
    resolved = {}
    for flag, path in files:
        key = Path(path).resolve()
        if key in resolved:
            raise UsageError(f"{flag} and {resolved[key]} name the same file {path}; give each its own")
        resolved[key] = flag
    inputs = [getattr(args, "scenario", None)]
    target = getattr(args, "target", None)
    if target:
        inputs += list(target)
    for name in filter(None, inputs):
        if Path(name).resolve() in resolved:
            raise UsageError(f"{resolved[Path(name).resolve()]} {name} is the input file; give another output path")


def _spawn(args: argparse.Namespace) -> None:
    if getattr(args, "spawn", False):
        import shutil
        import subprocess

        viewer = shutil.which("rerun")
        if viewer is None:
            print("warning: no 'rerun' viewer on PATH; open the file later with `rerun FILE`", file=sys.stderr)
        else:
            subprocess.Popen([viewer, str(args.rrd)])


TABLE_ROWS = [("body_accel_rms", "body accel RMS", "m/s²", 1), ("body_accel_wk_rms", "body accel Wk RMS", "m/s²", 1),
              ("body_accel_vdv", "body accel VDV", "m/s^1.75", 1), ("body_accel_mtvv", "body accel MTVV", "m/s²", 1),
              ("pitch_accel_rms", "pitch accel RMS", "rad/s²", 1),
              ("roll_accel_rms", "roll accel RMS", "rad/s²", 1), ("roll_angle_rms", "roll angle RMS", "mrad", 1e3),
              ("seat_accel_wk_rms", "seat accel Wk RMS", "m/s²", 1),
              ("suspension_travel_rms", "travel RMS", "mm", 1e3), ("suspension_travel_max", "travel max", "mm", 1e3),
              ("tyre_load_rms", "dyn. tyre load RMS", "N", 1), ("tyre_liftoff_fraction", "tyre lift-off", "%", 100),
              ("power_mean_w", "mean electrical power", "W", 1), ("energy_electrical_j", "electrical energy", "kJ", 1e-3),
              ("current_limit_time_fraction", "time at current limit", "%", 100),
              ("speed_limit_time_fraction", "time at speed limit", "%", 100),
              ("winding_temperature_peak_c", "peak winding temp.", "°C", 1),
              ("derated_time_fraction", "time derated (thermal)", "%", 100),
              ("bus_voltage_min_v", "lowest bus voltage", "V", 1), ("inverter_loss_j", "inverter loss", "kJ", 1e-3)]
SHOWN_WHERE_NONZERO = {"inverter_loss_j"}  # a part the paper's EHA has none of: its row only where it is set


def _print_table(name: str, metrics: dict[str, dict[str, float]]) -> None:
    from .metrics import priced
    from .scenario import variant_kind

    names = list(metrics)
    ref = metrics.get("passive")
    print(f"scenario {name}")
    print(f"{'metric':26s}{'unit':>9s}" + "".join(f"{n:>18s}" for n in names))
    for key, label, unit, scale in TABLE_ROWS:
        if not any(key in m for m in metrics.values()):
            continue
        if key in SHOWN_WHERE_NONZERO and not any(m.get(key) for m in metrics.values()):
            continue
        cells = []
        for n in names:
            v = metrics[n].get(key)
            if v is None or not priced(variant_kind(n), key):
                cells.append(f"{'–':>18s}")
                continue
            cell = f"{v * scale:.4g}"
            if (ref is not None and n != "passive" and key in ref and abs(ref[key]) > 1e-9 * abs(v) + 1e-12
                    and unit not in ("%", "W", "kJ", "°C", "V")):  # no ratio of rounding noise (a car that does not roll)
                cell += f" ({(v / ref[key] - 1) * 100:+.0f}%)"
            cells.append(f"{cell:>18s}")
        print(f"{label:26s}{unit:>9s}" + "".join(cells))


def cmd_run(args: argparse.Namespace) -> int:
    return _run_variants(args, [args.variant])  # [None]: the scenario's first variant


def cmd_compare(args: argparse.Namespace) -> int:
    if args.variants is not None and not args.variants.strip():
        raise UsageError("--variants: give a comma-separated list of variant names, or leave the flag out for the "
                         "scenario's")
    return _run_variants(args, [s.strip() for s in args.variants.split(",")] if args.variants else None)


def cmd_road(args: argparse.Namespace) -> int:
    import numpy as np

    from .limits import check_bytes

    from . import scenario as sc

    if args.plot and Path(args.plot).suffix.lower() != ".png":
        raise UsageError(f"--plot {args.plot}: give a .png path")
    spec, _ = sc.load(args.scenario, args.set)
    if args.length_m is not None and not args.length_m > 0:
        raise UsageError(f"--length-m must be > 0, got {args.length_m}")
    length = args.length_m if args.length_m is not None else sc.run_distance_m(spec)
    if not math.isfinite(length):
        raise UsageError(f"--length-m must be a finite number, got {length}")
    # The export's 1 cm points, and a dozen arrays like them while the road is read there.
    check_bytes(12 * 8 * length / 0.01, f"--length-m {length:g}", "export a shorter length")
    prof = sc.build_road(spec, length_m=length)
    # 1 cm points to the first at or past the end, so that the file covers the run it came from (a
    # measured road must: scenario._checked) whatever the length's last digits (40 km/h × 3 s).
    x = np.arange(math.ceil(length / 0.01 - 1e-6) + 1) * 0.01
    z = prof.height(x)
    # A full car on two tracks: both, in the two-track CSV a scenario reads back (road.type csv).
    both = sc.two_tracks(spec)
    columns, header = [x, z], "x_m,z_m"
    if both:
        columns, header = [x, z, sc.build_road(spec, length_m=length, track="right").height(x)], "x_m,z_left_m,z_right_m"
    _atomic_write(args.out, lambda p: np.savetxt(p, np.column_stack(columns), delimiter=",", header=header,
                                                 comments="", fmt="%.12g"))
    print(f"wrote {x.size} points over {length:.0f} m to {args.out}" + (" (left and right tracks)" if both else ""))
    if args.plot:
        from .plots import plot_road_psd

        _atomic_write(args.plot, lambda p: plot_road_psd(p, x, z, spec.road.road_class if spec.road.type == "iso8608" else None,
                                                          spec.road.waviness, title=spec.name))
        print(f"wrote {args.plot}")
    return EXIT_OK


# -- EHA study ----------------------------------------------------------------------------------------
def _eha_variants(text: str | None, default: str = "baseline,improved") -> list[str]:
    from .eha.params import PRESETS
    from .scenario import listed_twice

    if text is not None and not text.strip():
        raise UsageError(f"--variants: give comma-separated EHA presets ({', '.join(PRESETS)}), or leave the flag "
                         f"out for {default}")
    names = [s.strip() for s in (text or default).split(",")]
    for n in names:
        if n not in PRESETS:
            raise UsageError(f"unknown EHA variant {n!r}; allowed: {', '.join(PRESETS)}")
    if (twice := listed_twice(names)) is not None:
        raise UsageError(f"--variants: {twice!r} is listed twice; list each EHA variant once")
    return names


def _eha_params(names: list[str], sets: list[str] | None) -> dict[str, Any]:
    """Each named preset with the ``--set KEY=VALUE`` EHA overrides (flat parameter names), parsed as
    a scenario's ``--set`` is and checked, names and numbers, as its ``eha:`` is (``with_overrides``),
    then on the bench rig, before anything runs."""
    from . import scenario as sc
    from .eha import EHA, preset
    from .eha.bench import BENCH_DT_S, BENCH_LOAD_MASS_KG

    items = [s.strip().removeprefix("eha.") for s in sets or []]
    if (twice := sc.listed_twice([item.partition("=")[0].strip() for item in items])) is not None:
        raise UsageError(f"--set {twice}: set twice; set each parameter once")
    # "eha." only where there is a "=": a lone KEY gets the scenario's own "--set needs KEY=VALUE"
    overrides = sc.apply_sets({}, [f"eha.{item}" if "=" in item else item for item in items]).get("eha", {})
    params = {n: preset(n, **overrides) for n in names}
    for p in params.values():
        try:
            EHA(p, BENCH_DT_S, mode="position", load_mass_kg=BENCH_LOAD_MASS_KG)
        except ValueError as exc:
            raise UsageError(f"--set: {exc}") from None
    if overrides:
        print("with --set " + ", ".join(f"{k}={v:g}" for k, v in overrides.items())
              + " on every variant (the paper's columns are of its presets)")
    return params


def cmd_eha_analyze(args: argparse.Namespace) -> int:
    from .eha import preset
    from .eha.analysis import PAPER_FIGURES, analyze

    name = _eha_variants(args.variants, "baseline")[0]
    out = analyze(preset(name))
    notes = {
        "hydraulic_natural_frequency_hz": "Eq. 5 with Table 1 (M = 2000 kg) gives ~30 Hz; 250 Hz needs M ≈ 30 kg",
        "actuator_torque_nm": "Eq. 13 at the operating point; the paper's 0.049 N·m does not follow from it",
        "motor_power_w": "Eq. 18 gives ½·J(A/D)²(aη)²ω³; the paper prints 3.8 kW",
        "actuator_power_w": "Eq. 14 gives ½·M(aη)²ω³; the paper prints 33.8 W",
    }
    flat = {**{k: v for k, v in out.items() if k != "power_demand"}, **out["power_demand"]}
    print(f"EHA variant {name}: Sections 2-3 from the parameters (operating point a1 = 0.75 mm, η = 0.89125, 10 Hz)")
    print(f"{'figure':36s}{'ours':>14s}{'paper':>12s}  note")
    for key, val in flat.items():
        paper = PAPER_FIGURES.get(key)
        ps = f"{paper:.4g}" if paper is not None else ""
        note = notes.get(key, "") if name == "baseline" else ""
        if paper is not None and not note and abs(val / paper - 1) < 0.01:
            note = "agrees"
        print(f"{key:36s}{val:14.4g}{ps:>12s}  {note}")
    if args.json:
        _write_json(args.json, {"variant": name, **out, "paper": PAPER_FIGURES})
    if args.plot:
        from .plots import plot_load_characteristics

        names = _eha_variants(args.variants) if args.variants else ["baseline", "improved"]
        plot_load_characteristics(Path(args.plot), {n: preset(n) for n in names})
        print(f"wrote figures to {args.plot}")
    return EXIT_OK


PAPER_STEP = {0.02: {"baseline": (0.46, 2.3, 0.82), "improved": (0.47, 0.0, 0.58)},
              0.04: {"baseline": (0.48, 2.1, 0.85), "improved": (0.51, 0.0, 0.61)}}
PAPER_SINE = {"baseline": (18.24, 3.1), "improved": (15.12, 2.6)}


def cmd_eha_bench(args: argparse.Namespace) -> int:
    from .eha.bench import sine_test, step_test

    names = _eha_variants(args.variants)
    params = _eha_params(names, args.set)
    if args.test == "step":
        amp = (args.amplitude_mm if args.amplitude_mm is not None else 20.0) / 1000
        if not 0 < amp <= 0.05:
            raise UsageError(f"--amplitude-mm must be in (0, 50] for a step, got {amp * 1000:g}")
    else:
        amp = (args.amplitude_mm if args.amplitude_mm is not None else 10.0) / 1000
        if not 0 < amp <= 0.05:
            raise UsageError(f"--amplitude-mm must be in (0, 50], got {amp * 1000:g}")
    freq = args.frequency_hz if args.frequency_hz is not None else 2.0
    if not 0 < freq <= 100:
        raise UsageError(f"--frequency-hz must be in (0, 100], got {freq:g}")
    payload: dict[str, Any] = {"test": args.test, "amplitude_mm": amp * 1000, "variants": {}}
    traces = {}
    for n in names:
        if args.test == "step":
            res, k = step_test(params[n], amp)
            kpis = {"rise_time_s": k["rise_time_s"], "overshoot_pct": k["overshoot_pct"],
                    "settling_time_s": k["settling_time_s"], "disturbance_peak_mm": k["disturbance_peak_m"] * 1000}
        else:
            res, k = sine_test(params[n], amp, freq)
            payload["frequency_hz"] = freq
            kpis = {"phase_lag_deg": k["phase_lag_deg"], "max_tracking_error_mm": k["max_tracking_error_m"] * 1000,
                    "rms_tracking_error_mm": k["rms_tracking_error_m"] * 1000, "gain": k["gain"]}
        kpis["current_limit_time_fraction"] = res.time_at_current_limit_fraction
        kpis["peak_winding_temperature_c"] = float(res.winding_temperature_c.max())
        kpis["energy"] = res.energy
        payload["variants"][n] = kpis
        traces[n] = res
    _print_bench(args.test, amp, payload["variants"])
    if args.json:
        _write_json(args.json, payload)
    if args.plot:
        from .plots import plot_bench

        from .eha.bench import SINE_SETTLE_CYCLES

        skipped = SINE_SETTLE_CYCLES / freq if args.test == "sine" else 0.0
        plot_bench(Path(args.plot), args.test, amp, traces, skipped_s=skipped)
        print(f"wrote figures to {args.plot}")
    if args.rrd:
        from .recording import write_bench_recording

        _atomic_write(args.rrd, lambda p: write_bench_recording(
            p, title=f"{args.test}-{amp * 1000:g}mm", traces=traces,
            peak_torques={n: params[n].motor.peak_torque_nm for n in names}, scalar_hz=args.rrd_hz))
        print(f"wrote {args.rrd}")
        _spawn(args)
    return EXIT_OK


def _print_bench(test: str, amp: float, variants: dict[str, dict[str, Any]]) -> None:
    if test == "step":
        paper = PAPER_STEP.get(round(amp, 4), {})
        print(f"{amp * 1000:g} mm step, 5 kN load at 2.5 s   (paper: Table {3 if amp == 0.02 else 4})")
        print(f"{'variant':10s}{'rise s':>9s}{'paper':>7s}{'overshoot %':>13s}{'paper':>7s}{'settling s':>12s}"
              f"{'paper':>7s}{'dist. mm':>10s}")
        for n, k in variants.items():
            p = paper.get(n, (math.nan,) * 3)
            print(f"{n:10s}{k['rise_time_s']:9.3f}{p[0]:7.2f}{k['overshoot_pct']:13.2f}{p[1]:7.1f}"
                  f"{k['settling_time_s']:12.3f}{p[2]:7.2f}{k['disturbance_peak_mm']:10.3f}")
    else:
        print(f"{amp * 1000:g} mm sine   (paper: Table 5, 10 mm at 2 Hz)")
        print(f"{'variant':10s}{'lag deg':>9s}{'paper':>7s}{'max err mm':>12s}{'paper':>7s}{'rms err mm':>12s}")
        for n, k in variants.items():
            p = PAPER_SINE.get(n, (math.nan, math.nan))
            print(f"{n:10s}{k['phase_lag_deg']:9.2f}{p[0]:7.2f}{k['max_tracking_error_mm']:12.3f}{p[1]:7.1f}"
                  f"{k['rms_tracking_error_mm']:12.3f}")
    for n, k in variants.items():
        print(f"{n}: energy residual {k['energy']['residual_fraction']:.2e}, "
              f"time at current limit {k['current_limit_time_fraction'] * 100:.1f} %")


BODE_FREQUENCIES_HZ = [0.5, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60]


def cmd_eha_bode(args: argparse.Namespace) -> int:
    import numpy as np

    from .eha.bench import bandwidths, refined_response

    names = _eha_variants(args.variants)
    params = _eha_params(names, args.set)
    amp = (args.amplitude_mm if args.amplitude_mm is not None else 0.75) / 1000
    if not 0 < amp <= 0.05:
        raise UsageError(f"--amplitude-mm must be in (0, 50], got {amp * 1000:g}")
    f = np.array(BODE_FREQUENCIES_HZ, float)
    payload: dict[str, Any] = {"amplitude_mm": amp * 1000, "variants": {}}
    curves = {}
    print(f"closed-loop position response; small signal = 1e-3 mm (no limit acts), large signal = {amp * 1000:g} mm")
    print(f"{'variant':10s}{'small -3dB Hz':>15s}{'small -90° Hz':>15s}{'large -3dB Hz':>15s}{'large -90° Hz':>15s}")
    from .sim import progress_bar

    bar = progress_bar(True, 2 * len(names) * (f.size + 8), "eha bode", unit="frequency")  # 8: the corners' points
    tick = bar.update if bar is not None else None
    for n in names:
        small = refined_response(params[n], 1e-6, f, on_frequency=tick)
        large = refined_response(params[n], amp, f, on_frequency=tick)
        bs, bl = bandwidths(small), bandwidths(large)
        payload["variants"][n] = {"small_signal": {**bs, "frequency_hz": small["frequency_hz"],
                                                   "gain_db": 20 * np.log10(small["gain"]),
                                                   "phase_deg": small["phase_deg"],
                                                   "limits_active": bool(small["current_limit_fraction"].max() > 0)},
                                  "large_signal": {**bl, "frequency_hz": large["frequency_hz"],
                                                   "gain_db": 20 * np.log10(large["gain"]),
                                                   "phase_deg": large["phase_deg"],
                                                   "current_limit_fraction": large["current_limit_fraction"]}}
        curves[n] = (small, large)
        fmt = lambda v: f"{v:15.2f}" if math.isfinite(v) else f"{'> ' + str(f[-1]):>15s}"  # noqa: E731
        print(f"{n:10s}{fmt(bs['bandwidth_hz'])}{fmt(bs['phase_90_hz'])}{fmt(bl['bandwidth_hz'])}{fmt(bl['phase_90_hz'])}")
    if bar is not None:
        bar.close()
    print("paper (Figs. 4-5): about 5 Hz (baseline) and about 10 Hz (improved)")
    if args.json:
        _write_json(args.json, payload)
    if args.plot:
        from .plots import plot_bode

        plot_bode(Path(args.plot), curves)
        print(f"wrote figures to {args.plot}")
    return EXIT_OK


# -- sweeps and inverse design -------------------------------------------------------------------------
def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import SweepError, report, run_sweep

    if args.target[0] == "report":
        if len(args.target) != 2:
            raise UsageError("usage: suspension sweep report RESULTS.parquet [--plot DIR] [--metric NAME]")
        try:
            print(report(args.target[1], args.plot, args.metric))
        except SweepError as exc:
            raise UsageError(str(exc)) from None
        return EXIT_OK
    if len(args.target) != 1:
        raise UsageError("usage: suspension sweep SWEEP.yaml [--workers N | --dask ADDRESS] [--batch-size N] "
                         "[--out RESULTS.parquet]")
    if args.workers is not None and args.dask:
        raise UsageError("--workers and --dask exclude each other")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    from . import scenario as sc

    sweep_file = Path(args.target[0])
    if not sweep_file.is_file():  # a shipped sweep, by name or stem
        for candidate in (sc.scenario_dir() / "sweeps" / sweep_file.name,
                          sc.scenario_dir() / "sweeps" / f"{sweep_file.name}.yaml"):
            if candidate.is_file():
                sweep_file = candidate
                break
    out = Path(args.out) if args.out else Path(sweep_file.stem + ".parquet")
    try:
        rows = run_sweep(sweep_file, out, workers=args.workers, dask_address=args.dask, fresh=args.fresh,
                         batch_size=args.batch_size,
                         sets=args.set or [])
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    except KeyboardInterrupt:
        from .sweep import done_rows

        print(f"interrupted: {len(done_rows(out))} finished runs are on disk; run the same command to finish",
              file=sys.stderr)
        return 130
    return EXIT_OK if all(r["status"] == "ok" for r in rows) else EXIT_EXPECT


def cmd_list(args: argparse.Namespace) -> int:
    """Each shipped scenario and sweep with its description (the ``description:`` key, or the
    file's first comment line)."""
    from . import scenario as sc

    def describe(path: Path) -> str:
        first = ""
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.startswith("description:"):
                return line.split(":", 1)[1].strip().strip("'\"")
            if line.startswith("#") and not first:
                first = line.lstrip("# ").strip()
        return first

    print("scenarios (suspension run|compare NAME):")
    for path in sorted(sc.scenario_dir().glob("*.yaml")):
        print(f"  {path.stem:28s} {describe(path)}")
    print("sweeps (suspension sweep NAME):")
    for path in sorted((sc.scenario_dir() / "sweeps").glob("*.yaml")):
        print(f"  {path.stem:28s} {describe(path)}")
    return EXIT_OK


def cmd_design(args: argparse.Namespace) -> int:
    from .sweep import SweepError, design

    try:
        out = design(args.scenario, args.target, args.vary, variant=args.variant, sets=args.set, tol=args.tol)
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    print(out["message"])
    print(f"{len(out['runs'])} runs")
    if args.json:
        _write_json(args.json, out)
    return EXIT_OK if out["feasible"] else EXIT_EXPECT


# -- parser ---------------------------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        raise UsageError(f"{self.prog}: {message}")


def recording_args(sp: argparse.ArgumentParser, default_hz: float = 250.0) -> None:
    sp.add_argument("--rrd", metavar="PATH", help="write a Rerun recording (.rrd)")
    sp.add_argument("--rrd-hz", type=float, default=default_hz, help=f"scalar rate in the recording (default {default_hz:g} Hz)")
    sp.add_argument("--force", action="store_true", help="overwrite an existing --rrd file")
    sp.add_argument("--spawn", action="store_true", help="open the Rerun viewer on the recording")


def cmd_bench(args: argparse.Namespace) -> int:
    """``python -m benchmarks`` of the source checkout this package runs from, arguments passed on."""
    import subprocess

    root = Path(__file__).resolve().parent.parent
    if not (root / "benchmarks" / "__main__.py").is_file():
        raise UsageError("bench: the benchmarks live in the source checkout (benchmarks/), not in an installed "
                         "wheel; run it from a clone installed with pip install -e .")
    return subprocess.call([sys.executable, "-m", "benchmarks", *args.bench_args], cwd=root)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="suspension", description="EHA active suspension simulator")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def vehicle_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("scenario", help="YAML path or the name of a shipped scenario in roads/")
        sp.add_argument("--duration", type=float, help="simulated seconds (overrides duration_s)")
        sp.add_argument("--seed", type=int, help="road seed (overrides road.seed)")
        sp.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario field by dotted path")
        sp.add_argument("--json", metavar="PATH", help="write metrics and expectations as JSON")
        sp.add_argument("--report", metavar="REPORT.html",
                        help="one self-contained HTML comparison report: metric table (%% against passive), "
                             "traces, PSD with the Wk curve, actuator panels, time at each limit, the scenario")
        sp.add_argument("--traces", metavar="PATH",
                        help="write every variant's traces: .parquet or .csv, columns time_s and <variant>/<signal> (SI)")
        sp.add_argument("--skip-expect", action="store_true",
                        help="do not check the scenario's expect: block (say so, exit 0 unless the run fails)")
        recording_args(sp)

    run = sub.add_parser("run", help="run one variant of a scenario")
    vehicle_args(run)
    run.add_argument("--variant", help="variant name (default: the scenario's first)")
    run.set_defaults(func=cmd_run)
    cmp_ = sub.add_parser("compare", help="run all variants on the same road")
    vehicle_args(cmp_)
    cmp_.add_argument("--variants", help="comma-separated variant names (default: the scenario's)")
    cmp_.set_defaults(func=cmd_compare)

    road = sub.add_parser("road", help="export a scenario's front-track road profile")
    road.add_argument("scenario", help="YAML path or the name of a shipped scenario in roads/")
    road.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario field by dotted path")
    road.add_argument("--length-m", type=float, help="metres to export (default: the run's distance); the same road "
                                                     "whatever the length")
    road.add_argument("--out", required=True, help="CSV path (x_m,z_m)")
    road.add_argument("--plot", metavar="PATH", help="PNG of the PSD against the ISO 8608 class bands")
    road.set_defaults(func=cmd_road)

    sw = sub.add_parser("sweep", help="run a sweep file, or `sweep report RESULTS.parquet`",
                        usage="suspension sweep SWEEP [--workers N | --dask ADDRESS] [--batch-size N] "
                              "[--out RESULTS.parquet] [--set KEY=VALUE …] [--fresh]\n       suspension sweep report RESULTS.parquet "
                              "[--plot DIR] [--metric NAME]")
    sw.add_argument("target", nargs="+", metavar="SWEEP",
                    help="a sweep file's path or the stem of a shipped one (roads/sweeps/), or: report RESULTS.parquet")
    sw.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="a fixed override of every case (added to the sweep file's set:)")
    sw.add_argument("--workers", type=int, help="local worker threads (default: all cores)")
    sw.add_argument("--batch-size", type=int, metavar="N",
                    help="cars per fleet run in lockstep (default: each group cut evenly into one fleet more "
                         "than the local threads where each keeps 32 cars, else one per thread or Dask worker; "
                         "at most 256 cars); the rows do not depend on it")
    sw.add_argument("--dask", metavar="ADDRESS", help="a dask.distributed scheduler, e.g. tcp://host:8786")
    sw.add_argument("--out", metavar="RESULTS.parquet", help="results file (its rows also go to RESULTS.parquet.parts/)")
    sw.add_argument("--fresh", action="store_true",
                    help="delete the results of another sweep found at --out and start again")
    sw.add_argument("--plot", metavar="DIR", help="report: write PNG plots here")
    sw.add_argument("--metric", default="body_accel_wk_rms", help="report: the comfort metric")
    sw.set_defaults(func=cmd_sweep)
    ls = sub.add_parser("list", help="the shipped scenarios and sweeps, one line each")
    ls.set_defaults(func=cmd_list)
    de = sub.add_parser("design", help="smallest value of a monotone axis that meets a comfort target")
    de.add_argument("scenario", help="YAML path or the name of a shipped scenario in roads/")
    de.add_argument("--target", required=True, metavar="METRIC=VALUE", help="meet METRIC <= VALUE")
    de.add_argument("--vary", required=True, metavar="PATH=LOW:HIGH",
                    help="the monotone axis to bisect; HIGH:LOW where less is better")
    de.add_argument("--variant", help="the variant to run (default: the scenario's first EHA variant)")
    de.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario field by dotted path")
    de.add_argument("--tol", type=float, help="bracket width to stop at (default: range/200)")
    de.add_argument("--json", metavar="PATH", help="write the result and every run it took as JSON")
    de.set_defaults(func=cmd_design)

    bn = sub.add_parser("bench", help="performance benchmarks: python -m benchmarks [--duration S] "
                                      "[--peer-duration S] [--long] [--json PATH]", add_help=False)
    bn.add_argument("bench_args", nargs=argparse.REMAINDER)
    bn.set_defaults(func=cmd_bench)

    eha = sub.add_parser("eha", help="the paper's actuator study")
    esub = eha.add_subparsers(dest="eha_command", required=True, parser_class=_Parser)
    an = esub.add_parser("analyze", help="Sections 2-3 figures from the parameters")
    an.add_argument("--variants", "--variant", dest="variants", metavar="NAMES",
                    help="comma-separated EHA presets: the first is analysed (default baseline), all are plotted "
                         "(default baseline, improved)")
    an.add_argument("--json", metavar="PATH", help="write the figures, and the paper's beside them, as JSON")
    an.add_argument("--plot", metavar="DIR", help="write Fig. 3's load characteristics of --variants as PNGs")
    an.set_defaults(func=cmd_eha_analyze)
    be = esub.add_parser("bench", help="the paper's step / sine rig (Fig. 6)")
    be.add_argument("--test", choices=["step", "sine"], required=True, help="Fig. 6's step or sine test")
    be.add_argument("--amplitude-mm", type=float, help="step height or sine amplitude (default: the paper's)")
    be.add_argument("--frequency-hz", type=float, help="sine frequency (default 2 Hz)")
    be.add_argument("--variants", help="comma-separated EHA presets (default baseline, improved)")
    be.add_argument("--json", metavar="PATH", help="write the KPIs, and the paper's beside them, as JSON")
    be.add_argument("--plot", metavar="DIR", help="write the response plots as PNGs")
    be.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="an EHA parameter on every variant, e.g. seal_coulomb_friction_n=200 (repeatable)")
    recording_args(be, default_hz=1000.0)
    be.set_defaults(func=cmd_eha_bench)
    bo = esub.add_parser("bode", help="closed-loop position frequency response")
    bo.add_argument("--variants", help="comma-separated EHA presets (default baseline, improved)")
    bo.add_argument("--amplitude-mm", type=float, help="large-signal amplitude (default: the paper's 0.75 mm)")
    bo.add_argument("--json", metavar="PATH", help="write the curves and corner frequencies as JSON")
    bo.add_argument("--plot", metavar="DIR", help="write the Bode plots as PNGs")
    bo.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="an EHA parameter on every variant, e.g. rotor_coulomb_friction_nm=0.05 (repeatable)")
    bo.set_defaults(func=cmd_eha_bode)
    return p


def main(argv: list[str] | None = None) -> int:
    from .eha.params import ParameterError
    from .limits import MemoryBudgetError
    from .road import RoadError
    from .scenario import ScenarioError
    from .vehicle import VehicleError

    argv = sys.argv[1:] if argv is None else argv
    try:
        if argv[:1] == ["bench"]:  # every argument, options too, belongs to python -m benchmarks
            return cmd_bench(argparse.Namespace(bench_args=argv[1:]))
        parser = build_parser()
        if not argv:  # no command: the usage, as a start
            print(parser.format_help(), end="")
            return EXIT_BAD_INPUT
        args = parser.parse_args(argv)
        _check_outputs(args)
        code = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return code
    except BrokenPipeError:  # the reader (e.g. `| head`) has gone: stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + 13  # SIGPIPE
    except (UsageError, ScenarioError, ParameterError, RoadError, VehicleError, MemoryBudgetError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
