"""Rerun recordings, read back with Rerun's own reader (`rerun rrd print`/`verify`)."""

import re
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from suspension import scenario as sc
from suspension.cli import main

RERUN = str(Path(sys.executable).with_name("rerun")) if Path(sys.executable).with_name("rerun").exists() else shutil.which("rerun")
CHUNK = re.compile(r"^Chunk\(\S+\) with (\d+) rows \([^)]*\) - (\S+) - data columns: \[(.*)\]")


def _print(path, verbose=""):
    args = [RERUN, "rrd", "print"] + ([verbose] if verbose else []) + [str(path)]
    out = subprocess.run(args, capture_output=True, text=True, check=True, env={"RERUN_ANALYTICS": "0", "PATH": ""})
    return out.stdout


def _rows(path):
    """{entity path: {component columns: total rows}} of the recording's data store."""
    rows = defaultdict(lambda: defaultdict(int))
    for line in _print(path).splitlines():
        m = CHUNK.match(line)
        if m:
            rows[m.group(2)][m.group(3)] += int(m.group(1))
    return rows


def _scalar_values(path, entity):
    """The Scalars of one entity, in time order, parsed from the fully verbose print."""
    text = _print(path, "-vvv")
    values, inside = [], False
    for line in text.splitlines():
        if line.startswith("Chunk("):
            inside = f" - {entity} - " in line
        elif inside and line.startswith("│ │ row_"):
            cells = [c.strip() for c in line.strip("│ ").split("┆")]
            if len(cells) == 3 and cells[2].startswith("["):
                values.append(float(cells[2].strip("[]")))
    return np.array(values)


@pytest.fixture(scope="module")
def compare_recording(tmp_path_factory):
    d = tmp_path_factory.mktemp("rrd")
    path, js = d / "c.rrd", d / "c.json"
    # 0.4 s is too short for the scenario's expectations: skipped.
    assert main(["compare", "iso8608_c_72kmh", "--duration", "0.4", "--rrd", str(path), "--json", str(js),
                 "--skip-expect"]) == 0
    return path


def test_recording_verifies_and_holds_every_variant(compare_recording):
    r = subprocess.run([RERUN, "rrd", "verify", str(compare_recording)], capture_output=True, text=True)
    assert r.returncode == 0
    rows = _rows(compare_recording)
    for v in ("passive", "ideal", "baseline", "improved"):
        assert rows[f"/variants/{v}/comfort/body_accel"]["Scalars:scalars"] == 100  # 0.4 s at 250 Hz
        assert f"/variants/{v}/scene/body" in rows
    for v in ("baseline", "improved"):
        for leaf in ("current", "voltage", "speed", "torque", "torque_limit", "pressure", "pump_flow",
                     "electrical_power", "winding_temperature"):
            assert rows[f"/variants/{v}/eha/{leaf}"]["Scalars:scalars"] == 100, leaf
    assert "/variants/passive/eha/current" not in rows
    assert "TextDocument:text" in " ".join(rows["/metrics"]) and "/scenario" in rows


def test_blueprint_is_in_the_file(compare_recording):
    text = _print(compare_recording)
    assert "Blueprint" in text and "ViewBlueprint" in text


def test_recorded_values_match_the_run(compare_recording, tmp_path):
    from suspension.sim import simulate

    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=0.4"])
    res = simulate(sc.build_config(spec), sc.build_variant(spec, "improved"))
    recorded = _scalar_values(compare_recording, "/variants/improved/eha/current")
    np.testing.assert_allclose(recorded, res["eha_current"][::4], rtol=1e-12, atol=1e-12)
    travel = _scalar_values(compare_recording, "/variants/improved/suspension/travel")
    np.testing.assert_allclose(travel, res["suspension_travel"][::4], rtol=1e-12, atol=1e-15)


def test_existing_file_is_not_overwritten_without_force(compare_recording, capsys):
    before = compare_recording.stat().st_mtime_ns
    assert main(["run", "iso8608_c_72kmh", "--duration", "0.2", "--rrd", str(compare_recording)]) == 2
    assert "--force" in capsys.readouterr().err
    assert compare_recording.stat().st_mtime_ns == before
    assert main(["run", "iso8608_c_72kmh", "--variant", "passive", "--duration", "0.2", "--rrd",
                 str(compare_recording), "--force"]) == 0
    assert "/variants/passive/comfort/body_accel" in _rows(compare_recording)


