"""Property-based checks of the input contract (Hypothesis): whatever a scenario document, a --set
value or a sweep file holds, the CLI ends with exit 0, 1 or 2, never a traceback, never an output
file after exit 2, and never a result computed from a non-finite number."""

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from suspension.cli import main  # noqa: E402

ROADS = Path(__file__).resolve().parent.parent / "roads"

# Numbers a hostile user would type: ordinary, huge, tiny, negative, non-finite, and non-numbers.
NUMBERS = st.one_of(
    st.floats(min_value=-1e4, max_value=1e4, allow_nan=False),
    st.sampled_from([0.0, 1e-300, -1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, 1e-9, 7200.0]),
    st.integers(min_value=-10, max_value=10 ** 6),
)
VALUES = st.one_of(NUMBERS, st.booleans(), st.none(), st.text(max_size=6),
                   st.lists(NUMBERS, max_size=3), st.sampled_from(["C", "Z", "lqr", "bump", "csv", "half_car"]))

FIELDS = {
    "physics_dt_s": st.one_of(st.sampled_from([2e-4, 1e-3, 5e-4, 2.5e-5, 1e-6]), VALUES),
    "log_hz": st.one_of(st.sampled_from([1000, 5000, 20000, 999]), VALUES),
    "controller_hz": st.one_of(st.sampled_from([1000, 500, 300]), VALUES),
    "impact_substeps": st.one_of(st.sampled_from([1, 8, 0, 65]), VALUES),
    "model": st.sampled_from(["quarter_car", "half_car", "full"]),
    "variants": st.one_of(st.lists(st.sampled_from(["passive", "ideal", "baseline", "improved", "turbo"]),
                                   min_size=0, max_size=2), VALUES),
    "vehicle": st.dictionaries(st.sampled_from(["sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_per_m",
                                                "damping_n_s_per_m", "tyre_stiffness_n_per_m", "stroke_mm",
                                                "wheelbase_m", "cg_to_front_m", "pitch_inertia_kg_m2", "mass"]),
                               VALUES, max_size=3),
    "road": st.dictionaries(st.sampled_from(["type", "class", "speed_kmh", "seed", "x_m", "height_mm", "depth_mm",
                                             "length_m", "waviness", "amplitudes", "envelope_m", "fade_in_m"]),
                            VALUES, max_size=4),
    "controller": st.dictionaries(st.sampled_from(["type", "sky_damping_n_s_per_m", "alpha", "force_weight"]),
                                  VALUES, max_size=2),
    "eha": st.dictionaries(st.sampled_from(["inertia_scale", "peak_torque_nm", "bus_voltage_v", "bogus"]),
                           VALUES, max_size=2),
    "expect": st.lists(st.fixed_dictionaries({"variant": st.sampled_from(["passive", "improved"]),
                                              "metric": st.sampled_from(["body_accel_rms", "comfort_label",
                                                                         "motor_torque_rms_nm", "nope"]),
                                              "max": NUMBERS}), max_size=1),
}
DOCUMENTS = st.fixed_dictionaries({"name": st.just("p")}, optional=FIELDS)
SETS = st.lists(st.tuples(st.sampled_from(["duration_s", "road.seed", "road.speed_kmh", "vehicle.sprung_mass_kg",
                                           "eha.inertia_scale", "log_hz", "physics_dt_s", "road.class"]),
                          st.one_of(NUMBERS.map(repr), st.sampled_from([".nan", ".inf", "true", "abc", "[1, 2]",
                                                                         "{a: 1}", "", "1e3"]))), max_size=2)


def _non_finite(x) -> bool:
    if isinstance(x, float):
        return not math.isfinite(x)
    if isinstance(x, dict):
        return any(_non_finite(v) for v in x.values())
    if isinstance(x, list):
        return any(_non_finite(v) for v in x)
    return False


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)  # an exception escaping here is a traceback: the test fails on it
    return code, err.getvalue()


@settings(max_examples=250, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(doc=DOCUMENTS, sets=SETS)
def test_any_scenario_document_ends_in_a_defined_way(doc, sets):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "p.yaml"
        path.write_text(yaml.safe_dump(doc, allow_unicode=True))
        out = Path(d) / "o.json"
        argv = ["run", str(path), "--json", str(out)]
        for key, value in sets:
            argv += ["--set", f"{key}={value}"]
        argv += ["--duration", "0.02"]  # keep every run that starts short
        code, err = _run(argv)
        assert code in (0, 1, 2), (code, err)
        assert "Traceback" not in err
        if code == 2:
            assert not out.exists() and len(err.strip().splitlines()) == 1, err
        non_finite = _non_finite(doc) or any(v in (".nan", ".inf", "nan", "inf", "-inf") for _, v in sets)
        if non_finite and code != 2:
            # a non-finite value may only pass where it was overridden or never read (e.g. duration_s)
            data = json.loads(out.read_text())
            assert all(v is None or math.isfinite(v) for m in data["variants"].values()
                       for v in m["metrics"].values() if isinstance(v, float) or v is None)
            resolved = data["scenario"]
            assert not _non_finite(resolved), resolved


SWEEP_AXES = st.dictionaries(
    st.sampled_from(["eha.inertia_scale", "eha.peak_torque_nm", "road.seed", "road.class", "vehicle.mass"]),
    st.one_of(st.lists(VALUES, min_size=0, max_size=3),
              st.fixed_dictionaries({"linspace": st.tuples(NUMBERS, NUMBERS, st.integers(-1, 10 ** 9))}),
              st.fixed_dictionaries({"range": st.tuples(NUMBERS, NUMBERS)}), VALUES),
    max_size=2)
SAMPLES = st.one_of(st.just("grid"), st.fixed_dictionaries({"random": st.integers(-1, 10 ** 10), "seed": NUMBERS}),
                    st.fixed_dictionaries({"lhs": st.integers(-1, 10 ** 10)}), VALUES)


@settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(axes=SWEEP_AXES, sample=SAMPLES, fixed=st.dictionaries(st.sampled_from(["duration_s", "road.seed"]), VALUES,
                                                             max_size=1))
def test_any_sweep_file_is_refused_in_one_line_or_expands_to_finite_cases(axes, sample, fixed):
    from suspension.sweep import MAX_CASES, SweepError, expand_cases, load_sweep

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "s.yaml"
        path.write_text(yaml.safe_dump({"base": str(ROADS / "iso8608_c_72kmh.yaml"), "variants": ["baseline"],
                                        "set": fixed, "axes": axes, "sample": sample}))
        try:
            spec, _ = load_sweep(path)
        except SweepError as exc:
            assert "\n" not in str(exc)
            return
        cases = expand_cases(spec)
        assert 1 <= len(cases) <= MAX_CASES
        assert not any(_non_finite(list(c.values())) for c in cases)
