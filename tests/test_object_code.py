"""The route around numba's set-up that benchmarks/object_code.py measures holds: machine code that
numba compiled, linked by llvmlite alone in a fresh process, gives the JIT's numbers to the bit."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_object_code_loads_without_numba_and_equals_the_jit():
    sys.path.insert(0, str(ROOT))
    from benchmarks import object_code

    result = object_code.measure()
    assert result["numba_imported"] is False
    assert result["equal_to_jit"] is True
    assert result["object_bytes"] > 0
