"""The Python API: the README's example runs, and its results are the simulator's own."""

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

import suspension

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_readme_example_runs_and_says_what_the_simulator_says():
    text = README.read_text()
    code = re.search(r"## Python API\n\n```python\n(.*?)```", text, re.S).group(1)
    out = io.StringIO()
    namespace: dict = {}
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102  (our own README)
    runs = namespace["runs"]
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("passive") and lines[1].startswith("improved") and lines[2].startswith("power")
    assert runs["improved"].metrics["body_accel_wk_rms"] < runs["passive"].metrics["body_accel_wk_rms"]
    assert f"{runs['improved'].metrics['body_accel_wk_rms']:.3f}" in lines[1]
    assert runs["improved"].info.engine == "compiled" and runs["improved"].info.duration_s == 20.0
    frame = namespace["frame"]
    assert frame.shape[0] == runs["improved"].time.size and frame.index.name == "time_s"


def test_results_are_the_engine_s_own_and_traces_are_named_like_the_recording():
    from suspension import scenario as sc
    from suspension.sim import simulate

    scenario = suspension.load_scenario("half_car_iso8608_c_72kmh", ["duration_s=3"])
    run = suspension.simulate(scenario, "baseline")
    spec, _ = sc.load("half_car_iso8608_c_72kmh", ["duration_s=3"])
    raw = simulate(sc.build_config(spec), sc.build_variant(spec, "baseline"))
    assert run.metrics == {k: v for k, v in raw.metrics.items() if isinstance(v, float)}
    assert run.comfort_label == raw.metrics["comfort_label"]
    np.testing.assert_array_equal(run.traces["eha/current_front"], raw["eha_current_front"])
    assert "eha/current" not in run.traces and "suspension/travel" not in run.traces  # corners only
    # The trace RMS is the metric but for the content above the log's Nyquist frequency.
    assert np.sqrt(np.mean(run.traces["comfort/body_accel"] ** 2)) == pytest.approx(run.metrics["body_accel_rms"],
                                                                                      rel=1e-3)
    assert run.info.versions["suspension"] == suspension.__version__ and run.info.eha_substeps == 1
    with pytest.raises(sc.ScenarioError, match="duration_s"):
        suspension.load_scenario("iso8608_c_72kmh", {"duration_s": float("nan")})
    assert "simulate" in dir(suspension)


def test_a_lone_string_or_an_empty_list_where_a_list_belongs_is_refused_by_name():
    """Iterated, "duration_s=20" would be one override per character and "improved" the variants
    "i", "m", …; an empty list of variants used to mean every variant."""
    from suspension import scenario as sc

    with pytest.raises(sc.ScenarioError, match=r"^sets: .*got str 'duration_s=1'"):
        suspension.load_scenario("iso8608_c_72kmh", "duration_s=1")
    with pytest.raises(sc.ScenarioError, match=r"^sets: .*got int 3"):
        suspension.load_scenario("iso8608_c_72kmh", 3)
    scenario = suspension.load_scenario("iso8608_c_72kmh", ("duration_s=0.05",))
    assert scenario.spec.duration_s == 0.05
    for bad in ("improved", [], ()):
        with pytest.raises(sc.ScenarioError, match=r"^variants: a non-empty list .*allowed: passive, ideal"):
            suspension.compare(scenario, bad)
    assert list(suspension.compare(scenario, ("passive",))) == ["passive"]


def test_what_a_run_would_not_say_by_itself_comes_as_a_warning():
    """The command line's notes (scenario.notes, result_notes), as warnings from the API: a --set the
    variant does not read, a road event beyond the run's distance, a shock past ISO 2631-1's limits
    for the basic method. None for a run that reads and reaches all, on a random road."""
    import warnings

    scenario = suspension.load_scenario("pothole_40kmh", {"duration_s": 1, "eha.inertia_scale": 0.5})
    with pytest.warns(UserWarning) as caught:
        suspension.simulate(scenario, "passive", traces=False)
    assert [str(w.message).split(" ")[0:2] for w in caught] == [["--set", "eha.inertia_scale=0.5"],
                                                                ["road.events.0", "(pothole"]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        suspension.simulate(suspension.load_scenario("iso8608_c_72kmh", {"duration_s": 3}), "improved", traces=False)
    # Over the pothole the figures pass ISO 2631-1 §6.3's limits for the basic method: said too.
    with pytest.warns(UserWarning, match=r"^improved: MTVV/a_w up to 1\.\d+ \(> 1\.5\), VDV/\(a_w·T\^¼\) up to 2\.\d+ "
                                         r"\(> 1\.75\): by ISO 2631-1 §6\.3 the basic method"):
        suspension.simulate(suspension.load_scenario("pothole_40kmh", {"duration_s": 3}), "improved", traces=False)
