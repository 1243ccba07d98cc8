"""``python -m benchmarks [--duration S] [--peer-duration S] [--long] [--json PATH] [--rounds N] [--repeats N]``

Measures, in one run on this machine, each case in a fresh process (so peak RSS is its own; the
short cases ``--repeats`` times (3), keeping the median, and the cases of the ratios to MuJoCo's fleet floor,
with the sweep's fixed cost and its dependency floor and the recording beside its unrecorded twin, ``--rounds`` times in turn; and the batch of 256 against its floor once more, paired in one process):
floor (bare mj_step loop, mujoco.rollout, and MuJoCo's own cost for fleets of 1 and 256 cars), ours (coupled default scenario: quarter and half car,
baseline and improved; and the improved EHA with a 1 ms multirate physics step), peer (solve_ivp
LSODA/Radau on a smoothed ODE of the same system, and solve_ivp between the discrete drive's ticks),
batches (fleets of 1, 16 and 256 cars), the throughput sweep (roads/sweeps/throughput_256.yaml at
the 1 ms and the 0.2 ms step) and a sweep's fixed cost (a fresh command with and without our
bytecode, a warm process, and the
floor of a process that only imports the dependencies), recording (--rrd on), start-up of the CLI, and with
``--long`` a one-hour drive for the memory target. Prints a table and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

from .cases import SETUP_PROBE_S

ROOT = Path(__file__).resolve().parent.parent

PEER_RTOLS = ("1e-02", "1e-03", "1e-06")


def paired_seconds(peer_duration: float) -> float:
    """Simulated seconds of each round's floor and batch in ``batch_floor_paired_256`` (at least four
    times the set-up probe's, which the batch's steps are the difference from; its ratios mean
    something from rounds of about 1 s, where the batch's steps outweigh its set-up's jitter)."""
    return min(2.0, max(peer_duration / 10.0, 4.0 * SETUP_PROBE_S))


def run_case(name: str, duration: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-m", "benchmarks.cases", name, str(duration)], capture_output=True,
                         text=True, check=True, cwd=ROOT, env=env)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["case"] = name
    if "steps" in result:
        result["us_per_step"] = result["wall_s"] / result["steps"] * 1e6
    result["real_time_factor"] = result["sim_s"] / result["wall_s"]
    return result


def startup_s() -> float:
    """Wall time of `suspension run` on a 1 s scenario, whole process."""
    from .cases import _command_wall_s

    return _command_wall_s("run", "iso8608_c_72kmh", "--variant", "improved", "--duration", "1", "--skip-expect")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per vehicle case")
    ap.add_argument("--peer-duration", type=float, default=20.0, help="simulated seconds for the solve_ivp peers")
    ap.add_argument("--long", action="store_true", help="also a one-hour drive (memory target)")
    ap.add_argument("--json", default="benchmarks/results.json")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the cases timed in turn for the fleet ratios")
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs of each short case, keeping the median (1: a check of the figures' shape)")
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.rounds < 1:
        ap.error("--repeats and --rounds must be 1 or more")
    d, dp = args.duration, args.peer_duration
    batch_s = {1: dp, 16: dp, 256: dp}  # simulated seconds per car: as long as a sweep case, so set-up is amortised as there
    cases = [("floor_python", d), ("floor_rollout", d), ("floor_compiled", d), ("ours_quarter_passive", d),
             ("ours_quarter_baseline", d), ("ours_quarter_improved", d), ("ours_half_baseline", d), ("ours_half_improved", d),
             ("ours_full_improved", d), ("ours_multirate_quarter_improved", d), ("ours_multirate_half_improved", d),
             ("ours_python_quarter_improved", d), ("ours_python_half_improved", d),
             ("ours_quarter_improved", dp), ("ours_multirate_quarter_improved", dp),
             ("hybrid_peer_improved", dp)]
    cases += [(f"peer_{m}_{r}_improved", dp) for m in ("lsoda", "radau") for r in PEER_RTOLS]
    cases += [(f"batch_{n}", s) for n, s in batch_s.items() if n != 256]
    cases += [("fleet_floor_1", dp)]
    sweep_s = min(20.0, d)  # simulated seconds per case of the throughput sweep (its file says 20)
    cases += [("sweep_throughput_multirate", sweep_s), ("sweep_throughput_multirate_one_worker", sweep_s),
              ("sweep_fixed_cost_no_bytecode", 0.01), ("sweep_fixed_cost_warm", 0.01),
              ("batch_floor_paired_256", paired_seconds(dp))]
    if args.long:
        cases.append(("ours_quarter_improved", 3600.0))
        cases.append(("recording_quarter_improved", 600.0))  # memory of a streamed recording, flat in duration
    # The cases of the two ratios to MuJoCo's fleet floor (the batch of 256 against the floor on one
    # core, the 0.2 ms sweep against the floor on every core) run in turn, ``--rounds`` times, each keeping
    # its median: this VM's speed drifts by 10-25 % over minutes, and a ratio of two cases timed
    # minutes apart would carry that drift.
    paired = [("batch_256", batch_s[256]), ("fleet_floor_256", dp / 4), ("sweep_throughput_default_step", sweep_s),
              ("fleet_floor_256_all_cores", dp / 4), ("fleet_floor_256_positions_fixed", dp / 4),
              ("fleet_floor_256_positions_fixed_all_cores", dp / 4),
              # the fixed cost beside the process that only imports the dependencies, each round
              # seconds apart: their difference, our own share, is the VM's hour taken out
              ("sweep_fixed_cost", 0.01), ("dependency_floor", 0.0),
              # the recording beside the same run unrecorded, and the command with --rrd beside it
              # without: minutes apart, a slow hour once gave the recording a negative overhead
              ("recording_quarter_improved", d), ("ours_quarter_improved_unrecorded", d),
              ("command_run_rrd", d), ("command_run", d)]
    results = []

    def keep_median(name: str, dur: float, runs: list[dict]) -> None:
        runs = sorted(runs, key=lambda x: x["wall_s"])
        r = runs[len(runs) // 2]
        r["wall_s_runs"] = [x["wall_s"] for x in runs]
        results.append(r)
        print(f"  {name:32s} {dur:7.0f} s  wall {r['wall_s']:8.3f} s  RTF {r['real_time_factor']:8.1f}"
              + (f"  {r['us_per_step']:6.2f} µs/step" if "us_per_step" in r else "")
              + f"  RSS {r['peak_rss_mb']:6.0f} MB", flush=True)

    for name, dur in cases:
        # The short cases run three times and keep the median: one stray process on a 2-core machine
        # moves a 1 s case by 10-30 %, and the ratios quoted are between such cases.
        reps = args.repeats if dur <= 60.0 and not name.startswith(("ours_python", "peer", "hybrid", "batch")) else 1
        keep_median(name, dur, [run_case(name, dur) for _ in range(reps)])
    rounds: dict[str, list[dict]] = {name: [] for name, _ in paired}
    for _ in range(args.rounds):
        for name, dur in paired:
            rounds[name].append(run_case(name, dur))
    for name, dur in paired:
        keep_median(name, dur, rounds[name])
    by = {(r["case"], r["sim_s"]): r for r in results}
    floor = by[("floor_python", d)]
    ours_q = by[("ours_quarter_improved", d)]
    ours_p = by[("ours_quarter_improved", dp)]
    multi_p = by[("ours_multirate_quarter_improved", dp)]
    peers = [r for r in results if r["case"].startswith("peer_")]
    # The tight reference: solve_ivp at rtol 1e-8 between the drive's ticks (the exact discrete system).
    reference = by[("hybrid_peer_improved", dp)]
    within = [r for r in peers if abs(r["body_accel_rms"] / reference["body_accel_rms"] - 1) < 0.01]
    # The peer to beat: the loosest tolerance within 1 %, and of the methods there, the faster.
    loosest_rtol = max(float(r["case"].split("_")[2]) for r in within or peers)
    loosest = min((r for r in within or peers if float(r["case"].split("_")[2]) == loosest_rtol),
                  key=lambda r: r["wall_s"])
    ratios = {
        "ours_over_floor_per_sim_s": ours_q["wall_s"] / floor["wall_s"],
        "ours_over_rollout_per_sim_s": ours_q["wall_s"] / by[("floor_rollout", d)]["wall_s"],
        "ours_over_mujoco_only_per_sim_s": ours_q["wall_s"] / by[("floor_compiled", d)]["wall_s"],
        "python_loop_over_floor": by[("ours_python_quarter_improved", d)]["wall_s"] / floor["wall_s"],
        "python_loop_over_compiled": by[("ours_python_quarter_improved", d)]["wall_s"] / ours_q["wall_s"],
        "ours_baseline_over_floor": by[("ours_quarter_baseline", d)]["wall_s"] / floor["wall_s"],
        "peer_over_ours": {r["case"]: r["wall_s"] / ours_p["wall_s"] for r in peers},
        "hybrid_peer_over_ours": by[("hybrid_peer_improved", dp)]["wall_s"] / ours_p["wall_s"],
        "peer_rms_deviation": {r["case"]: r["body_accel_rms"] / ours_p["body_accel_rms"] - 1 for r in peers},
        "hybrid_peer_rms_deviation": reference["body_accel_rms"] / ours_p["body_accel_rms"] - 1,
        "peers_within_1pct_of_reference": [r["case"] for r in within],
        "loosest_peer_within_1pct": loosest["case"],
        "loosest_peer_over_ours": loosest["wall_s"] / ours_p["wall_s"],
        "multirate_over_ours_per_sim_s": by[("ours_multirate_quarter_improved", d)]["wall_s"] / ours_q["wall_s"],
        "full_over_half_per_sim_s": by[("ours_full_improved", d)]["wall_s"] / by[("ours_half_improved", d)]["wall_s"],
        "multirate_half_over_ours_per_sim_s": (by[("ours_multirate_half_improved", d)]["wall_s"]
                                               / by[("ours_half_improved", d)]["wall_s"]),
        "multirate_rms_deviation": multi_p["body_accel_rms"] / ours_p["body_accel_rms"] - 1,
        "multirate_rms_deviation_from_reference": multi_p["body_accel_rms"] / reference["body_accel_rms"] - 1,
        "ours_rms_deviation_from_reference": ours_p["body_accel_rms"] / reference["body_accel_rms"] - 1,
        "loosest_peer_over_ours_multirate": loosest["wall_s"] / multi_p["wall_s"],
        "batch_us_per_vehicle_step": {n: by[(f"batch_{n}", s * n)]["us_per_step"] for n, s in batch_s.items()},
        # the same without the batch's set-up and metrics (the floor's and the single runs' walls have none)
        "batch_us_per_vehicle_step_stepping": {n: by[(f"batch_{n}", s * n)]["us_per_step_stepping"]
                                               for n, s in batch_s.items()},
    }
    ratios["batch_256_cheaper_than_1"] = (ratios["batch_us_per_vehicle_step"][1]
                                          / ratios["batch_us_per_vehicle_step"][256])
    ratios["batch_256_cheaper_than_single_run"] = ours_p["us_per_step"] / ratios["batch_us_per_vehicle_step"][256]
    floor_256 = by[("fleet_floor_256", dp / 4 * 256)]["us_per_step"]
    ratios["fleet_floor_us_per_vehicle_step"] = {1: by[("fleet_floor_1", dp)]["us_per_step"], 256: floor_256}
    ratios["batch_256_over_mujoco_floor_256"] = ratios["batch_us_per_vehicle_step"][256] / floor_256
    stepping_256 = ratios["batch_us_per_vehicle_step_stepping"][256]
    ratios["batch_256_stepping_over_mujoco_floor_256"] = stepping_256 / floor_256
    ratios["batch_256_stepping_cheaper_than_single_run"] = ours_p["us_per_step"] / stepping_256
    # the same ratio with each round's two walls seconds apart in one process (the VM's drift cancels)
    paired_case = next(r for r in results if r["case"] == "batch_floor_paired_256")
    ratios["batch_256_stepping_over_mujoco_floor_256_paired"] = paired_case["ratio_median"]
    ratios["batch_256_stepping_over_mujoco_floor_256_paired_rounds"] = paired_case["ratio_rounds"]
    ratios["batch_256_stepping_over_mujoco_floor_256_paired_best"] = paired_case["ratio_best"]
    # The same against MuJoCo's cost of the calls our step makes for these cars (the quarter car's
    # position stage run once, ``vehicle.position_stage_constant``): our own arithmetic's share.
    fixed_256 = by[("fleet_floor_256_positions_fixed", dp / 4 * 256)]["us_per_step"]
    ratios["fleet_floor_positions_fixed_us_per_vehicle_step_256"] = fixed_256
    ratios["batch_256_stepping_over_mujoco_positions_fixed_256"] = stepping_256 / fixed_256
    ratios["batch_256_stepping_over_mujoco_positions_fixed_256_paired"] = paired_case["ratio_median_positions_fixed"]
    ratios["batch_256_stepping_over_mujoco_positions_fixed_256_paired_best"] = paired_case["ratio_best_positions_fixed"]
    cpus = os.cpu_count() or 1
    # MuJoCo's own floor for the throughput sweep's cars at 0.2 ms: every core stepping fleets of 256,
    # measured with every core busy at once (this VM's two cores do not give twice one core's
    # rate), and, as the issue first put it, one core's rate times the cores.
    all_cores = by[("fleet_floor_256_all_cores", dp / 4 * 256 * cpus)]
    ratios["mujoco_floor_car_s_per_wall_s_default_step"] = all_cores["sim_s"] / all_cores["wall_s"]
    ratios["mujoco_floor_car_s_per_wall_s_default_step_one_core_times_cores"] = cpus / (floor_256 * 1e-6 * 5000.0)
    for step in ("multirate", "default_step"):
        ratios[f"sweep_car_s_per_wall_s_{step}"] = by[(f"sweep_throughput_{step}", 256 * sweep_s)]["car_s_per_wall_s"]
    ratios["sweep_multirate_all_workers_over_one"] = (
        ratios["sweep_car_s_per_wall_s_multirate"]
        / by[("sweep_throughput_multirate_one_worker", 256 * sweep_s)]["car_s_per_wall_s"])
    ratios["sweep_default_step_over_mujoco_floor"] = (ratios["sweep_car_s_per_wall_s_default_step"]
                                                      / ratios["mujoco_floor_car_s_per_wall_s_default_step"])
    fixed_all = by[("fleet_floor_256_positions_fixed_all_cores", dp / 4 * 256 * cpus)]
    ratios["mujoco_positions_fixed_car_s_per_wall_s_default_step"] = fixed_all["sim_s"] / fixed_all["wall_s"]
    ratios["sweep_default_step_over_mujoco_positions_fixed"] = (
        ratios["sweep_car_s_per_wall_s_default_step"] / ratios["mujoco_positions_fixed_car_s_per_wall_s_default_step"])
    ratios["sweep_default_step_over_mujoco_floor_one_core_times_cores"] = (
        ratios["sweep_car_s_per_wall_s_default_step"]
        / ratios["mujoco_floor_car_s_per_wall_s_default_step_one_core_times_cores"])
    ratios["sweep_fixed_cost_s"] = by[("sweep_fixed_cost", 0.02)]["wall_s"]
    ratios["sweep_fixed_cost_no_bytecode_s"] = by[("sweep_fixed_cost_no_bytecode", 0.02)]["wall_s"]
    ratios["sweep_fixed_cost_warm_s"] = by[("sweep_fixed_cost_warm", 0.02)]["wall_s"]
    floor_process = by[("dependency_floor", 0.0)]
    ratios["dependency_floor_s"] = floor_process["wall_s"]
    ratios["dependency_floor_imports_s"] = floor_process["imports_s"]
    ratios["dependency_floor_llvmlite_setup_s"] = floor_process["llvmlite_setup_s"]
    ours_rounds = [f["wall_s"] - p["wall_s"] for f, p in zip(rounds["sweep_fixed_cost"], rounds["dependency_floor"])]
    ratios["sweep_fixed_cost_beyond_dependencies_s_rounds"] = ours_rounds
    ratios["sweep_fixed_cost_beyond_dependencies_s"] = statistics.median(ours_rounds)
    # each round's recorded wall over its unrecorded one, seconds apart; the median of the rounds
    for key, (recorded, bare) in {"recording_overhead": ("recording_quarter_improved", "ours_quarter_improved_unrecorded"),
                                  "recording_overhead_command": ("command_run_rrd", "command_run")}.items():
        ratios[f"{key}_rounds"] = [r["wall_s"] / b["wall_s"] - 1 for r, b in zip(rounds[recorded], rounds[bare])]
        ratios[key] = statistics.median(ratios[f"{key}_rounds"])
    # The most the 0.2 ms sweep could reach of MuJoCo's floor if everything of ours were free: MuJoCo's
    # calls for its cars (as the step makes them: their position stage run once) on every core, after
    # the process that only imports the dependencies and sets llvmlite up (a whole command cannot pay
    # less before its first step).
    mujoco_s = 256 * sweep_s / ratios["mujoco_positions_fixed_car_s_per_wall_s_default_step"]
    ratios["sweep_default_step_over_mujoco_floor_bound"] = (
        256 * sweep_s / (mujoco_s + ratios["dependency_floor_s"]) / ratios["mujoco_floor_car_s_per_wall_s_default_step"])
    start = startup_s()
    payload = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                           "cpus": os.cpu_count()},
               "command": "python -m benchmarks " + " ".join(argv if argv is not None else sys.argv[1:]),
               "cases": results, "ratios": ratios, "startup_run_1s_wall_s": start}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(payload, indent=2) + "\n")
    print(f"\nours / bare mj_step loop:      {ratios['ours_over_floor_per_sim_s']:.2f}×  (target ≤ 2×)")
    print(f"ours / mujoco.rollout:         {ratios['ours_over_rollout_per_sim_s']:.2f}×")
    print(f"ours / MuJoCo's steps alone:   {ratios['ours_over_mujoco_only_per_sim_s']:.2f}×  (mj_step1 + mj_step2 "
          f"from a numba loop)")
    print(f"Python loop / bare loop:       {ratios['python_loop_over_floor']:.2f}×  "
          f"({ratios['python_loop_over_compiled']:.1f}× the compiled loop)")
    print(f"full car / half car:           {ratios['full_over_half_per_sim_s']:.2f}× per simulated second "
          f"(improved EHA; target ≤ 2.5×)")
    print(f"recording overhead:            {ratios['recording_overhead'] * 100:.0f} % of the run, "
          f"{ratios['recording_overhead_command'] * 100:.0f} % of the whole `suspension run` command (target ≤ 25 %; "
          f"medians of {len(ratios['recording_overhead_rounds'])} rounds, each beside its unrecorded twin: "
          f"{min(ratios['recording_overhead_rounds']) * 100:.0f}…{max(ratios['recording_overhead_rounds']) * 100:.0f} % "
          f"and {min(ratios['recording_overhead_command_rounds']) * 100:.0f}…"
          f"{max(ratios['recording_overhead_command_rounds']) * 100:.0f} %)")
    for case, ratio in ratios["peer_over_ours"].items():
        print(f"{case:32s} {ratio:6.2f}× our time, body-accel RMS {ratios['peer_rms_deviation'][case] * 100:+.2f} % vs ours")
    print(f"loosest peer within 1 % of the tight reference: {ratios['loosest_peer_within_1pct']}, "
          f"{ratios['loosest_peer_over_ours']:.2f}× our time (target ≥ 10×)")
    print(f"multirate (1 ms MuJoCo step, EHA at 0.2 ms inside): {ratios['multirate_over_ours_per_sim_s']:.2f}× our "
          f"time (half car {ratios['multirate_half_over_ours_per_sim_s']:.2f}×), body-accel RMS "
          f"{ratios['multirate_rms_deviation'] * 100:+.3f} % vs ours; loosest peer "
          f"{ratios['loosest_peer_over_ours_multirate']:.2f}× its time (target ≥ 10×)")
    print(f"{'hybrid_peer_improved':32s} {ratios['hybrid_peer_over_ours']:6.2f}× our time, "
          f"body-accel RMS {ratios['hybrid_peer_rms_deviation'] * 100:+.3f} % vs ours")
    for n, us in ratios["batch_us_per_vehicle_step"].items():
        print(f"batch of {n:3d}: {us:6.2f} µs per vehicle-step")
    print(f"batch 256 vs batch 1: {ratios['batch_256_cheaper_than_1']:.1f}× cheaper per vehicle-step; "
          f"vs a single run: {ratios['batch_256_cheaper_than_single_run']:.1f}×")
    print(f"batch 256 vs MuJoCo's own floor for 256 cars ({floor_256:.3f} µs/car-step): its steps "
          f"{stepping_256:.3f} µs/car-step, {ratios['batch_256_stepping_over_mujoco_floor_256']:.2f}× (target ≤ 1.3×); "
          f"the whole call with its set-up and metrics {ratios['batch_256_over_mujoco_floor_256']:.2f}×; vs a single "
          f"run {ratios['batch_256_stepping_cheaper_than_single_run']:.1f}× cheaper (whole call "
          f"{ratios['batch_256_cheaper_than_single_run']:.1f}×; target ≥ 3×)")
    paired = ratios["batch_256_stepping_over_mujoco_floor_256_paired_rounds"]
    print(f"the same, paired in one process ({len(paired)} rounds, each the floor's and the batch's walls seconds "
          f"apart): median {ratios['batch_256_stepping_over_mujoco_floor_256_paired']:.3f}× (rounds "
          f"{min(paired):.3f}–{max(paired):.3f}×; target ≤ 1.3×); its best rounds "
          f"{ratios['batch_256_stepping_over_mujoco_floor_256_paired_best']:.3f}×")
    print(f"against MuJoCo's cost of the calls the batch makes for these cars (their position stage run once, "
          f"{fixed_256:.3f} µs/car-step): {ratios['batch_256_stepping_over_mujoco_positions_fixed_256']:.2f}×, paired "
          f"{ratios['batch_256_stepping_over_mujoco_positions_fixed_256_paired']:.3f}× (best rounds "
          f"{ratios['batch_256_stepping_over_mujoco_positions_fixed_256_paired_best']:.3f}×): our arithmetic's share")
    print(f"sweep throughput_256, 1 ms multirate step: {ratios['sweep_car_s_per_wall_s_multirate']:.0f} car-s per "
          f"wall-s (target ≥ 1000); {ratios['sweep_multirate_all_workers_over_one']:.2f}× its rate on one worker")
    print(f"sweep throughput_256, 0.2 ms step: {ratios['sweep_car_s_per_wall_s_default_step']:.0f} car-s per wall-s, "
          f"{ratios['sweep_default_step_over_mujoco_floor'] * 100:.0f} % of MuJoCo's own floor "
          f"({ratios['mujoco_floor_car_s_per_wall_s_default_step']:.0f} on {cpus} cores at once; target ≥ 80 %); "
          f"{ratios['sweep_default_step_over_mujoco_floor_one_core_times_cores'] * 100:.0f} % of one core's floor "
          f"times {cpus} ({ratios['mujoco_floor_car_s_per_wall_s_default_step_one_core_times_cores']:.0f}); at most "
          f"{ratios['sweep_default_step_over_mujoco_floor_bound'] * 100:.0f} % with all of ours free, after the "
          f"dependencies' import ({ratios['dependency_floor_s']:.2f} s); "
          f"{ratios['sweep_default_step_over_mujoco_positions_fixed'] * 100:.0f} % of MuJoCo's rate for the calls the "
          f"sweep makes ({ratios['mujoco_positions_fixed_car_s_per_wall_s_default_step']:.0f} on {cpus} cores)")
    print(f"sweep fixed cost (2 cases of 10 ms, whole command, our package byte-compiled): "
          f"{ratios['sweep_fixed_cost_s']:.2f} s (target ≤ 1 s); {ratios['sweep_fixed_cost_no_bytecode_s']:.2f} s "
          f"compiling our sources in the command (PYTHONDONTWRITEBYTECODE, a checkout); "
          f"of which a process that only imports the dependencies and sets llvmlite up: {ratios['dependency_floor_s']:.2f} s "
          f"(imports {ratios['dependency_floor_imports_s']:.2f} s, llvmlite {ratios['dependency_floor_llvmlite_setup_s']:.2f} s); "
          f"the command beyond that process, round by round: median "
          f"{ratios['sweep_fixed_cost_beyond_dependencies_s']:.2f} s (rounds "
          f"{min(ours_rounds):.2f}–{max(ours_rounds):.2f} s)")
    print(f"sweep fixed cost in a warm process (sweep.run_sweep, second sweep): {ratios['sweep_fixed_cost_warm_s']:.3f} s")
    print(f"start-up, `suspension run` of 1 s: {start:.2f} s wall (target < 2 s)")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
