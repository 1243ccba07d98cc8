"""The benchmark command runs and its JSON has every figure (shape only: speed is never tested)."""

import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_benchmark_command_writes_every_figure(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, "-m", "benchmarks", "--duration", "0.4", "--peer-duration", "0.4",
                        "--rounds", "1", "--repeats", "1", "--json", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads(out.read_text())
    assert {"machine", "command", "cases", "ratios", "startup_run_1s_wall_s"} <= set(data)
    names = {c["case"] for c in data["cases"]}
    for expected in ("floor_python", "floor_rollout", "floor_compiled", "ours_quarter_baseline", "ours_quarter_improved",
                     "ours_half_baseline", "ours_half_improved", "ours_full_improved", "ours_python_quarter_improved",
                     "ours_multirate_quarter_improved", "ours_multirate_half_improved",
                     "recording_quarter_improved", "ours_quarter_improved_unrecorded", "command_run", "command_run_rrd", "hybrid_peer_improved",
                     "peer_lsoda_1e-03_improved", "peer_radau_1e-06_improved", "batch_1", "batch_16", "batch_256",
                     "fleet_floor_1", "fleet_floor_256", "fleet_floor_256_all_cores", "fleet_floor_256_positions_fixed",
                     "fleet_floor_256_positions_fixed_all_cores", "sweep_throughput_multirate",
                     "sweep_throughput_multirate_one_worker",
                     "sweep_throughput_default_step",
                     "sweep_fixed_cost", "sweep_fixed_cost_no_bytecode", "sweep_fixed_cost_warm", "dependency_floor",
                     "batch_floor_paired_256"):
        assert expected in names, expected
    for case in data["cases"]:
        assert case["wall_s"] > 0 and case["peak_rss_mb"] > 0
        assert case["real_time_factor"] > 0 or case["sim_s"] == 0  # the dependency floor simulates nothing
    ratios = data["ratios"]
    for key in ("ours_over_floor_per_sim_s", "full_over_half_per_sim_s", "python_loop_over_floor", "recording_overhead",
                "recording_overhead_command", "hybrid_peer_over_ours",
                "batch_256_cheaper_than_1", "loosest_peer_over_ours", "loosest_peer_over_ours_multirate",
                "multirate_rms_deviation", "batch_256_over_mujoco_floor_256",
                "batch_256_stepping_over_mujoco_floor_256", "batch_256_stepping_cheaper_than_single_run", "sweep_car_s_per_wall_s_multirate",
                "sweep_car_s_per_wall_s_default_step", "sweep_default_step_over_mujoco_floor", "sweep_fixed_cost_s",
                "sweep_fixed_cost_no_bytecode_s", "sweep_fixed_cost_warm_s", "dependency_floor_s",
                "sweep_fixed_cost_beyond_dependencies_s",
                "dependency_floor_imports_s", "dependency_floor_llvmlite_setup_s",
                "mujoco_floor_car_s_per_wall_s_default_step_one_core_times_cores",
                "sweep_default_step_over_mujoco_floor_one_core_times_cores", "sweep_multirate_all_workers_over_one",
                "sweep_default_step_over_mujoco_floor_bound", "batch_256_stepping_over_mujoco_floor_256_paired",
                "batch_256_stepping_over_mujoco_floor_256_paired_best",
                "fleet_floor_positions_fixed_us_per_vehicle_step_256", "batch_256_stepping_over_mujoco_positions_fixed_256",
                "batch_256_stepping_over_mujoco_positions_fixed_256_paired",
                "batch_256_stepping_over_mujoco_positions_fixed_256_paired_best",
                "mujoco_positions_fixed_car_s_per_wall_s_default_step", "sweep_default_step_over_mujoco_positions_fixed"):
        assert isinstance(ratios[key], float)
    for key in ("sweep_fixed_cost_beyond_dependencies_s", "recording_overhead", "recording_overhead_command"):
        assert len(ratios[f"{key}_rounds"]) == 1  # a round each, as --rounds says
        assert ratios[key] == ratios[f"{key}_rounds"][0]  # the median of the rounds
    paired = next(c for c in data["cases"] if c["case"] == "batch_floor_paired_256")
    # (at this test's 40 ms rounds the set-up's jitter swamps the steps: a ratio may even be negative)
    for key in ("ratio_rounds", "ratio_rounds_positions_fixed"):
        assert len(paired[key]) == paired["rounds"] and all(math.isfinite(r) for r in paired[key])
    assert set(ratios["peer_over_ours"]) == {c for c in names if c.startswith("peer_")}


def test_the_fleet_profile_still_finds_every_part_it_takes_out():
    """The profile edits a copy of step.py by exact lines; a change to the step must update it."""
    sys.path.insert(0, str(ROOT))
    from benchmarks import profile_fleet

    source = profile_fleet.SOURCE.read_text()
    for stage, edits in profile_fleet.STAGES:
        for old, _ in edits:
            assert old in source, (stage, old)


def test_the_sweep_timeline_times_every_chunk_of_every_fleet(tmp_path):
    """``benchmarks.sweep_timeline`` sees each fleet's chunks (a simulated second each) on the
    threads that ran them: the 256 cases × 2 s on two threads are three fleets of two chunks."""
    from benchmarks.sweep_timeline import timeline

    t = timeline(1e-3, 2.0, None, tmp_path / "t.parquet", workers=2)
    threads = t["threads"].values()
    assert sum(th["chunks"] for th in threads) == 3 * 2 and 1 <= len(t["threads"]) <= 2
    for th in threads:
        assert 0.0 < th["first_s"] < th["last_s"] <= t["wall_s"] and 0.0 < th["busy_s"] <= th["last_s"] - th["first_s"]
