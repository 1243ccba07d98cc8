"""Sweeps: same rows on local threads and a cluster, for any batch size, loss-free interruption,
failures, design."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from suspension.cli import main
from suspension.sweep import SweepError, design, expand_cases, load_sweep, read_table, run_case, run_sweep

ROADS = Path(__file__).resolve().parent.parent / "roads"


def _sweep_file(tmp_path, axes, extra="", name="s.yaml", duration=1.0):
    p = tmp_path / name
    p.write_text(f"base: {ROADS / 'iso8608_c_72kmh.yaml'}\nvariants: [baseline]\nset: {{duration_s: {duration}}}\n"
                 f"axes:\n{axes}{extra}")
    return p


AXES = "  eha.inertia_scale: [1.0, 0.46]\n  eha.peak_torque_nm: {linspace: [10, 20, 2]}\n"


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_grid_random_and_lhs_expansion(tmp_path):
    spec, _ = load_sweep(_sweep_file(tmp_path, AXES))
    assert len(expand_cases(spec)) == 4
    lhs = _sweep_file(tmp_path, "  eha.inertia_scale: {range: [0.4, 1.0]}\n  road.class: [B, C]\n",
                      "sample: {lhs: 10, seed: 3}\n", "l.yaml")
    spec, _ = load_sweep(lhs)
    cases = expand_cases(spec)
    scales = sorted(c["eha.inertia_scale"] for c in cases)
    # one point in each tenth of the range: the defining property of a Latin hypercube
    assert [int((x - 0.4) / 0.06) for x in scales] == list(range(10))
    assert expand_cases(spec) == cases  # seeded


def test_bad_sweep_files_fail_clearly(tmp_path):
    with pytest.raises(SweepError, match="unknown key"):
        load_sweep(_sweep_file(tmp_path, AXES, "bogus: 1\n"))
    with pytest.raises(SweepError, match="road.class"):
        load_sweep(_sweep_file(tmp_path, "  road.class: [Z]\n", name="z.yaml"))
    with pytest.raises(SweepError, match="needs sample"):
        load_sweep(_sweep_file(tmp_path, "  eha.inertia_scale: {range: [0.4, 1.0]}\n", name="r.yaml"))
    assert main(["sweep", str(tmp_path / "missing.yaml"), "--workers", "1"]) == 2


def test_local_threads_and_a_dask_cluster_give_identical_rows(tmp_path):
    from dask.distributed import LocalCluster

    sweep = _sweep_file(tmp_path, AXES)
    local = run_sweep(sweep, tmp_path / "a.parquet", workers=2, progress=False, log=lambda *_: None)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = run_sweep(sweep, tmp_path / "b.parquet", dask_address=cluster.scheduler_address, progress=False,
                           log=lambda *_: None)
    assert _strip(local) == _strip(remote)
    assert _strip(read_table(tmp_path / "a.parquet")) == _strip(read_table(tmp_path / "b.parquet"))
    assert all(r["status"] == "ok" for r in local) and len(local) == 4
    # the ordering the paper argues for, on the road: lower inertia and more torque ride better
    by = {(r["eha.inertia_scale"], r["eha.peak_torque_nm"]): r["body_accel_rms"] for r in local}
    assert by[(0.46, 20.0)] < by[(1.0, 10.0)]


def test_batched_rows_equal_single_runs_whatever_the_workers_and_batch_size(tmp_path):
    """Cases batched into fleets give each row the metrics of its case run alone, and the same rows
    for 1 or 2 workers and batch sizes 1, 7 and 64."""
    axes = ("  eha.inertia_scale: [1.0, 0.7, 0.46]\n  eha.peak_torque_nm: [10, 20]\n  road.seed: [1, 2]\n"
            "  vehicle.sprung_mass_kg: [1800, 2200]\n")
    sweep = _sweep_file(tmp_path, axes, duration=1.0)
    runs = {}
    for workers, size in ((1, 1), (2, 7), (2, 64), (1, None)):
        runs[(workers, size)] = _strip(run_sweep(sweep, tmp_path / f"w{workers}b{size}.parquet", workers=workers,
                                                 batch_size=size, progress=False, log=lambda *_: None))
    first = runs[(1, 1)]
    assert len(first) == 24 and all(r["status"] == "ok" for r in first)
    for rows in runs.values():
        assert rows == first
    spec, base = load_sweep(sweep)
    for row in first[::5]:
        case = {k: row[k] for k in ("eha.inertia_scale", "eha.peak_torque_nm", "road.seed", "vehicle.sprung_mass_kg")}
        alone = run_case(str(base), [f"{k}={v}" for k, v in {**spec.set, **case}.items()], row["variant"])
        for key, value in alone.items():
            if isinstance(value, float) and key != "wall_s":
                assert row[key] == value, key  # exactly: the issue asks 1e-9


def test_local_fleets_outnumber_the_threads_where_each_keeps_enough_cars():
    """Local threads take fleets in turn (``interleave``), so a group is cut into one fleet more than
    there are threads where each keeps 32 cars, into one per thread where it would not; a Dask
    cluster gets one per worker; ``--batch-size`` wins. Invalid cases run alone."""
    from suspension.sweep import batches

    def sizes(n, *args):
        tasks = [(f"id{k}", k, {}, "baseline", "g") for k in range(n)] + [("bad", n, {}, "baseline", "")]
        out = batches(tasks, *args)
        assert out[-1] == [tasks[-1]] and sorted(t[0] for b in out for t in b) == sorted(t[0] for t in tasks)
        return [len(b) for b in out[:-1]]

    assert sizes(256, None, 2, 1) == [86, 86, 84]
    assert sizes(256, None, 4, 1) == [52, 52, 52, 52, 48]
    assert sizes(95, None, 2, 1) == [48, 47]  # three fleets would hold 31 or 32 cars
    assert sizes(27, None, 2, 1) == [14, 13]  # the paper grid: one fleet per thread, as on Dask
    assert sizes(256, None, 2) == [128, 128]
    assert sizes(2000, None, 2, 1) == [256] * 7 + [208]
    assert sizes(20, 7, 2, 1) == [7, 7, 6]


def test_a_sweep_counts_its_runs_as_its_fleets_go():
    """Each fleet yields the fraction of its run done after each chunk (a simulated second), so a
    local sweep's progress moves as its fleets step, and ends at the number of runs."""
    from suspension.sim import fleet_chunks
    from suspension.sweep import Progress, _case_inputs

    cfg, variant = _case_inputs("iso8608_c_72kmh", ["duration_s=3.0"], "baseline")
    chunks = fleet_chunks([cfg, cfg], [variant, variant])
    fractions = []
    while True:
        try:
            fractions.append(next(chunks))
        except StopIteration as done:
            assert len(done.value) == 2
            break
    assert fractions == [1 / 3, 2 / 3, 1.0]

    class Bar:
        n = 0.0

        def update(self, runs):
            self.n += runs

    progress = Progress(Bar(), [3, 5])
    progress.chunk(0, 0.5)
    progress.chunk(1, 0.2)
    assert progress.bar.n == 1.5 + 1.0
    progress.chunk(0, 1.0)
    progress.done(0)
    progress.done(1)
    assert progress.bar.n == 8.0 and progress.counted == [3.0, 5.0]


