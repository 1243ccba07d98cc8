"""Parquet files of rows (a sweep's results) and of columns (a run's traces).

pyarrow's own conversion of Python values (``pa.array``, ``pa.table``, ``Table.from_pylist``) asks
pandas whether each input is a pandas object, and so imports pandas whenever it is installed: 0.25 s
of a sweep's 1.4 s fixed cost here (``python -X importtime``). The columns a sweep and a run write
are plain (null, bool, int64, float64, string), so they are built straight from numpy buffers
(``pa.Array.from_buffers``), which needs no pandas; any other column falls back to pyarrow's own
conversion. Either way the file is the one ``Table.from_pylist`` would write (tested).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _validity(values: Sequence[Any]):
    """Arrow's validity bitmap (LSB first) of the non-None values, and the count of None."""
    import pyarrow as pa

    valid = np.fromiter((v is not None for v in values), bool, len(values))
    nulls = len(values) - int(valid.sum())
    return (pa.py_buffer(np.packbits(valid, bitorder="little")) if nulls else None), nulls


def column(values: Sequence[Any]):
    """One Arrow array of Python values, typed as ``pa.array`` types them: all None → null; bool →
    bool; int → int64; int and float → float64; str → string."""
    import pyarrow as pa

    present = [v for v in values if v is not None]
    kinds = {type(v) for v in present}
    n = len(values)
    if not kinds:
        return pa.nulls(n)
    validity, nulls = _validity(values)
    if kinds == {bool}:
        bits = np.packbits(np.fromiter((bool(v) for v in values), bool, n), bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), n, [validity, pa.py_buffer(bits)], null_count=nulls)
    if kinds == {int}:
        data = np.fromiter((0 if v is None else v for v in values), np.int64, n)
        return pa.Array.from_buffers(pa.int64(), n, [validity, pa.py_buffer(data)], null_count=nulls)
    if kinds <= {int, float}:
        data = np.fromiter((0.0 if v is None else v for v in values), np.float64, n)
        return pa.Array.from_buffers(pa.float64(), n, [validity, pa.py_buffer(data)], null_count=nulls)
    if kinds == {str}:
        encoded = [b"" if v is None else v.encode() for v in values]
        offsets = np.zeros(n + 1, np.int32)
        np.cumsum([len(b) for b in encoded], out=offsets[1:])
        return pa.Array.from_buffers(pa.string(), n, [validity, pa.py_buffer(offsets),
                                                      pa.py_buffer(b"".join(encoded))], null_count=nulls)
    return pa.array(list(values))  # anything else: pyarrow's own conversion


def write_rows(out: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Rows (dicts) as one Parquet file, written atomically (a temporary file, then a rename); the
    columns are the union of the rows' keys in order of first appearance, a row without a key holds
    null there."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    keys: dict[str, None] = {}
    for r in rows:
        keys.update(dict.fromkeys(r))
    tmp = out.with_name(f".{out.name}.tmp")
    pq.write_table(pa.Table.from_arrays([column([r.get(k) for r in rows]) for k in keys], names=list(keys)), tmp)
    os.replace(tmp, out)


def _numeric(values: np.ndarray):
    import pyarrow as pa

    if values.ndim == 1 and values.dtype in (np.float64, np.int64):
        data = np.ascontiguousarray(values)
        return pa.Array.from_buffers(pa.from_numpy_dtype(data.dtype), len(data), [None, pa.py_buffer(data)])
    return pa.array(values)  # anything else: pyarrow's own conversion


def write_columns(out: Path, columns: Mapping[str, np.ndarray]) -> None:
    """Equal-length 1-D arrays as one Parquet file at ``out``, a column each."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.Table.from_arrays([_numeric(np.asarray(v)) for v in columns.values()], names=list(columns)), out)