def test_failed_run_leaves_no_recording(tmp_path):
    path = tmp_path / "bad.rrd"
    assert main(["run", "iso8608_c_72kmh", "--set", "road.class=Z", "--rrd", str(path)]) == 2
    assert not path.exists() and not list(tmp_path.iterdir())


def test_the_recording_child_starts_before_the_scenario_and_is_ended_on_bad_input(tmp_path, monkeypatch):
    """The child imports Rerun while this process loads the scenario and numba (so a short run's end
    does not wait for it); a bad input still exits 2 with no file, and leaves no child running."""
    from suspension import recording

    events, writers = [], []
    plain_init, plain_load = recording.RecordingWriter.__init__, sc.load

    def init(self):
        events.append("recorder")
        writers.append(self)
        plain_init(self)

    def load(*args, **kw):
        events.append("scenario")
        return plain_load(*args, **kw)

    monkeypatch.setattr(recording.RecordingWriter, "__init__", init)
    monkeypatch.setattr(sc, "load", load)
    path = tmp_path / "bad.rrd"
    assert main(["run", "iso8608_c_72kmh", "--set", "duration_s=-1", "--rrd", str(path)]) == 2
    assert events == ["recorder", "scenario"]
    assert not writers[0]._proc.is_alive()
    assert not list(tmp_path.iterdir())


def test_diverged_run_leaves_no_recording(tmp_path, capsys, monkeypatch):
    # Validation refuses what would diverge (an explicit tyre too stiff for the step); the sim level does not.
    from suspension import sim

    plain = sim.simulate

    def stiff_tyre(cfg, variant, **kw):
        vehicle = type(cfg.vehicle)(**{**cfg.vehicle.__dict__, "tyre_stiffness_n_per_m": 1e10})
        return plain(type(cfg)(**{**cfg.__dict__, "vehicle": vehicle, "physics_dt": 1e-3}), variant, **kw)

    monkeypatch.setattr(sim, "simulate", stiff_tyre)
    path = tmp_path / "diverged.rrd"
    code = main(["run", "iso8608_c_72kmh", "--variant", "passive", "--duration", "1", "--rrd", str(path)])
    assert code == 1 and "diverged at t =" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_writer_process_reports_its_error_and_leaves_no_file(tmp_path):
    from suspension.recording import RecordingWriter

    writer = RecordingWriter()
    with pytest.raises(RuntimeError, match="recording failed: TypeError"):
        writer.write(tmp_path / "x.rrd", results={}, metrics={}, no_such_argument=1)
    assert not list(tmp_path.iterdir())


def test_bench_recording(tmp_path):
    path = tmp_path / "b.rrd"
    assert main(["eha", "bench", "--test", "sine", "--rrd", str(path)]) == 0
    rows = _rows(path)
    assert rows["/variants/baseline/position/actual"]["Scalars:scalars"] == 3000  # 3 s at 1 kHz
    assert "/variants/improved/eha/torque_limit_plus" in rows


@pytest.mark.parametrize("name", sorted(p.stem for p in sc.scenario_dir().glob("*.yaml")))
def test_every_scenario_records(name, tmp_path):
    path = tmp_path / f"{name}.rrd"
    assert main(["compare", name, "--duration", "0.2", "--rrd", str(path), "--skip-expect"]) == 0
    rows = _rows(path)
    spec, _ = sc.load(name)
    for v in spec.variants:
        assert rows[f"/variants/{v}/comfort/body_accel"]["Scalars:scalars"] == 50


def test_a_run_streams_every_sample_once_in_blocks():
    """What a recording receives as the run goes is exactly the run's traces: no sample twice or lost."""
    from suspension.sim import simulate

    spec, _ = sc.load("half_car_iso8608_c_72kmh", ["duration_s=2.5"])
    cfg, variant = sc.build_config(spec), sc.build_variant(spec, "improved")
    blocks = []
    streamed = simulate(cfg, variant, keep_traces=False,
                        on_block=lambda first, t, sig: blocks.append((first, t.copy(), {k: v.copy() for k, v in sig.items()})))
    kept = simulate(cfg, variant)
    assert [b[0] for b in blocks] == [0, 1000, 2000] and streamed.signals == {}
    np.testing.assert_array_equal(np.concatenate([b[1] for b in blocks]), kept.time)
    for key in kept.signals:
        np.testing.assert_array_equal(np.concatenate([b[2][key] for b in blocks]), kept[key])
    assert streamed.metrics == kept.metrics