def _ctrl_c_default() -> None:
    """In the child: Ctrl-C as at a terminal (a background job inherits SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupted_sweep_keeps_rows_and_resumes(tmp_path):
    sweep = _sweep_file(tmp_path, "  eha.peak_torque_nm: {linspace: [8, 20, 8]}\n", duration=20.0)
    out = tmp_path / "r.parquet"
    parts = out.with_name(out.name + ".parts")
    proc = subprocess.Popen([sys.executable, "-m", "suspension", "sweep", str(sweep), "--workers", "1", "--batch-size",
                             "1", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, preexec_fn=_ctrl_c_default)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not parts.is_dir() or len(list(parts.glob("*.json"))) < 2):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C of the driver
    proc.wait(timeout=60)
    finished = len(list(parts.glob("*.json")))
    assert 2 <= finished < 8, finished
    assert len(read_table(out)) >= 1  # rows are in the Parquet file before the end
    log = []
    rows = run_sweep(sweep, out, workers=1, progress=False, log=log.append)
    assert f"{finished} on disk, {8 - finished} to run" in log[0] or f"{8 - finished} to run" in log[0]
    fresh = run_sweep(sweep, tmp_path / "fresh.parquet", workers=2, progress=False, log=lambda *_: None)
    assert _strip(rows) == _strip(fresh)
    assert _strip(read_table(out)) == _strip(read_table(tmp_path / "fresh.parquet"))


def test_ctrl_c_stops_a_local_fleet_within_a_chunk(tmp_path):
    """A local fleet advances a simulated second at a time (``interleave``), so Ctrl-C stops it
    between two chunks: eight cars × one hour would step for about a minute, and the command ends
    within seconds with exit 130 and no row."""
    sweep = _sweep_file(tmp_path, "  eha.peak_torque_nm: {linspace: [8, 20, 8]}\n", duration=3600.0)
    out = tmp_path / "r.parquet"
    proc = subprocess.Popen([sys.executable, "-u", "-m", "suspension", "sweep", str(sweep), "--workers", "1",
                             "--batch-size", "8", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, preexec_fn=_ctrl_c_default, text=True)
    assert "8 to run" in proc.stdout.readline()  # the fleet is handed out just after this line
    time.sleep(3.0)  # its set-up (milliseconds) and first chunks
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    proc.wait(timeout=120)
    assert proc.returncode == 130 and time.monotonic() - t0 < 20.0
    assert "Traceback" not in proc.stderr.read()
    assert not list(out.with_name(out.name + ".parts").glob("*.json"))


def test_rows_of_other_code_are_never_resumed_nor_mixed(tmp_path, monkeypatch):
    """A row's identity names the code that computes it (``provenance.source_fingerprint``: the
    package's sources and MJCF, and MuJoCo's version), not only the package version, which no
    change of the physics bumps. So a sweep resumed after the code changed (a ``git pull``, the
    road's fade-in of 2026-12-14) refuses its folder instead of keeping the old rows beside new
    ones; and a Dask worker that runs other code (another install, another MuJoCo) than the caller
    stops the sweep, keeping no row."""
    import suspension.sweep as sweep_module
    from suspension.provenance import source_fingerprint, versions

    assert source_fingerprint() == versions()["source"] and len(source_fingerprint()) == 16
    sweep, out = _sweep_file(tmp_path, "  eha.inertia_scale: [1.0, 0.46]\n", duration=0.05), tmp_path / "r.parquet"
    quiet = dict(workers=1, progress=False, log=lambda *_: None)
    first = run_sweep(sweep, out, **quiet)
    assert len(first) == 2 and run_sweep(sweep, out, **quiet) == first  # the same code: resumed, nothing run
    monkeypatch.setattr(sweep_module, "code_identity", lambda: "source 0, mujoco 0")  # as after an edit
    with pytest.raises(SweepError, match="belong to another sweep .*--fresh"):
        run_sweep(sweep, out, **quiet)
    assert {r["case_id"] for r in run_sweep(sweep, out, fresh=True, **quiet)}.isdisjoint(r["case_id"] for r in first)
    monkeypatch.undo()

    import mujoco

    from dask.distributed import LocalCluster

    def elsewhere(base, cases):  # a worker with another MuJoCo
        return f"source {source_fingerprint()}, mujoco 3.0.0", sweep_module.run_batch(base, cases)
    monkeypatch.setattr(sweep_module, "_run_batch_signed", elsewhere)
    other = tmp_path / "other.parquet"
    # A worker in this process, so that it runs the patched task.
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with pytest.raises(SweepError, match=rf"a worker runs other code than this process \(source \w{{16}}, "
                                             rf"mujoco 3\.0\.0; here source \w{{16}}, "
                                             rf"mujoco {re.escape(mujoco.__version__)}\)"):
            run_sweep(sweep, other, dask_address=cluster.scheduler_address, progress=False, log=lambda *_: None)
    assert not list(sweep_module.parts_dir(other).glob("*.json"))


def test_failing_case_is_recorded_and_others_finish(tmp_path):
    # Each value is valid on its own (every axis value is checked when the sweep loads), but a tyre
    # of 1e8 N/m is too stiff for the explicit tyre at a 1 ms step: that case is an error row.
    sweep = _sweep_file(tmp_path, "  vehicle.tyre_stiffness_n_per_m: [1.0e6, 1.0e8]\n  physics_dt_s: [2.0e-4, 1.0e-3]\n")
    rows = run_sweep(sweep, tmp_path / "f.parquet", workers=1, progress=False, log=lambda *_: None)
    status = [r["status"] for r in rows]
    assert status == ["ok", "ok", "ok", "error"]
    assert "vehicle.tyre_stiffness_n_per_m = 1e+08" in rows[3]["error"]
    assert main(["sweep", str(sweep), "--workers", "1", "--out", str(tmp_path / "f.parquet")]) == 1


def test_design_finds_the_threshold_of_a_fine_scan():
    scenario, sets = "iso8608_c_72kmh", ["duration_s=1.5"]
    scan = {t: run_case(scenario, sets + [f"eha.peak_torque_nm={t}"], "baseline")["body_accel_rms"]
            for t in range(6, 27, 2)}
    values = list(scan.values())
    target = 0.5 * (max(values) + min(values))
    meets = [t for t, v in scan.items() if v <= target]
    first = min(meets)
    assert all(t in meets for t in scan if t >= first), "the metric must fall monotonically with torque here"
    out = design(scenario, f"body_accel_rms={target}", "eha.peak_torque_nm=6:26", variant="baseline", sets=sets,
                 tol=0.25, log=lambda *_: None)
    # the threshold t* lies in (first - 2, first]; bisection ends within its tolerance above it
    assert out["feasible"] and out["monotone"] and first - 2 < out["threshold"] <= first + 0.25
    assert len(out["runs"]) <= 2 + 7  # the two ends and log2(20 / 0.25) bisections
    # Met at the low end because the metric moves with the axis, or because it does not: said apart.
    loose = design(scenario, f"body_accel_rms={max(values) * 2}", "eha.peak_torque_nm=6:26", variant="baseline",
                   sets=sets, log=lambda *_: None)
    assert loose["threshold"] == 6 and loose["metric_moves"] and "same at both ends" not in loose["message"]
    flat = design(scenario, f"body_accel_rms={max(values) * 2}", "bus.battery_efficiency=0.5:1", variant="baseline",
                  sets=sets, log=lambda *_: None)
    assert flat["runs"][0]["body_accel_rms"] == flat["runs"][1]["body_accel_rms"] and not flat["metric_moves"]
    assert flat["message"].endswith("(body_accel_rms is the same at both ends: it does not depend on "
                                    "bus.battery_efficiency here)")


def _design_on(monkeypatch, law, vary, target="body_accel_rms=1.0"):
    """``design`` on a made-up metric law(x) of the axis in place of the runs (the bisection's logic)."""
    import suspension.sweep as sweep_module

    def run_case(scenario, sets, variant):
        return {"status": "ok", "body_accel_rms": law(float(sets[-1].split("=")[1]))}
    monkeypatch.setattr(sweep_module, "run_case", run_case)
    return design("iso8608_c_72kmh", target, vary, variant="baseline", sets=["duration_s=0.5"], tol=0.01,
                  log=lambda *_: None)


def test_design_refuses_an_axis_given_the_wrong_way_round(monkeypatch):
    """A metric that rises from LOW to HIGH and misses at HIGH used to be reported as "even HIGH
    misses" (exit 1), though LOW meets the target: the axis was given the wrong way round."""
    with pytest.raises(SweepError, match=r"body_accel_rms does not fall from 10 \(0\.5\) to 20 \(1\.5\); .* "
                                         r"give eha\.peak_torque_nm=20:10 if less is better"):
        _design_on(monkeypatch, lambda x: 0.1 * x - 0.5, "eha.peak_torque_nm=10:20")
    # Given HIGH:LOW, the same law is bisected to its crossing at 15, the largest value meeting it.
    out = _design_on(monkeypatch, lambda x: 0.1 * x - 0.5, "eha.peak_torque_nm=20:10")
    assert out["feasible"] and out["monotone"] and abs(out["threshold"] - 15) <= 0.01
    assert out["message"].startswith("largest eha.peak_torque_nm meeting body_accel_rms <= 1: ")
    # Falling but missing at HIGH: infeasible, as before (exit 1 on the command line).
    out = _design_on(monkeypatch, lambda x: 3 - 0.1 * x, "eha.peak_torque_nm=10:15")
    assert not out["feasible"] and len(out["runs"]) == 2 and out["message"] == "even eha.peak_torque_nm=15 gives 1.5 > 1"


def test_design_says_when_the_runs_that_missed_show_the_metric_is_not_monotone(monkeypatch):
    """A law with a dip below the target near LOW, hidden from the bisection: the crossing it finds
    (near 17.5) is not the smallest value meeting the target (10.5 is), and the runs show it."""
    def dip(x):
        return 0.5 if 10.25 < x < 10.75 else (1.2 + 0.05 * (x - 10) if x < 15 else 1.45 - 0.2 * (x - 15))
    out = _design_on(monkeypatch, dip, "eha.peak_torque_nm=10:20")
    assert out["feasible"] and not out["monotone"] and 17 < out["threshold"] < 18
    assert "but body_accel_rms rises from eha.peak_torque_nm=10 to 15: it is not monotone there" in out["message"]
    # A law that falls all the way is monotone, and its crossing is the smallest.
    out = _design_on(monkeypatch, lambda x: 3 - 0.1 * x, "eha.peak_torque_nm=10:30")
    assert out["monotone"] and abs(out["threshold"] - 20) <= 0.01
    assert out["message"].startswith("smallest eha.peak_torque_nm meeting") and "monotone" not in out["message"]


def test_report_marginals_pareto_and_plots(tmp_path):
    """Report on a synthetic table: grid axes by value, a sampled axis in 8 bins, the Pareto front."""
    import numpy as np

    from suspension.sweep import axis_groups, pareto_front, report, write_table

    rng = np.random.default_rng(0)
    rows = []
    for k in range(120):
        inertia, torque, speed = [1.0, 0.7, 0.46][k % 3], [10.0, 20.0][k % 2], float(rng.uniform(30, 100))
        comfort = 0.5 * inertia - 0.01 * torque + 0.001 * speed
        rows.append({"case_id": f"c{k}", "case_index": k, "variant": "baseline", "eha.inertia_scale": inertia,
                     "eha.peak_torque_nm": torque, "road.speed_kmh": speed, "status": "ok", "error": "",
                     "body_accel_wk_rms": comfort, "energy_electrical_j": 1e4 * torque / inertia})
    out = tmp_path / "r.parquet"
    write_table(out, rows)
    by_inertia = dict(axis_groups(rows, "eha.inertia_scale", "body_accel_wk_rms"))
    assert list(by_inertia) == ["0.46", "0.7", "1"]
    assert np.mean(by_inertia["1"]) == pytest.approx(np.mean([r["body_accel_wk_rms"] for r in rows
                                                               if r["eha.inertia_scale"] == 1.0]))
    speed_bins = axis_groups(rows, "road.speed_kmh", "body_accel_wk_rms")
    assert len(speed_bins) == 8 and sum(len(v) for _, v in speed_bins) == 120
    front = pareto_front(rows, "body_accel_wk_rms", "energy_electrical_j")
    for r in rows:  # nothing on the front is dominated
        for f in front:
            assert not (r["body_accel_wk_rms"] < f["body_accel_wk_rms"]
                        and r["energy_electrical_j"] < f["energy_electrical_j"])
    text = report(out, plot_dir=tmp_path / "plots")
    assert "marginal effect of road.speed_kmh" in text and "Pareto front" in text
    assert {p.name for p in (tmp_path / "plots").iterdir()} == {
        "heatmap.png", "pareto.png", "marginal_eha_inertia_scale.png", "marginal_eha_peak_torque_nm.png",
        "marginal_road_speed_kmh.png"}


def test_the_pareto_front_leaves_out_the_ideal_actuator_which_has_no_electrical_model(tmp_path):
    from suspension.sweep import report, write_table

    rows = [{"case_id": f"{v}{k}", "case_index": k, "variant": v, "road.seed": k, "status": "ok", "error": "",
             "body_accel_wk_rms": comfort + 0.01 * k, "energy_electrical_j": energy}
            for k in range(2) for v, comfort, energy in (("passive", 1.2, 0.0), ("ideal", 0.9, 0.0),
                                                          ("improved", 1.0, 5e4))]
    write_table(tmp_path / "r.parquet", rows)
    text = report(tmp_path / "r.parquet")
    front = text.split("Pareto front")[1].splitlines()
    assert front[0] == (" over the designs, body_accel_wk_rms vs energy_electrical_j, each the mean over the 2 roads it "
                        "met (road.seed) (2 points; the 2 ideal rows left out: no electrical model):")
    # 1.005 at 50 kJ, 1.205 at 0 kJ: each the mean over its two roads
    assert [line.split()[:4] for line in front[1:3]] == [["1.005", "50.0", "kJ", "improved"],
                                                          ["1.205", "0.0", "kJ", "passive"]]


def test_the_pareto_front_compares_designs_on_the_same_roads(tmp_path):
    """Design A is better than B on each road, but B on the gentle road beats A on the rough one: a
    front of rows put B there. The front is over designs, each the mean over the roads it met; where
    the designs met different roads (a random sample), it is of rows, and says they differ."""
    from suspension.sweep import report, write_table

    rows = [{"case_id": f"{d}{seed}", "case_index": k, "variant": "improved", "eha.inertia_scale": inertia,
             "road.seed": seed, "status": "ok", "error": "", "body_accel_wk_rms": comfort + (0.5 if seed == 1 else 0.0),
             "energy_electrical_j": 1e4}
            for k, (d, inertia, comfort, seed) in enumerate(
                (d, inertia, comfort, seed) for d, inertia, comfort in (("a", 0.5, 1.0), ("b", 1.0, 1.1))
                for seed in (1, 2))]
    write_table(tmp_path / "r.parquet", rows)
    front = report(tmp_path / "r.parquet").split("Pareto front")[1].splitlines()
    assert front[0].startswith(" over the designs,") and "(1 points" in front[0]
    assert front[1].split() == ["1.25", "10.0", "kJ", "improved", "eha.inertia_scale=0.5"]
    # Each design on its own road: the rows' front, with the warning.
    write_table(tmp_path / "s.parquet", [r for r in rows if (r["case_id"] in ("a1", "b2"))])
    front = report(tmp_path / "s.parquet").split("Pareto front")[1].splitlines()
    assert "the rows differ in road.seed as well as in design, so a point may owe its place to an easier road" in front[0]
    assert front[1].split()[:4] == ["1.1", "10.0", "kJ", "improved"]


def test_shipped_sweeps_and_bases_by_stem_and_fixed_overrides_from_the_command_line(tmp_path, capsys):
    p = tmp_path / "stem.yaml"
    p.write_text("base: iso8608_c_72kmh\nvariants: [passive]\naxes: {road.seed: [1, 2]}\n")
    spec, base = load_sweep(p, ["duration_s=0.2"])
    assert base.name == "iso8608_c_72kmh.yaml" and spec.set == {"duration_s": 0.2}
    out = tmp_path / "g.parquet"
    assert main(["sweep", "paper_grid_class_c", "--set", "duration_s=0.2", "--set", "road.class=B", "--workers", "1",
                 "--out", str(out)]) == 0
    rows = read_table(out)
    assert len(rows) == 27 and all(r["status"] == "ok" for r in rows)
    assert main(["sweep", "report", str(out), "--metric", "body_acel"]) == 2
    err = capsys.readouterr().err
    assert "allowed:" in err and "body_accel_wk_rms" in err


def test_list_names_every_shipped_scenario_and_sweep(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("iso8608_c_72kmh", "half_car_speed_bump_20kmh", "paper_grid_class_c", "cluster_lhs_500"):
        assert f"  {name} " in out
    assert "The default scenario" in out


def test_a_full_car_sweep_gives_each_row_its_case_run_alone(tmp_path):
    """Full cars batched into fleets (bars and track modes as axes): each row equals its case alone."""
    sweep = tmp_path / "full.yaml"
    sweep.write_text(f"base: {ROADS / 'full_car_pothole_left_40kmh.yaml'}\nvariants: [improved]\n"
                     "set: {duration_s: 1.0, 'road.events.0.x_m': 8}\naxes:\n"
                     "  vehicle.front_anti_roll_n_m_per_rad: [0, 1.0e+5]\n  road.left_right: [coherent, independent]\n")
    rows = _strip(run_sweep(sweep, tmp_path / "f.parquet", workers=2, batch_size=None, progress=False,
                            log=lambda *_: None))
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    assert len({r["roll_angle_rms"] for r in rows}) == 4  # every axis moves the roll
    spec, base = load_sweep(sweep)
    for row in rows:
        case = {k: row[k] for k in ("vehicle.front_anti_roll_n_m_per_rad", "road.left_right")}
        alone = run_case(str(base), [f"{k}={v}" for k, v in {**spec.set, **case}.items()], row["variant"])
        for key, value in alone.items():
            if isinstance(value, float) and key != "wall_s":
                assert row[key] == value, key


def test_a_preloaded_dask_worker_is_warm_before_its_first_task(tmp_path):
    """``--preload suspension.worker``: the worker has loaded the compiled step as it starts, and a
    sweep on it gives the rows of local threads."""
    from dask.distributed import Client, LocalCluster

    def loaded() -> list[str]:
        from suspension import engine

        code = engine.compiled()  # the process's one (cached): what the preload linked, if it ran
        if hasattr(code, "linked"):  # machine code: the run_fleet specializations linked
            return [str(types) for name, types in code.linked() if name == "run_fleet"]
        return [str(s) for s in code.run_fleet.signatures]  # numba's JIT alone (SUSPENSION_MACHINE_CODE=0)

    sweep = _sweep_file(tmp_path, AXES)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                      preload=["suspension.worker"]) as cluster, Client(cluster.scheduler_address) as client:
        client.wait_for_workers(1)
        assert all(signatures for signatures in client.run(loaded).values())  # before any task
        remote = run_sweep(sweep, tmp_path / "b.parquet", dask_address=cluster.scheduler_address, progress=False,
                           log=lambda *_: None)
    local = run_sweep(sweep, tmp_path / "a.parquet", workers=1, progress=False, log=lambda *_: None)
    assert _strip(local) == _strip(remote)


# The fields a variant does not read (``scenario.run_inputs``), each changed at once: its metrics
# must not move by a bit. And one field it does read must move them, or the check proves nothing.
UNREAD = {
    "passive": ["controller.sky_damping_n_s_per_m=5000", "controller_hz=500", "eha.inertia_scale=0.5",
                "derating=false", "bus.source_resistance_ohm=0.5", "seat.x_m=0.2"],
    "ideal": ["eha.inertia_scale=0.5", "eha.peak_torque_nm=12", "derating=false", "bus.source_resistance_ohm=0.5",
              "bus.regen=resistor", "seat.x_m=0.2"],
    "baseline": ["seat.x_m=0.2", "seat.y_m=-0.3", "description=other", "expect=[]"],
}
READ = {"passive": "vehicle.sprung_mass_kg=1900", "ideal": "controller.sky_damping_n_s_per_m=5000",
        "baseline": "eha.inertia_scale=0.5"}


@pytest.mark.parametrize("variant", list(UNREAD))
def test_what_a_variant_is_said_not_to_read_does_not_move_its_run(variant):
    from suspension import scenario as sc

    base = ["duration_s=0.4"]
    plain = run_case("iso8608_c_72kmh", base, variant)
    spec, _ = sc.load("iso8608_c_72kmh", base)
    changed_spec, _ = sc.load("iso8608_c_72kmh", base + UNREAD[variant])
    assert sc.run_inputs(changed_spec, variant) == sc.run_inputs(spec, variant)
    changed = run_case("iso8608_c_72kmh", base + UNREAD[variant], variant)
    numbers = [k for k, v in plain.items() if isinstance(v, float) and k != "wall_s"]
    assert len(numbers) > 10 and all(changed[k] == plain[k] for k in numbers)
    read = run_case("iso8608_c_72kmh", base + [READ[variant]], variant)
    assert read["body_accel_rms"] != plain["body_accel_rms"]
    assert variant in sc.variants_reading(spec, sc.load("iso8608_c_72kmh", base + [READ[variant]])[0])


# What each one-track car is said not to read (``scenario._NOT_READ_BY_MODEL``), all changed at once.
ONE_TRACK = ["vehicle.track_width_m=1.5", "vehicle.roll_inertia_kg_m2=900", "vehicle.cg_lateral_m=0.2",
             "vehicle.front_anti_roll_n_m_per_rad=1e5", "vehicle.rear_anti_roll_n_m_per_rad=2e5",
             "road.left_right=independent", "road.coherence_length_m=3", "seat.x_m=0.3"]
UNREAD_BY_MODEL = {
    "iso8608_c_72kmh": ONE_TRACK + ["vehicle.wheelbase_m=2.9", "vehicle.cg_to_front_m=1.2",
                                    "vehicle.pitch_inertia_kg_m2=3000", "vehicle.front_spring_stiffness_n_per_m=2e5",
                                    "vehicle.rear_damping_n_s_per_m=5000", "vehicle.front_tyre_stiffness_n_per_m=9e5"],
    "half_car_iso8608_c_72kmh": ONE_TRACK,
}
# And a road that is not random reads none of the random road's fields, nor a profile path.
UNREAD_BY_MODEL["speed_bump_20kmh"] = ["road.seed=7", "road.class=E", "road.waviness=3", "road.amplitudes=rayleigh",
                                       "road.n_min_cycles_per_m=0.05", "road.n_max_cycles_per_m=2",
                                       "road.fade_in_m=0", "road.csv=nowhere.csv", "seat.x_m=0.3"]
# The road's own event fields on a random road, and the fields a pothole event does not read.
UNREAD_BY_MODEL["iso8608_c_72kmh"] += ["road.x_m=3", "road.height_mm=10", "road.depth_mm=20", "road.f_start_hz=2",
                                       "road.side=left"]
UNREAD_BY_MODEL["pothole_40kmh"] = ["road.events.0.height_mm=10", "road.events.0.f_end_hz=5", "road.events.0.rise_m=1",
                                    "road.events.0.shape=trapezoid", "road.height_mm=5"]
READ_BY_MODEL = {"iso8608_c_72kmh": "vehicle.sprung_mass_kg=1900", "half_car_iso8608_c_72kmh": "vehicle.wheelbase_m=2.9",
                 "speed_bump_20kmh": "road.height_mm=60", "pothole_40kmh": "road.events.0.depth_mm=20"}


@pytest.mark.parametrize("scenario", list(UNREAD_BY_MODEL))
def test_what_a_car_is_said_not_to_read_does_not_move_its_run(scenario):
    """The quarter car has no axles, wheelbase or pitch, neither one-track car a second track, roll,
    bars or seat, and a bump no random road (a seed study over a bump gave rows that differed only
    in their labels): changing all of those at once leaves every metric of an EHA car to the bit (so
    a --set of one gets its note, and a sweep of one is refused). One field it does read moves them."""
    from suspension import scenario as sc

    near = {"speed_bump_20kmh": ["road.x_m=1"], "pothole_40kmh": ["road.events.0.x_m=1"]}  # met within the 0.4 s
    base = ["duration_s=0.4", "variants=[baseline]", "expect=[]"] + near.get(scenario, [])
    plain = run_case(scenario, base, "baseline")
    spec, _ = sc.load(scenario, base)
    changed_spec, _ = sc.load(scenario, base + UNREAD_BY_MODEL[scenario])
    assert sc.run_inputs(changed_spec, "baseline") == sc.run_inputs(spec, "baseline")
    changed = run_case(scenario, base + UNREAD_BY_MODEL[scenario], "baseline")
    numbers = [k for k, v in plain.items() if isinstance(v, float) and k != "wall_s"]
    assert len(numbers) > 10 and all(changed[k] == plain[k] for k in numbers)
    read = run_case(scenario, base + [READ_BY_MODEL[scenario]], "baseline")
    assert read["body_accel_rms"] != plain["body_accel_rms"]
    assert "baseline" in sc.variants_reading(spec, sc.load(scenario, base + [READ_BY_MODEL[scenario]])[0])


def test_design_and_sweeps_refuse_an_axis_their_variants_do_not_read(tmp_path, capsys):
    """Bisecting the passive car's rotor inertia would "meet" a target at the low end whatever the
    design, and such a sweep would give rows that differ only in their labels."""
    design_argv = ["design", "iso8608_c_72kmh", "--target", "body_accel_rms=2", "--set", "duration_s=0.3"]
    for vary, variant, needle in [
            ("eha.inertia_scale=0.3:1", "passive", "the passive variant does not read it (its run is the same at 0.3 "
                                                   "and 1); it is read by baseline, improved"),
            ("controller.sky_damping_n_s_per_m=0:40000", "passive", "it is read by ideal, baseline"),
            ("bus.source_resistance_ohm=0:1", "ideal", "the ideal variant does not read it"),
            ("seat.x_m=0:1", "baseline", "no variant reads it on this car and road")]:
        assert main(design_argv + ["--vary", vary, "--variant", variant]) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and "\n" not in err, err
    assert main(design_argv + ["--vary", "eha.inertia_scale=0.3:1", "--variant", "nosuch"]) == 2
    assert "--variant: unknown variant 'nosuch'; allowed: passive" in capsys.readouterr().err
    sweep = tmp_path / "s.yaml"
    sweep.write_text("base: iso8608_c_72kmh\nvariants: [passive, ideal]\nset: {duration_s: 0.3}\n"
                     "axes:\n  road.seed: [1, 2]\n  eha.peak_torque_nm: [10, 20]\n")
    out = tmp_path / "r.parquet"
    assert main(["sweep", str(sweep), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert ("axes.eha.peak_torque_nm: not read by the sweep's variants (passive, ideal), so its rows would differ "
            "only in their labels; it is read by baseline, improved") in err, err
    assert not out.exists() and not (tmp_path / "r.parquet.parts").exists()
    sweep.write_text(sweep.read_text().replace("[passive, ideal]", "[passive, baseline]"))
    assert load_sweep(sweep)[0].variants == ["passive", "baseline"]  # one reader is enough
    sweep.write_text("base: iso8608_c_72kmh\nvariants: [baseline]\naxes:\n  eha.peak_torque_nm: {linspace: [12, 12, 3]}\n")
    with pytest.raises(SweepError, match=r"axes.eha.peak_torque_nm: its values give one and the same scenario \(12.0, "
                                         r"12.0\); give values that differ"):
        load_sweep(sweep)
