"""Hostile input, bad output paths and broken result folders: exit 2 with one line naming the
field, before any simulation runs, with no traceback and no output file."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from suspension.cli import main
from suspension.sweep import read_table

ROADS = Path(__file__).resolve().parent.parent / "roads"
SHORT = "name: short\nduration_s: 1\nvariants: [passive]\n"


def _write(tmp_path, text, name="short.yaml"):
    p = tmp_path / name
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return str(p)


def _refused(capsys, argv, needle, tmp_path=None):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert needle in err, err
    assert "\n" not in err and "Traceback" not in err
    if tmp_path is not None:  # nothing but the inputs the test wrote
        assert not [p for p in tmp_path.rglob("*") if p.name.startswith(".") or p.suffix in (".json", ".rrd")]


@pytest.mark.parametrize("sets, needle", [
    (["duration_s=.nan"], "duration_s"),
    (["duration_s=true"], "a number is needed, got the boolean True"),
    (["road.height_mm=1e300", "road.type=bump"], "road.height_mm"),
    (["road.x_m=.nan", "road.type=bump"], "road.x_m"),
    (["road.events=[{type: pothole, x_m: .nan}]"], "road.events.0.x_m"),
    (["eha.inertia_scale=1e-300", "variants=[baseline]"], "inertia_scale = 1e-300 is outside its physical range"),
    (["eha.peak_torque_nm=.inf", "variants=[baseline]"], "eha.peak_torque_nm"),
    # A nested name is an unknown name (it used to read "field 'eha.motor': Input should be a valid number").
    (["eha.motor.peak_torque_nm=12"], "field 'eha': unknown EHA parameter 'motor'; allowed: ambient_c,"),
    (["vehicle.sprung_mass_kg=1e-30"], "vehicle.sprung_mass_kg"),
    (["physics_dt_s=1e-9"], "physics_dt_s"),
    (["road.seed=-1"], "road.seed"),
    # Shorter than one log sample (it crashed in the metrics), or between two (it was cut short unsaid).
    (["duration_s=0.0005"], "duration_s = 0.0005 s is not a whole number of log intervals (1/log_hz = 0.001 s)"),
    (["duration_s=0.00155"], "duration_s = 0.00155 s is not a whole number of log intervals (1/log_hz = 0.001 s); "
                             "e.g. 0.002 s"),
    (["duration_s=1.0001", "log_hz=2500"], "(1/log_hz = 0.0004 s); e.g. 1 s"),
])
def test_non_finite_and_out_of_range_values_are_refused(tmp_path, capsys, sets, needle):
    out = tmp_path / "o.json"
    argv = ["run", _write(tmp_path, SHORT), "--json", str(out)]
    for item in sets:
        argv += ["--set", item]
    _refused(capsys, argv, needle)
    assert not out.exists()


@pytest.mark.parametrize("text, needle", [
    (SHORT + "duration_s: 2\n", "duplicate key 'duration_s'"),
    ("name: short\nvehicle: &v {sprung_mass_kg: 900}\nroad: {type: flat}\nx: *v\n", "aliases"),
    (b"name: short\nduration_s: 1\n\xff\xfe\n", "not UTF-8"),
    (SHORT + "expect: [{variant: passive, metric: comfort_label, max: 1}]\n", "'comfort_label' is text"),
    (SHORT + "expect: [{variant: passive, metric: body_acel_rms, max: 1}]\n", "did you mean 'body_accel_rms'"),
    (SHORT + "expect: [{variant: passive, metric: motor_torque_rms_nm, max: 1}]\n", "is not reported for passive"),
    (SHORT.replace("[passive]", "[passive, ideal]") + "expect: [{variant: ideal, metric: power_mean_w, max: 1}]\n",
     "expect: metric 'power_mean_w' means nothing for ideal (no electrical model)"),
    (SHORT + "model: full_car\nseat: {x_m: 12}\n", "seat (12, 0.5) m is off the body; allowed: |x_m| <= wheelbase_m"),
    (SHORT + "expect: [{variant: passive, metric: body_accel_rms, min: 2, max: 1}]\n",
     "field 'expect.0': min 2 > max 1: no value can pass"),
    (SHORT + "expect: [{variant: passive, metric: body_accel_rms, below_variant: passive, by_pct: 5}]\n",
     "field 'expect.0': below_variant 'passive' is the variant itself"),
])
def test_malformed_scenarios_are_refused_at_load(tmp_path, capsys, text, needle):
    _refused(capsys, ["run", _write(tmp_path, text)], needle)


def test_unreadable_scenarios_and_roads(tmp_path, capsys):
    _refused(capsys, ["run", "/dev/urandom"], "/dev/urandom")
    csv = tmp_path / "r.csv"
    for body, needle in (("x_m,z_m\n0,0\n1,nan\n2,0\n", "row 3 is not finite"),
                         (b"x_m,z_m\n0,0\n\xff,1\n", "not UTF-8"),
                         ("x_m,z_m\n0,0\n1,5\n", "beyond ±1 m")):
        csv.write_text(body) if isinstance(body, str) else csv.write_bytes(body)
        _refused(capsys, ["run", _write(tmp_path, SHORT + f"road: {{type: csv, csv: {csv}}}\n")], needle)
    _refused(capsys, ["run", _write(tmp_path, SHORT + "road: {type: csv, csv: /dev/zero}\n")], "larger than")


def test_a_measured_road_must_cover_the_run(tmp_path, capsys):
    """Past its ends a profile holds its end heights: 1 s at 36 km/h needs 0..10 m of it."""
    csv = tmp_path / "r.csv"
    scenario = _write(tmp_path, SHORT + f"road: {{type: csv, csv: {csv}, speed_kmh: 36}}\n")
    for rows, needle in (("0,0\n5,0.01\n9.9,0\n", "covers x_m = 0..9.9 m; the run needs 0..10 m"),
                         ("0.5,0\n5,0.01\n12,0\n", "covers x_m = 0.5..12 m")):
        csv.write_text("x_m,z_m\n" + rows)
        _refused(capsys, ["run", scenario], needle)
    csv.write_text("x_m,z_m\n0,0\n5,0.01\n10,0\n")
    assert main(["run", scenario, "--json", str(tmp_path / "o.json")]) == 0
    assert json.loads((tmp_path / "o.json").read_text())["variants"]["passive"]["metrics"]["body_accel_rms"] > 0


def test_output_paths_are_checked_before_the_run(tmp_path, capsys):
    scenario = _write(tmp_path, SHORT)
    (tmp_path / "somedir").mkdir()
    (tmp_path / "file").write_text("")
    for argv, needle in (
            (["--json", str(tmp_path / "somedir")], "is a folder"),
            (["--json", "/proc/o.json"], "cannot write in /proc"),
            (["--json", str(tmp_path / "file" / "o.json")], "is not a folder"),
            (["--rrd", str(tmp_path / "somedir"), "--force"], "is a folder"),
            (["--json", str(tmp_path / "x.out"), "--rrd", str(tmp_path / "x.out")], "name the same file"),
            (["--json", scenario], "is the input file")):
        started = time.perf_counter()
        _refused(capsys, ["run", scenario, *argv], needle)
        assert time.perf_counter() - started < 5  # refused before the run, not after it
    _refused(capsys, ["road", "iso8608_c_72kmh", "--out", str(tmp_path / "somedir")], "is a folder")
    _refused(capsys, ["road", "iso8608_c_72kmh", "--length-m", "1e9", "--out", str(tmp_path / "r.csv")],
             "over the 4 GiB budget")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "short.yaml", "somedir"]


def test_variants_given_on_the_command_line_have_their_rates_checked_first(tmp_path, capsys):
    scenario = _write(tmp_path, SHORT.replace("[passive]", "[passive, ideal]"))
    started = time.perf_counter()
    _refused(capsys, ["run", scenario, "--variant", "improved", "--set", "physics_dt_s=5.0e-4"], "current-loop period")
    assert time.perf_counter() - started < 5


def test_runs_beyond_the_memory_budget_are_refused_before_they_start(tmp_path, capsys):
    from suspension import scenario as sc
    from suspension.limits import MemoryBudgetError
    from suspension.sim import simulate

    started = time.perf_counter()
    _refused(capsys, ["run", _write(tmp_path, SHORT), "--set", "physics_dt_s=1e-6", "--set", "log_hz=1000000",
                      "--set", "model=half_car", "--set", "variants=[improved]"], "physics_dt_s = 1e-06 s with log_hz = 1e+06")
    assert time.perf_counter() - started < 5
    # Traces kept in memory (the Python API's keep_traces; a recording streams instead) are budgeted too.
    spec, _ = sc.load(_write(tmp_path, SHORT), ["duration_s=7200", "log_hz=50000", "physics_dt_s=2e-5"])
    with pytest.raises(MemoryBudgetError, match="the traces of duration_s = 7200 s at log_hz = 50000"):
        simulate(sc.build_config(spec), sc.build_variant(spec, "passive"), keep_traces=True)


@pytest.mark.parametrize("argv, needle", [
    (["--tol", "0"], "--tol must be a finite number > 0"),
    (["--tol", "-1"], "--tol must be a finite number > 0"),
    (["--target", "body_accel_wk_rms=nan"], "--target must be a finite number"),
    (["--target", "body_acel=1"], "unknown metric 'body_acel'"),
    (["--target", "power_mean_w=10", "--variant", "ideal", "--vary", "controller.sky_damping_n_s_per_m=0:1e4"],
     "--target: 'power_mean_w' means nothing for ideal (no electrical model)"),
    (["--set", "eha.peak_torque_nm=12"], "--set eha.peak_torque_nm=12: eha.peak_torque_nm is the --vary axis"),
    (["--set", "eha={peak_torque_nm: 12}"], "eha.peak_torque_nm is the --vary axis"),
])
def test_design_refuses_what_cannot_end_or_mean_anything(capsys, argv, needle):
    base = ["design", "iso8608_c_72kmh", "--target", "body_accel_wk_rms=1.0", "--vary", "eha.peak_torque_nm=10:20",
            "--set", "duration_s=0.5"]
    for i in range(0, len(argv), 2):  # the later flag wins
        base += argv[i:i + 2]
    _refused(capsys, base, needle)


def test_an_empty_list_of_variants_is_refused_not_read_as_every_variant(capsys):
    _refused(capsys, ["compare", "iso8608_c_72kmh", "--variants", ""], "--variants: give a comma-separated list")
    _refused(capsys, ["compare", "iso8608_c_72kmh", "--variants", "passive,,ideal"], "unknown variant ''")
    _refused(capsys, ["eha", "bench", "--test", "step", "--variants", ""], "--variants: give comma-separated EHA presets")
    _refused(capsys, ["eha", "bench", "--test", "step", "--variants", "baseline,,improved"], "unknown EHA variant ''")


def test_a_variant_listed_twice_is_refused_not_dropped(capsys):
    """Each variant has one column (and one row in a sweep): a second mention was dropped unsaid."""
    _refused(capsys, ["compare", "iso8608_c_72kmh", "--variants", "ideal,passive,ideal"],
             "--variants: 'ideal' is listed twice; list each variant once")
    _refused(capsys, ["run", "iso8608_c_72kmh", "--set", "variants=[ideal, ideal]", "--set", "expect=[]"],
             "field 'variants': 'ideal' is listed twice; list each variant once")
    _refused(capsys, ["eha", "bench", "--test", "step", "--variants", "baseline,baseline"],
             "--variants: 'baseline' is listed twice; list each EHA variant once")
    import suspension
    from suspension.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="variants: 'ideal' is listed twice"):
        suspension.compare("iso8608_c_72kmh", ["ideal", "ideal"])


def test_mujoco_leaves_no_log_file_in_the_working_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = subprocess.run([sys.executable, "-c", (
        "import math; from suspension.sim import *; from suspension.control import Skyhook;"
        "from suspension.road import RoadProfile; from suspension.vehicle import VehicleParams\n"
        "cfg = SimConfig(model='quarter_car', vehicle=VehicleParams(), controller=Skyhook(math.nan),"
        " road=RoadProfile([], -10, 100), speed_m_s=20.0, duration_s=0.5)\n"
        "try: simulate(cfg, Variant('ideal', 'ideal'))\nexcept DivergenceError as e: print(e)")],
        capture_output=True, text=True, timeout=120)
    assert "MuJoCo: mjWARN_BAD" in code.stdout and "WARNING" not in code.stderr
    assert list(tmp_path.iterdir()) == []


# -- sweeps ----------------------------------------------------------------------------------------------------
def _sweep(tmp_path, axes, extra="", name="s.yaml", base=None):
    p = tmp_path / name
    p.write_text(f"base: {base or ROADS / 'iso8608_c_72kmh.yaml'}\nvariants: [passive]\nset: {{duration_s: 0.3}}\n"
                 f"axes:\n{axes}{extra}")
    return str(p)


@pytest.mark.parametrize("axes, extra, needle", [
    ("  eha.peak_torque_nm: [10, -5, abc]\n", "", "all numbers or all strings"),
    ("  road.class: [C, 7]\n", "", "all numbers or all strings"),
    ("  road.seed: [1, .nan]\n", "", "finite number"),
    ("  eha.peak_torque_nm: {linspace: [10, 20, 0]}\n", "", "axes.eha.peak_torque_nm.linspace: linspace needs"),
    ("  eha.peak_torque_nm: {linspace: [1, 2, 100000000]}\n  road.seed: {linspace: [1, 2, 100000000]}\n", "",
     "count <= 100000, got count 100000000"),
    ("  eha.inertia_scale: {range: [0.5, 1]}\n", "sample: {random: 1000000000}\n", "sample.random"),
    ("  eha.inertia_scale: {range: [0.5, 1]}\n", "sample: {lhs: 2, seed: -1}\n", "sample.seed"),
    ("  road.class: [C, Q]\n", "", "road.class"),  # every value is validated, not only the first
    # The same case twice is one row (rows are their content): the sweep said 3 rows and wrote 2.
    ("  road.seed: [1, 2, 1]\n", "", "axes.road.seed: 1 is listed twice; list each value once"),
    ("  vehicle.sprung_mass_kg: [300, 300.0]\n", "", "axes.vehicle.sprung_mass_kg: 300.0 is listed twice"),
])
def test_bad_sweep_files_are_refused(tmp_path, capsys, axes, extra, needle):
    out = tmp_path / "r.parquet"
    _refused(capsys, ["sweep", _sweep(tmp_path, axes, extra), "--workers", "1", "--out", str(out)], needle)
    assert not out.exists() and not (tmp_path / "r.parquet.parts").exists()


def test_a_variant_twice_in_a_sweep_is_refused(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(f"base: {ROADS / 'iso8608_c_72kmh.yaml'}\nvariants: [passive, ideal, passive]\n"
                    "set: {duration_s: 0.3}\naxes:\n  road.seed: [1, 2]\n")
    _refused(capsys, ["sweep", str(path), "--out", str(tmp_path / "r.parquet")],
             "variants: 'passive' is listed twice; list each variant once")
    assert not (tmp_path / "r.parquet").exists()


def test_a_case_drawn_twice_runs_once_and_the_count_says_so(tmp_path):
    """Random sampling draws a list axis's values with replacement: 6 draws of 2 classes repeat
    cases. Each distinct case runs once and has one row, and what the sweep says it wrote is what
    the file holds."""
    from suspension.sweep import run_sweep

    said = []
    rows = run_sweep(_sweep(tmp_path, "  road.class: [B, C]\n", "sample: {random: 6, seed: 1}\n"),
                     tmp_path / "r.parquet", workers=1, progress=False, log=said.append)
    table = read_table(tmp_path / "r.parquet")
    ids = [r["case_id"] for r in rows]
    assert len(ids) == len(set(ids)) == len(table) == 2
    assert sorted(r["road.class"] for r in table) == ["B", "C"]
    assert "6 cases × 1 variants = 6 runs (4 the same as an earlier one: 2 distinct, a row each)" in said[0]
    assert said[-1].endswith(": 2 rows, 0 failed")


def test_a_field_both_fixed_and_swept_is_refused(tmp_path, capsys):
    """A case applies its axes after set:, so the fixed value was dropped without a word."""
    sweep = _sweep(tmp_path, "  road.speed_kmh: [50, 70]\n  road.seed: [1, 2]\n")
    out = str(tmp_path / "r.parquet")
    for fixed, axis in (("road.speed_kmh=60", "road.speed_kmh"), ("road={speed_kmh: 60}", "road.speed_kmh"),
                        ("road.seed=3", "road.seed")):
        _refused(capsys, ["sweep", sweep, "--set", fixed, "--out", out],
                 f"set: {axis} is also set by the axis {axis}, whose values every case takes")
    assert main(["sweep", sweep, "--set", "road={class: D}", "--workers", "1", "--out", out]) == 0  # merged, no clash
    rows = read_table(out)
    assert {(r["road.speed_kmh"], r["road.seed"]) for r in rows} == {(50, 1), (50, 2), (70, 1), (70, 2)}


def test_an_alias_bomb_in_a_sweep_is_refused(tmp_path, capsys):
    p = tmp_path / "bomb.yaml"
    p.write_text(f"base: {ROADS / 'iso8608_c_72kmh.yaml'}\na: &a [x, x, x]\nb: &b [*a, *a, *a]\n"
                 "set: {c: [*b, *b, *b]}\naxes: {road.seed: [1]}\n")
    _refused(capsys, ["sweep", str(p), "--out", str(tmp_path / "r.parquet")], "aliases")


def test_an_unreachable_dask_scheduler_is_named_within_ten_seconds(tmp_path, capsys):
    sweep = _sweep(tmp_path, "  road.seed: [1]\n")
    for address in ("tcp://127.0.0.1:9", "not-an-address"):
        started = time.perf_counter()
        _refused(capsys, ["sweep", sweep, "--dask", address, "--out", str(tmp_path / "r.parquet")], f"--dask {address}")
        assert time.perf_counter() - started < 15


@pytest.mark.slow
def test_rows_are_the_content_of_the_case_and_a_folder_belongs_to_one_sweep(tmp_path, capsys):
    from suspension.sweep import read_table

    base = tmp_path / "base.yaml"
    base.write_text("name: b\nduration_s: 0.3\nvariants: [passive]\nvehicle: {sprung_mass_kg: 2000}\n")
    sweep = _sweep(tmp_path, "  road.seed: [1, 2]\n", base=base)
    out = tmp_path / "r.parquet"
    assert main(["sweep", sweep, "--workers", "1", "--out", str(out)]) == 0
    first = {r["road.seed"]: r["body_accel_rms"] for r in read_table(out)}
    # Same file name, other contents: the rows are not reused.
    base.write_text("name: b\nduration_s: 0.3\nvariants: [passive]\nvehicle: {sprung_mass_kg: 900}\nroad: {class: D}\n")
    _refused(capsys, ["sweep", sweep, "--workers", "1", "--out", str(out)], "belong to another sweep")
    assert main(["sweep", sweep, "--workers", "1", "--out", str(out), "--fresh"]) == 0
    second = {r["road.seed"]: r["body_accel_rms"] for r in read_table(out)}
    assert all(second[s] > 1.5 * first[s] for s in first)  # class D on a lighter body
    # Another sweep to the same --out: refused, the rows stay the first sweep's.
    other = _sweep(tmp_path, "  road.seed: [3, 4, 5]\n", name="other.yaml", base=base)
    _refused(capsys, ["sweep", other, "--workers", "1", "--out", str(out)], "belong to another sweep")
    assert len(read_table(out)) == 2
    # Broken part files are ignored and recomputed, never a traceback.
    parts = sorted((tmp_path / "r.parquet.parts").glob("*.json"))
    parts[0].write_text("[]")
    parts[1].write_bytes(b"\x00\xff binary")
    assert main(["sweep", sweep, "--workers", "1", "--out", str(out)]) == 0
    assert {r["road.seed"]: r["body_accel_rms"] for r in read_table(out)} == second
    assert "2 to run" in capsys.readouterr().out


# -- the recording process -------------------------------------------------------------------------------------
@pytest.mark.slow
def test_the_recorder_dies_with_its_parent(tmp_path):
    """SIGKILL the CLI during a --rrd run: its recording child must not live on as an orphan."""
    script = ("import os, sys, time\nfrom suspension.recording import RecordingWriter\n"
              "w = RecordingWriter()\nprint(w._proc.pid, flush=True)\ntime.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    time.sleep(1.0)
    parent.send_signal(signal.SIGKILL)
    parent.wait(timeout=10)
    for _ in range(50):
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the recording child outlived its parent")


def _ctrl_c_default() -> None:
    """In the child: Ctrl-C as at a terminal. A job started in the background by a shell (CI, `&`)
    inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_ctrl_c_during_a_recorded_run_prints_one_line(tmp_path):
    path = tmp_path / "r.rrd"
    proc = subprocess.Popen([sys.executable, "-m", "suspension", "run", "iso8608_c_72kmh", "--variant", "improved",
                             "--duration", "1200", "--rrd", str(path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=tmp_path, preexec_fn=_ctrl_c_default)
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert err.strip() == "interrupted" and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MB tmpfs (needs root and mount); skipped where the machine does not allow it."""
    mount = tmp_path / "small"
    mount.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mount)], capture_output=True).returncode:
        pytest.skip("cannot mount a small tmpfs here (needs root) to fill a disk")
    yield mount
    subprocess.run(["umount", str(mount)], capture_output=True)


def test_a_full_disk_gives_one_line_and_no_file(small_disk, capsys, monkeypatch):
    run = ["run", "iso8608_c_72kmh", "--variant", "improved", "--duration", "60", "--skip-expect"]
    _refused(capsys, run + ["--rrd", str(small_disk / "r.rrd")], "MB free on")  # refused before the run
    # Past the estimate (as when the disk fills during the run), the write fails in one line too.
    import suspension.cli as cli

    monkeypatch.setattr(cli, "_check_free_space", lambda *a: None)
    started = time.perf_counter()
    _refused(capsys, run + ["--rrd", str(small_disk / "r.rrd")], "recording failed")
    assert time.perf_counter() - started < 60
    assert list(small_disk.iterdir()) == []
    # A disk with no room at all: --json fails in one line, no file.
    with open(small_disk / "fill", "wb") as fh:
        try:
            while True:
                fh.write(b"\0" * 65536)
                fh.flush()
        except OSError:
            pass
    _refused(capsys, ["run", "iso8608_c_72kmh", "--variant", "passive", "--duration", "1", "--skip-expect",
                      "--json", str(small_disk / "o.json")], "o.json")
    assert sorted(p.name for p in small_disk.iterdir()) == ["fill"]
