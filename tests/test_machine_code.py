"""The compiled step's entry points as machine code linked without numba (``machine_code``): a
process that has the object files never imports numba, and its numbers are the JIT's to the bit.
(Every test that compares the compiled engine with the interpreted one runs the machine code.)"""

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent

RUN = """
import json, sys
from suspension import scenario as sc
from suspension.sim import simulate
spec = sc.load_spec("iso8608_c_72kmh", ["duration_s=0.5"])
result = simulate(sc.build_config(spec), sc.build_variant(spec, "improved"))
print(json.dumps({"numba": "numba" in sys.modules, "engine": result.info["engine"],
                  "metrics": {k: v for k, v in result.metrics.items() if isinstance(v, float)}}))
"""


def _run(machine_code: str) -> dict:
    env = {**os.environ, "SUSPENSION_MACHINE_CODE": machine_code}
    out = subprocess.run([sys.executable, "-c", RUN], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "runs through numba's JIT" not in out.stderr  # no entry fell back
    return json.loads(out.stdout)


def test_a_process_with_the_object_files_never_imports_numba_and_gives_the_jits_numbers():
    pytest.importorskip("numba")
    _run("1")  # builds the object files if this machine has none yet
    linked, jit = _run("1"), _run("0")
    assert linked["numba"] is False and jit["numba"] is True
    assert linked["engine"] == jit["engine"] == "compiled"
    assert len(linked["metrics"]) > 20
    assert linked["metrics"] == jit["metrics"]  # every metric, to the bit


def test_arguments_the_route_cannot_take_go_to_the_jit():
    from suspension.machine_code import MachineCode, NotLinkable, arg_key

    with pytest.raises(NotLinkable):
        arg_key(0.5)  # a float: the slots hold integers and addresses
    calls = []
    jit = SimpleNamespace(biquad_cascade=lambda *args: calls.append(args) or "jit", anything_else="through the JIT")
    code = MachineCode(lambda: jit)
    assert code.biquad_cascade(np.zeros((1, 6)), [0.5], np.zeros((1, 2)), np.zeros(1)) == "jit"  # a list
    assert len(calls) == 1
    assert code.anything_else == "through the JIT"  # what is not an entry point is the JIT's


def test_the_slots_describe_each_argument_as_the_wrapper_reads_it():
    import ctypes

    from suspension.machine_code import arg_key, slots

    a = np.zeros((3, 4))
    strided = a[:, 1]
    records = np.zeros(2, [("x", float), ("n", np.int64)])
    function = ctypes.CFUNCTYPE(None, ctypes.c_void_p)(4096)
    vector = slots([a, strided, records[1], function, True, 7])
    assert list(vector) == [a.ctypes.data, 3, 4, 32, 8, a.ctypes.data + 8, 3, 32, records.ctypes.data + 16, 4096, 1, 7]
    assert arg_key(strided).split("|")[4] == "A" and arg_key(a).split("|")[4] == "C"
    assert arg_key(True) == "bool" and arg_key(7) == "int64" and arg_key(np.int32(7)) == "int|int32"