def test_blocks_thinned_and_merged_are_the_run_thinned():
    """The writer thins each block and merges them before sending: what the recording gets must be
    what thinning the whole run gives, sample for sample (here with blocks that cut the strides)."""
    from suspension.recording import merge_thinned, thin_block
    from suspension.sim import simulate

    spec, _ = sc.load("half_car_iso8608_c_72kmh", ["duration_s=1.3"])
    kept = simulate(sc.build_config(spec), sc.build_variant(spec, "improved"))
    rates = {"scalar_hz": 250.0, "view_hz": 60.0, "speed_m_s": 20.0}
    cuts = [0, 7, 333, 334, 1000, kept.time.size]
    parts = [thin_block(a, kept.time[a:b], {k: v[a:b] for k, v in kept.signals.items()}, **rates)
             for a, b in zip(cuts, cuts[1:])]
    merged, whole = merge_thinned(parts), thin_block(0, kept.time, kept.signals, **rates)
    assert merged.keys() == whole.keys()
    for key in whole:
        np.testing.assert_array_equal(merged[key][0], whole[key][0])
        assert merged[key][1].keys() == whole[key][1].keys()
        for name in whole[key][1]:
            np.testing.assert_array_equal(merged[key][1][name], whole[key][1][name])
    assert whole["series"][0].size == 325  # 1.3 s at 250 Hz: the strides are real, not 1


def test_a_long_run_is_recorded_whole_in_merged_chunks(tmp_path):
    """The writer sends a variant's blocks once ``CHUNK_ROWS`` rows are pending: a 6 s run at
    1000 Hz goes out as two chunks of 3000 rows (three one-second blocks each), every sample once
    and in order."""
    from suspension.recording import CHUNK_ROWS
    from suspension.sim import simulate

    path = tmp_path / "long.rrd"
    assert main(["run", "iso8608_c_72kmh", "--variant", "improved", "--duration", "6", "--rrd-hz", "1000",
                 "--rrd", str(path), "--skip-expect"]) == 0
    entity = "/variants/improved/eha/current"
    chunks = [int(m.group(1)) for m in map(CHUNK.match, _print(path).splitlines())
              if m and m.group(2) == entity and "Scalars:scalars" in m.group(3)]  # not its static style
    assert CHUNK_ROWS <= 3000 < CHUNK_ROWS + 1000 and chunks == [3000, 3000]
    spec, _ = sc.load("iso8608_c_72kmh", ["duration_s=6"])
    res = simulate(sc.build_config(spec), sc.build_variant(spec, "improved"))
    np.testing.assert_allclose(_scalar_values(path, entity), res["eha_current"], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("scenario", ["iso8608_c_72kmh", "half_car_iso8608_c_72kmh", "full_car_iso8608_c_72kmh"])
def test_the_free_space_estimate_bounds_the_recording(scenario, tmp_path):
    """The command refuses a recording that the disk cannot hold before it runs, from
    ``recording_size_bytes``: it must be an upper bound of the file, and not a loose one (a full
    car's file was 2.5 times the estimate when it counted 40 series whatever the model)."""
    from suspension.recording import recording_size_bytes

    path = tmp_path / "r.rrd"
    assert main(["compare", scenario, "--duration", "3", "--rrd-hz", "1000", "--rrd", str(path), "--skip-expect"]) == 0
    spec, _ = sc.load(scenario)
    estimate = recording_size_bytes(3.0, len(spec.variants), 1000.0, spec.model)
    assert path.stat().st_size <= estimate <= 2.0 * path.stat().st_size


@pytest.mark.parametrize("model", ["quarter_car", "half_car", "full_car"])
def test_every_path_the_blueprint_shows_is_logged(tmp_path, model):
    """Rerun's query expressions take exact paths or a trailing /** only: a path that matches no
    entity leaves its view empty (the 3-D view was, with /variants/*/scene/**)."""
    from suspension.recording import view_contents

    path = tmp_path / "r.rrd"
    name = {"quarter_car": "iso8608_c_72kmh", "half_car": "half_car_iso8608_c_72kmh",
            "full_car": "full_car_iso8608_c_72kmh"}[model]
    assert main(["compare", name, "--duration", "0.2", "--rrd", str(path), "--skip-expect"]) == 0
    entities = set(_rows(path))
    for title, paths in view_contents(["passive", "ideal", "baseline", "improved"], ["baseline", "improved"],
                                      model).items():
        for p in paths:
            assert "*" not in p.removesuffix("/**"), p
            hit = any(e.startswith(p[:-2]) for e in entities) if p.endswith("/**") else p in entities
            assert hit, (title, p)
