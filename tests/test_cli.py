"""The CLI contract: commands, JSON keys, exit codes, one-line errors, no half-written files."""

import json
import os
import subprocess
import sys

import pytest

from suspension.cli import main

BASE = "name: t\nduration_s: 0.5\nroad: {type: iso8608, class: C, speed_kmh: 72, seed: 1}\nvariants: [passive, ideal]\n"


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("text, needle", [
    (BASE.replace("class: C", "class: Z"), "road.class"),
    (BASE + "vehicle: {sprung_mass_kg: -5}\n", "vehicle.sprung_mass_kg"),
    (BASE + "roadd: {}\n", "unknown key 'roadd' (did you mean 'road'?)"),
    (BASE.replace("speed_kmh: 72", "speed_kmh: -3"), "road.speed_kmh"),
    (BASE + "eha: {inertia_scal: 0.5}\n", "did you mean 'inertia_scale'"),
    (BASE.replace("[passive, ideal]", "[passive, turbo]"), "unknown variant 'turbo'"),
    ("name: t\nroad: [unclosed\n", "malformed YAML"),
    (BASE.replace("seed: 1}", "seed: 1, n_min_cycles_per_m: 3}"), "band reversed"),
    (BASE + "controller_hz: 300\n", "controller_hz = 300 Hz is not an integer divisor"),
    (BASE.replace("[passive, ideal]", "[passive, baseline]") + "physics_dt_s: 5.0e-4\n",
     "physics_dt_s = 0.0005 s must be at most, or an integer multiple of, the EHA drive's current-loop period"),
    (BASE.replace("[passive, ideal]", "[improved]") + "eha: {current_loop_hz: 3000}\n", "current_loop_hz = 3000 Hz"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, capsys, text, needle):
    out = tmp_path / "out.json"
    code = main(["run", _write(tmp_path, text), "--json", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert needle in err and "\n" not in err and "Traceback" not in err
    assert not out.exists()
    assert not list(tmp_path.glob(".out.json*"))


def test_allowed_values_are_named(tmp_path, capsys):
    assert main(["run", _write(tmp_path, BASE.replace("class: C", "class: Z"))]) == 2
    err = capsys.readouterr().err
    assert "'A'" in err and "'H'" in err and "'Z'" in err


def test_compare_json_shape_and_expect_exit_codes(tmp_path):
    # 1.5 s: the road fades in over its first 10 m (0.5 s), and skyhook's gain shows once it is there
    text = (BASE.replace("duration_s: 0.5", "duration_s: 1.5")
            + "expect:\n  - {variant: ideal, metric: body_accel_rms, below_variant: passive, by_pct: 1}\n")
    out = tmp_path / "r.json"
    assert main(["compare", _write(tmp_path, text), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert {"scenario", "scenario_text", "versions", "variants", "expect"} <= set(data)
    keys = {"body_accel_rms", "body_accel_wk_rms", "body_accel_vdv", "suspension_travel_rms", "suspension_travel_max",
            "tyre_load_rms", "energy_electrical_j", "power_mean_w"}
    for v in ("passive", "ideal"):
        assert keys <= set(data["variants"][v]["metrics"])
    assert data["expect"][0]["passed"] is True
    failing = BASE + "expect:\n  - {variant: ideal, metric: body_accel_rms, max: 0.001}\n"
    assert main(["compare", _write(tmp_path, failing, "f.yaml"), "--json", str(out)]) == 1
    assert json.loads(out.read_text())["expect"][0]["passed"] is False


def test_run_one_variant_with_set_and_seed(tmp_path):
    out = tmp_path / "r.json"
    assert main(["run", _write(tmp_path, BASE), "--variant", "ideal", "--seed", "3", "--set", "road.speed_kmh=50",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert list(data["variants"]) == ["ideal"]
    assert data["scenario"]["road"]["seed"] == 3 and data["scenario"]["road"]["speed_kmh"] == 50


def test_road_export_and_plot(tmp_path):
    out, png = tmp_path / "p.csv", tmp_path / "psd.png"
    assert main(["road", "iso8608_c_72kmh", "--length-m", "500", "--out", str(out), "--plot", str(png)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "x_m,z_m" and len(lines) > 1000
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_a_road_export_reads_back_as_the_run_it_came_from(tmp_path, capsys):
    """40 km/h × 3 s is 33.33… m: the export's last 1 cm point lies at or past it, so the file covers
    the run (a measured road must) and the run on it rides the same road."""
    import numpy as np

    out = tmp_path / "r.csv"
    sets = ["--set", "duration_s=3"]
    assert main(["road", "pothole_40kmh", *sets, "--out", str(out)]) == 0
    x = np.loadtxt(out, delimiter=",", skiprows=1)[:, 0]
    assert x[0] == 0.0 and 40 / 3.6 * 3 <= x[-1] < 40 / 3.6 * 3 + 0.01
    run = ["run", "pothole_40kmh", "--variant", "passive", "--skip-expect", *sets]
    assert main(run + ["--json", str(tmp_path / "a.json")]) == 0
    assert main(run + ["--set", "road.type=csv", "--set", f"road.csv={out}", "--set", "road.events=[]",
                       "--json", str(tmp_path / "b.json")]) == 0
    a, b = (json.loads((tmp_path / f"{n}.json").read_text())["variants"]["passive"]["metrics"] for n in "ab")
    assert b["body_accel_rms"] == pytest.approx(a["body_accel_rms"], rel=2e-2)  # re-read between 1 cm points
    assert main(["road", "pothole_40kmh", "--out", str(tmp_path / "c.csv"), "--plot", str(tmp_path / "p.txt")]) == 2
    assert "--plot" in capsys.readouterr().err and not (tmp_path / "c.csv").exists()


def test_road_export_is_the_driven_road_whatever_its_length(tmp_path):
    import numpy as np

    from suspension import scenario as sc

    exports = []
    for length in (500, 1900):  # shorter and longer than the 60 s run's 1200 m
        out = tmp_path / f"p{length}.csv"
        assert main(["road", "iso8608_c_72kmh", "--length-m", str(length), "--out", str(out)]) == 0
        exports.append(np.loadtxt(out, delimiter=",", skiprows=1))
    short, long_ = exports
    np.testing.assert_allclose(long_[:len(short)], short, rtol=0, atol=1e-9)
    spec, _ = sc.load("iso8608_c_72kmh")
    driven = sc.build_config(spec).road  # the profile the run's wheels read
    np.testing.assert_allclose(driven.height(short[:, 0]), short[:, 1], rtol=0, atol=1e-9)


def test_eha_analyze_json_keys(tmp_path):
    out = tmp_path / "a.json"
    assert main(["eha", "analyze", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for k in ("hydraulic_natural_frequency_hz", "open_loop_gain_m_per_rad", "motor_natural_frequency_hz",
              "motor_only_natural_frequency_hz"):
        assert k in data
    assert set(data["power_demand"]) >= {"frequency_hz", "motor_speed_rpm", "motor_torque_nm", "actuator_torque_nm",
                                         "motor_power_w", "actuator_power_w"}
    assert abs(data["power_demand"]["motor_speed_rpm"] - 1898.4) < 0.5


def test_eha_bench_sine_json(tmp_path):
    out = tmp_path / "b.json"
    assert main(["eha", "bench", "--test", "sine", "--json", str(out)]) == 0
    v = json.loads(out.read_text())["variants"]
    assert v["improved"]["max_tracking_error_mm"] < v["baseline"]["max_tracking_error_mm"]
    assert v["improved"]["energy"]["residual_fraction"] < 1e-3


def test_python_dash_m_entry_point():
    r = subprocess.run([sys.executable, "-m", "suspension", "eha", "bench", "--test", "cube"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and "invalid choice" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("user_choice", [None, "egl"])
def test_the_command_line_does_not_load_mujocos_opengl_unless_asked(user_choice):
    """The command line never renders with MuJoCo, so it skips GLFW's load (MUJOCO_GL=disable);
    a MUJOCO_GL the user set is kept."""
    script = ("import sys\nfrom suspension.__main__ import main\n"
              "sys.argv = ['suspension', 'run', 'iso8608_c_72kmh', '--variant', 'passive', '--duration', '0.01', "
              "'--skip-expect']\nmain()\nimport os\n"
              "print(os.environ['MUJOCO_GL'], 'mujoco' in sys.modules, 'glfw' in sys.modules, file=sys.stderr)\n")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if user_choice:
        env["MUJOCO_GL"] = user_choice
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True)
    assert r.stderr.split()[-3:] == [user_choice or "disable", "True", "False"]


def test_a_mujoco_gl_that_mujoco_refuses_is_bad_input(tmp_path):
    out = tmp_path / "run.json"
    r = subprocess.run([sys.executable, "-m", "suspension", "run", "iso8608_c_72kmh", "--duration", "0.1", "--json",
                        str(out)], capture_output=True, text=True, env={**os.environ, "MUJOCO_GL": "no-such-gl"})
    assert r.returncode == 2 and "Traceback" not in r.stderr and not out.exists()
    assert r.stderr.strip().count("\n") == 0 and "MUJOCO_GL='no-such-gl'" in r.stderr and "disable" in r.stderr


def test_bench_passes_its_arguments_to_the_benchmark_command(capfd):
    assert main(["bench", "--duration"]) == 2  # python -m benchmarks's own usage error
    assert "--duration: expected one argument" in capfd.readouterr().err


def test_output_into_a_closed_pipe_stops_quietly_after_writing_its_files(tmp_path):
    out = tmp_path / "m.json"
    proc = subprocess.Popen([sys.executable, "-m", "suspension", "run", "iso8608_c_72kmh", "--variant", "passive",
                             "--duration", "0.2", "--json", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # like `| head` that has already exited
    err = proc.stderr.read()
    assert proc.wait() == 141
    assert b"Traceback" not in err and b"BrokenPipe" not in err
    assert json.loads(out.read_text())["variants"]["passive"]["metrics"]["body_accel_rms"] > 0


def test_end_stop_hits_that_are_under_resolved_get_a_note(capsys):
    run = ["run", "speed_bump_20kmh", "--variant", "passive", "--duration", "4"]
    assert main(run + ["--set", "physics_dt_s=2e-4", "--set", "impact_substeps=1"]) == 0
    lines = capsys.readouterr().err.strip().splitlines()
    # one line each: the end stops', then ISO 2631-1's on the bump's shock (result_notes)
    assert lines[0].startswith("note: the struts hit their end stops (passive:") and len(lines) == 2
    assert "impact_substeps = 1 at physics_dt_s = 0.0002 s" in lines[0] and "ISO 2631-1 §6.3" in lines[1]
    assert main(run + ["--set", "physics_dt_s=1e-3"]) == 0  # sub-stepped, but coarser than 0.2 ms
    assert "physics_dt_s = 0.001 s (use at most 0.0002 s)" in capsys.readouterr().err
    for fine_enough in ([], ["--set", "physics_dt_s=2e-4"]):  # the shipped 25 µs; 0.2 ms with impact sub-steps
        assert main(run + fine_enough) == 0
        assert "end stops" not in capsys.readouterr().err
    assert main(["run", "iso8608_c_72kmh", "--variant", "passive", "--duration", "2"]) == 0  # no hits
    assert "end stops" not in capsys.readouterr().err


def test_a_set_that_no_variant_run_reads_gets_a_note(capsys, tmp_path):
    base = ["--duration", "0.2", "--skip-expect"]
    assert main(["run", "iso8608_c_72kmh", "--variant", "passive", "--set", "eha.inertia_scale=0.5",
                 "--set", "road.seed=2"] + base) == 0
    err = capsys.readouterr().err.strip()
    assert err == ("note: --set eha.inertia_scale=0.5 changes nothing for passive; it is read by baseline, improved, "
                   "inertia_30, inertia_54, torque_15, torque_20"), err
    assert main(["compare", "iso8608_c_72kmh", "--variants", "passive,improved", "--set", "eha.inertia_scale=0.5",
                 "--set", "controller.sky_damping_n_s_per_m=1e4"] + base) == 0
    assert "note" not in capsys.readouterr().err  # the improved EHA reads both
    assert main(["run", "iso8608_c_72kmh", "--variant", "passive", "--set", "road.seed=1"] + base) == 0
    assert "note" not in capsys.readouterr().err  # the file's own value: nothing to say
    # A --set that another needs is read: road.csv for road.type=csv (its note would load a bad scenario).
    (tmp_path / "r.csv").write_text("x_m,z_m\n0,0\n5,0.01\n10,0\n")
    assert main(["run", "iso8608_c_72kmh", "--variant", "passive", "--set", "road.type=csv",
                 "--set", f"road.csv={tmp_path / 'r.csv'}", "--set", "road.speed_kmh=36"] + base) == 0
    assert "note" not in capsys.readouterr().err


def test_a_road_event_beyond_the_runs_distance_gets_a_note(capsys):
    """The pothole lies at 30 m: 1 s at 40 km/h ends at 11.1 m, before it; 3 s goes over it."""
    run = ["run", "pothole_40kmh", "--variant", "passive", "--skip-expect"]
    assert main(run + ["--duration", "1"]) == 0
    assert capsys.readouterr().err.strip() == ("note: road.events.0 (pothole at x_m = 30 m) lies beyond the run's "
                                               "11.1 m (road.speed_kmh × duration_s): the car never reaches it")
    assert main(run + ["--duration", "3"]) == 0
    assert "lies beyond" not in capsys.readouterr().err


def test_a_road_that_does_not_start_level_gets_a_note(tmp_path, capsys):
    """The car starts at rest on z = 0: a profile 20 mm up at x = 0 is a 20 mm step in its first
    step (the passive car's travel peaks at 23 mm, against 0.39 mm on the same file started level)."""
    base = ["run", "iso8608_c_72kmh", "--variant", "passive", "--set", "road.type=csv", "--set", "road.speed_kmh=36",
            "--set", "duration_s=1", "--skip-expect"]
    peaks = {}
    for name, lift in (("level", 0.0), ("raised", 0.02)):
        path = tmp_path / f"{name}.csv"
        path.write_text(f"x_m,z_m\n0,{lift}\n5,{lift + 0.001}\n10,{lift}\n20,{lift}\n")
        out = tmp_path / f"{name}.json"
        assert main(base + ["--set", f"road.csv={path}", "--json", str(out)]) == 0
        err = "\n".join(line for line in capsys.readouterr().err.strip().splitlines() if "ISO 2631-1" not in line)
        peaks[name] = json.loads(out.read_text())["variants"]["passive"]["metrics"]["suspension_travel_max"]
        if lift:
            assert err == ("note: road: 20 mm off level under a wheel at t = 0 (x_m = 0); the car starts at rest on "
                           "z = 0, so its first step meets that step (to start at rest, give the profile's heights "
                           "relative to its start)"), err
        else:
            assert "note" not in err
    assert peaks["raised"] > 20 * peaks["level"]
    # A random road without its fade-in starts at its full height under the tyre: the same note.
    assert main(["run", "iso8608_c_72kmh", "--variant", "passive", "--duration", "0.5", "--skip-expect",
                 "--set", "road.fade_in_m=0"]) == 0
    assert capsys.readouterr().err.strip().startswith(
        "note: road: 30.2 mm off level under a wheel at t = 0 (x_m = 0); the car starts at rest on z = 0, so its "
        "first step meets that step (road.fade_in_m > 0 fades the random road in from level)")


def test_the_ideal_actuators_electrical_figures_show_as_undefined_not_as_free(capsys):
    """The ideal actuator has no electrical model: its 0 W is no cost. Its metrics keep the keys
    (0.0); the tables show "–". The passive car's 0 W is true: it has no motor."""
    from suspension.report import metric_table

    assert main(["compare", "iso8608_c_72kmh", "--duration", "0.2", "--variants", "passive,ideal,improved",
                 "--skip-expect"]) == 0
    rows = {line[:26].strip(): line[35:].split() for line in capsys.readouterr().out.splitlines()}
    assert rows["mean electrical power"][:2] == ["0", "–"] and float(rows["mean electrical power"][2]) > 100
    assert rows["electrical energy"][1] == "–" and rows["body accel RMS"][1] != "–"
    table = metric_table({"passive": {"power_mean_w": 0.0}, "ideal": {"power_mean_w": 0.0, "body_accel_rms": 1.0}})
    assert "<th scope=row>power_mean_w</th><td>0</td><td>–</td>" in table and "<td>1</td>" in table


def test_below_a_negative_figure_by_a_percentage_is_further_from_zero():
    """by_pct is of the reference's magnitude: 5 % below a net regeneration of −100 J is −105 J (the
    bound was −95 J, so −97 J passed as 5 % below −100 J)."""
    from suspension import scenario as sc

    spec = sc.validate({"name": "x", "variants": ["passive", "baseline"], "expect": [
        {"variant": "baseline", "metric": "energy_electrical_j", "below_variant": "passive", "by_pct": 5}]}, "x")
    for value, passed in ((-97.0, False), (-106.0, True)):
        (e,) = sc.check_expectations(spec, {"passive": {"energy_electrical_j": -100.0},
                                            "baseline": {"energy_electrical_j": value}})
        assert (e["passed"], e["bound"]) == (passed, -105.0), e
    (e,) = sc.check_expectations(spec, {"passive": {"energy_electrical_j": 100.0}, "baseline": {"energy_electrical_j": 94.0}})
    assert e["passed"] and e["bound"] == 95.0
    assert e["message"] == "baseline energy_electrical_j: 94 below passive's 100 by 5 % (bound 95)"


def test_skip_expect_says_so_and_pass_lines_show_value_and_bound(tmp_path, capsys):
    text = BASE + "expect:\n  - {variant: ideal, metric: body_accel_rms, max: 1.0e-3}\n"
    scenario = _write(tmp_path, text)
    assert main(["compare", scenario]) == 1  # the bound fails
    assert "FAIL ideal body_accel_rms:" in capsys.readouterr().out
    assert main(["compare", scenario, "--skip-expect"]) == 0
    out = capsys.readouterr().out
    assert "skipped 1 expectation(s) of the scenario (--skip-expect)" in out and "FAIL" not in out
    assert main(["compare", _write(tmp_path, BASE + "expect:\n  - {variant: ideal, metric: body_accel_rms, max: 50}\n",
                                   "ok.yaml")]) == 0
    assert "PASS ideal body_accel_rms: " in (line := capsys.readouterr().out) and "within max 50" in line


def test_no_arguments_print_the_usage(capsys):
    assert main([]) == 2
    out = capsys.readouterr().out
    assert out.startswith("usage: suspension") and "compare" in out and "sweep" in out


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_trace_export_has_a_row_per_log_sample_and_json_says_how_it_was_made(tmp_path, suffix):
    import numpy as np
    import pyarrow.parquet as pq

    traces, js = tmp_path / f"t{suffix}", tmp_path / "r.json"
    assert main(["compare", _write(tmp_path, BASE), "--traces", str(traces), "--json", str(js)]) == 0
    if suffix == ".parquet":
        table = pq.read_table(traces).to_pydict()
    else:
        data = np.genfromtxt(traces, delimiter=",", names=True, deletechars="")
        table = {name: data[name] for name in data.dtype.names}
    time_s = np.asarray(table["time_s"])
    assert time_s.size == 500 and np.all(np.diff(time_s) > 0)  # 0.5 s at 1 kHz
    assert {"passive/comfort/body_accel", "ideal/suspension/travel", "ideal/force/delivered"} <= set(table)
    payload = json.loads(js.read_text())
    assert payload["versions"]["suspension"] and payload["variants"]["ideal"]["info"]["engine"] == "compiled"
    assert "name: t" in payload["scenario_text"]


def test_trace_export_needs_a_known_format(tmp_path, capsys):
    assert main(["run", _write(tmp_path, BASE), "--traces", str(tmp_path / "t.txt")]) == 2
    assert "give a .parquet or a .csv path" in capsys.readouterr().err


def test_every_option_has_help_text_and_the_analyze_variant_alias_works(tmp_path):
    import argparse

    from suspension.cli import build_parser

    def parsers(p, prefix):
        yield prefix, p
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from parsers(sub, f"{prefix} {name}")

    missing = [f"{where} {a.option_strings or a.dest}" for where, p in parsers(build_parser(), "suspension")
               for a in p._actions if not isinstance(a, argparse._SubParsersAction) and a.dest != "bench_args"
               and not a.help]
    assert missing == []
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["eha", "analyze", "--variant", "improved", "--json", str(a)]) == 0
    assert main(["eha", "analyze", "--variants", "improved", "--json", str(b)]) == 0
    assert json.loads(a.read_text()) == json.loads(b.read_text()) and json.loads(a.read_text())["variant"] == "improved"
