"""``python -m benchmarks.object_code``: what loading compiled code without numba would cost a command.

A sweep's fixed cost is mostly numba's own import and set-up (docs/performance.md, "Where the
fixed cost goes"), paid before numba will load a single cached function. This probe measures the
route around it: numba compiles a function once (a C-ABI ``numba.cfunc`` over the named records'
kind of array, with the options and the C math functions the step uses), its machine code is
written as an object file, and a fresh process that imports only numpy, ctypes and llvmlite links
that file with llvmlite's ORC JIT (``JITLibraryBuilder``) and calls it through ctypes, which
releases the GIL. The probe's function is not the step: it shows the route and its cost, and that
the loaded code gives the JIT's numbers to the bit.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RECORD = np.dtype([("mass", np.float64), ("gains", np.float64, (4,)), ("corners", np.int64)], align=True)
# The C math library's functions the step calls (``exp``, ``tanh``, ``sin``, ``cos``), resolved by
# the loader; the cfunc's error path also names these of Python's C API and numba's helpers.
LIBM = ("exp", "tanh", "sin", "cos")
PYTHON_API = ("PyErr_Clear", "PyErr_SetNone", "PyErr_SetString", "PyErr_WriteUnraisable", "PyUnicode_FromString",
              "Py_DecRef")
PYTHON_DATA = ("PyExc_StopIteration", "PyExc_SystemError")


def sample_records(n: int = 64) -> np.ndarray:
    cars = np.zeros(n, RECORD)
    cars["mass"] = np.linspace(250.0, 500.0, n)
    cars["gains"] = np.linspace(0.1, 2.0, 4 * n).reshape(n, 4)
    cars["corners"] = np.arange(n) % 4 + 1
    return cars


def emit(folder: Path) -> dict:
    """Compile the probe with numba, write its object file, entry name and the JIT's results."""
    import llvmlite.binding as llvm
    import numba
    from numba import carray, types

    record = numba.from_dtype(RECORD)

    @numba.njit(inline="always", error_model="numpy")
    def per_car(cars, out):
        for i in range(cars.shape[0]):
            s = 0.0
            for k in range(4):
                s += cars[i]["gains"][k] * cars[i]["mass"] / cars[i]["corners"]
            out[i] = np.sqrt(s) + np.exp(-1e-3 * s) + np.tanh(1e-3 * s) + np.sin(s) * np.cos(s)

    @numba.cfunc(types.int64(types.CPointer(record), types.int64, types.CPointer(types.float64)),
                 error_model="numpy")
    def per_car_c(cars_p, n, out_p):
        per_car(carray(cars_p, (n,)), carray(out_p, (n,)))
        return 0

    t0 = time.perf_counter()
    module = llvm.parse_assembly(per_car_c.inspect_llvm())
    machine = llvm.Target.from_triple(llvm.get_process_triple()).create_target_machine(
        cpu=llvm.get_host_cpu_name(), features=llvm.get_host_cpu_features().flatten(), opt=3, reloc="pic",
        codemodel="small")
    (folder / "probe.o").write_bytes(machine.emit_object(module))
    emit_s = time.perf_counter() - t0
    cars = sample_records()
    out = np.zeros(cars.shape[0])
    per_car(cars, out)
    np.save(folder / "jit.npy", out)
    (folder / "entry.txt").write_text(per_car_c.native_name)
    return {"emit_s": emit_s, "object_bytes": (folder / "probe.o").stat().st_size}


def load_and_call(folder: Path) -> dict:
    """In this process, without numba: link the object with llvmlite's ORC JIT and call it."""
    import ctypes
    import ctypes.util

    t0 = time.perf_counter()
    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    libm, libc, api = ctypes.CDLL(ctypes.util.find_library("m")), ctypes.CDLL(None), ctypes.pythonapi
    entry = (folder / "entry.txt").read_text()
    builder = llvm.JITLibraryBuilder().add_object_img((folder / "probe.o").read_bytes())
    for name in LIBM:
        builder.import_symbol(name, ctypes.cast(getattr(libm, name), ctypes.c_void_p).value)
    for name in PYTHON_API:
        builder.import_symbol(name, ctypes.cast(getattr(api, name), ctypes.c_void_p).value)
    for name in PYTHON_DATA:
        builder.import_symbol(name, ctypes.addressof(ctypes.c_void_p.in_dll(api, name)))
    builder.import_symbol("numba_gil_ensure", ctypes.cast(api.PyGILState_Ensure, ctypes.c_void_p).value)
    builder.import_symbol("numba_gil_release", ctypes.cast(api.PyGILState_Release, ctypes.c_void_p).value)
    # Reached only by an array that owns its memory; the carray views here own none.
    builder.import_symbol("NRT_MemInfo_call_dtor", ctypes.cast(libc.abort, ctypes.c_void_p).value)
    builder.export_symbol(entry)
    jit = llvm.create_lljit_compiler()
    library = builder.link(jit, "probe")
    function = ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64, ctypes.c_void_p)(library[entry])
    load_s = time.perf_counter() - t0
    cars = sample_records()
    out = np.zeros(cars.shape[0])
    function(cars.ctypes.data, cars.shape[0], out.ctypes.data)
    return {"load_s": load_s, "equal_to_jit": bool(np.array_equal(out, np.load(folder / "jit.npy"))),
            "numba_imported": "numba" in sys.modules}


def measure() -> dict:
    """Emit here; load in a fresh process (timed whole, and its llvmlite import and link alone)."""
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        result = emit(folder)
        code = f"import json, sys\nfrom benchmarks.object_code import load_and_call\nfrom pathlib import Path\n" \
               f"print(json.dumps(load_and_call(Path({str(folder)!r}))))"
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent.parent)
        result["load_process_s"] = time.perf_counter() - t0
        result.update(json.loads(out.stdout))
    return result


if __name__ == "__main__":
    r = measure()
    print(f"object file {r['object_bytes']} bytes, emitted in {r['emit_s']:.3f} s; a fresh process that links and "
          f"calls it: {r['load_process_s']:.3f} s, of which llvmlite's import and the link {r['load_s']:.3f} s; "
          f"numba imported there: {r['numba_imported']}; equal to the JIT's results to the bit: {r['equal_to_jit']}")
