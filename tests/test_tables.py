"""Parquet writing (``suspension.tables``): the same file pyarrow's own conversion writes, without
importing pandas."""

import math
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from suspension.tables import column, write_columns, write_rows

ROWS = [
    {"case_id": "a1", "case_index": 0, "variant": "baseline", "eha.inertia_scale": 1.0, "body_accel_rms": 1.25,
     "status": "ok", "error": "", "flag": True, "nothing": None},
    {"case_id": "b2", "case_index": 1, "variant": "passive", "eha.inertia_scale": 2, "body_accel_rms": math.nan,
     "status": "failed", "error": "diverged — at 3 s", "flag": None, "nothing": None, "only_here": -7},
    {"case_id": "c3", "case_index": 2, "variant": "ideal", "eha.inertia_scale": 0.5, "status": "ok", "error": "",
     "flag": False, "nothing": None, "listed": [1.0, 2.0]},
]


def test_rows_written_equal_pyarrows_own_conversion(tmp_path):
    keys = list(dict.fromkeys(k for r in ROWS for k in r))
    expected = pa.Table.from_pylist([{k: r.get(k) for k in keys} for r in ROWS])
    write_rows(tmp_path / "t.parquet", ROWS)
    got = pq.read_table(tmp_path / "t.parquet")
    assert got.schema.equals(expected.schema)
    # NaN is a value, not a null, in both; compare its place apart from the rest.
    assert math.isnan(got.column("body_accel_rms")[1].as_py())
    a, b = got.to_pylist(), expected.to_pylist()
    for x in (a, b):
        x[1]["body_accel_rms"] = "nan"
    assert a == b
    assert not list(tmp_path.glob(".*.tmp"))  # the temporary file was renamed


def test_each_plain_type_and_nulls_match_pa_array():
    for values in ([True, None, False] * 5, [1, None, -(2 ** 62)], [1, 2.5, None], ["é", None, ""], [None, None],
                   ["x" * 100] * 20):
        expected = pa.array(values)
        got = column(values)
        assert got.type == expected.type and got.null_count == expected.null_count
        assert got.equals(expected), values


def test_columns_written_keep_their_dtype(tmp_path):
    cols = {"time_s": np.arange(5) * 1e-3, "count": np.arange(5, dtype=np.int64), "flag": np.array([0.0, 1.0] * 2 + [0.0])}
    write_columns(tmp_path / "c.parquet", cols)
    got = pq.read_table(tmp_path / "c.parquet")
    assert got.schema.equals(pa.table(cols).schema)
    for k, v in cols.items():
        assert np.array_equal(got.column(k).to_numpy(), v)


def test_writing_does_not_import_pandas(tmp_path):
    code = ("import sys; from pathlib import Path; from suspension.tables import write_rows, write_columns; "
            "import numpy as np; "
            f"write_rows(Path({str(tmp_path / 'r.parquet')!r}), [{{'a': 1.0, 'b': 'x', 'c': 2, 'd': True}}]); "
            f"write_columns(Path({str(tmp_path / 'c.parquet')!r}), {{'t': np.arange(3.0)}}); "
            "print('pandas' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
