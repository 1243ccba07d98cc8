"""The compiled step's entry points as machine code that a process links without importing numba.

Why: numba's import and its one-time set-up cost every command 0.3–0.8 s before it will load a
single function from its cache (docs/performance.md, "Where the fixed cost goes"); for a sweep of
short cases that is most of its fixed cost. Here, the first call of an entry point with argument
types this machine has not seen compiles, with numba, a C-ABI wrapper (``numba.cfunc``) around the
entry's compiled function, and writes the wrapper's machine code (the entry and everything it
calls) as an object file. Every later call, in this process or any other, links that file with
llvmlite's ORC JIT (``llvmlite.binding.JITLibraryBuilder``) and calls it through ctypes, which
releases the GIL as numba's ``nogil`` did. It is numba's own code for the same source and types:
the equality tests run on it (``engine.compiled()``).

The wrapper takes one int64 vector: per array its address, shape and strides (bytes); per record its
address; per C function its address; per integer or bool its value. The files are kept under
``cache_dir()``, named by the entry, the argument types, the step's sources, numba's and llvmlite's
versions, and the CPU (name and features). Where an object cannot be built or linked, the entry
falls back to numba's JIT for those types, with a one-line note on stderr.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import hashlib
import importlib.util
import json
import os
import sys
import threading
from pathlib import Path

import numpy as np

ENTRIES = ("run_fleet", "comfort_channels", "comfort_block", "biquad_cascade", "bench_run")
# The C math library's functions that compiled code may call (LLVM lowers its intrinsics to them).
LIBM = ("sqrt", "exp", "expm1", "log", "log1p", "log2", "log10", "pow", "sin", "cos", "tan", "asin", "acos", "atan",
        "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "hypot", "fmod", "cbrt", "exp2", "erf", "erfc",
        "lgamma", "tgamma", "round", "trunc", "floor", "ceil", "nextafter")
# numba's helpers for the same error path and for freeing arrays that own memory (views of the
# caller's arrays own none). The step raises no exception and allocates nothing, so none is reached;
# if one were, the process stops with a message (``_unreachable``) rather than go on.
UNREACHABLE = ("numba_gil_ensure", "numba_gil_release", "NRT_MemInfo_call_dtor", "NRT_Free", "numba_unpickle",
               "numba_do_raise", "numba_runtime_build_excinfo_struct")
SOURCES = ("step.py", "signals.py", "records.py")  # what the compiled code is made of
FORMAT = "2"  # of the files: a line of JSON (the entry's symbol, the external symbols), then the object


class NotLinkable(Exception):
    """An argument or object file that the machine-code route cannot take."""


def cache_dir() -> Path:
    """``SUSPENSION_CACHE_DIR``, else ``NUMBA_CACHE_DIR``/suspension, else the package's
    ``__pycache__/machine_code`` where it is writable, else ``~/.cache/suspension/machine_code``."""
    for variable, sub in (("SUSPENSION_CACHE_DIR", ""), ("NUMBA_CACHE_DIR", "suspension")):
        if os.environ.get(variable):
            return Path(os.environ[variable]) / sub
    beside = Path(__file__).resolve().parent / "__pycache__" / "machine_code"
    try:
        beside.mkdir(parents=True, exist_ok=True)
        if os.access(beside, os.W_OK):
            return beside
    except OSError:
        pass
    return Path.home() / ".cache" / "suspension" / "machine_code"


@functools.lru_cache(maxsize=1)
def _llvm():
    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    return llvm


@functools.lru_cache(maxsize=1)
def fingerprint() -> str:
    """What the machine code depends on besides its argument types: the step's sources, numba's and
    llvmlite's versions (their version files, read without importing numba) and the host CPU."""
    llvm = _llvm()
    digest = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in SOURCES:
        digest.update((here / name).read_bytes())
    for package in ("numba", "llvmlite"):
        spec = importlib.util.find_spec(package)
        if spec is None or spec.origin is None:
            raise NotLinkable(f"{package} is not installed")
        digest.update((Path(spec.origin).parent / "_version.py").read_bytes())
    digest.update(f"{sys.version_info[:2]}|{llvm.get_process_triple()}|{llvm.get_host_cpu_name()}|"
                  f"{llvm.get_host_cpu_features().flatten()}".encode())
    return digest.hexdigest()[:20]


def _layout(a: np.ndarray) -> str:
    return "C" if a.flags.c_contiguous else ("F" if a.flags.f_contiguous else "A")


@functools.lru_cache(maxsize=None)
def _dtype_key(dtype: np.dtype, aligned_struct: bool) -> str:
    """A dtype as ``arg_key`` names it, once per dtype: the ``repr`` of a car's or an EHA block's
    record type takes 0.2–0.7 ms, and every call of an entry names several. (Equal dtypes can differ
    in ``isalignedstruct``, which numba's record type reads: it is part of the cache's key.)"""
    return f"{dtype!r}|{dtype.itemsize}"


def arg_key(x) -> str:
    """The argument's type as numba would type it, as a string (no numba needed)."""
    if isinstance(x, np.ndarray):
        dtype = _dtype_key(x.dtype, x.dtype.isalignedstruct)
        return f"array|{dtype}|{x.ndim}|{_layout(x)}|{x.flags.writeable}|{x.flags.aligned}"
    if isinstance(x, np.void):
        return f"record|{_dtype_key(x.dtype, x.dtype.isalignedstruct)}"
    if isinstance(x, (bool, np.bool_)):
        return "bool"
    if isinstance(x, int):
        return "int64"
    if isinstance(x, np.integer):
        return f"int|{x.dtype}"
    if isinstance(x, ctypes._CFuncPtr):
        return f"cfunc|{x._restype_}|{x._argtypes_}"
    raise NotLinkable(f"an argument of type {type(x).__name__}")


def slots(args) -> np.ndarray:
    """The int64 vector the wrapper reads (``arg_key``'s kinds, in order)."""
    out: list[int] = []
    for x in args:
        if isinstance(x, np.ndarray):
            out.append(x.ctypes.data)
            out += x.shape
            out += x.strides
        elif isinstance(x, np.void):
            out.append(x.__array_interface__["data"][0])
        elif isinstance(x, ctypes._CFuncPtr):
            out.append(ctypes.cast(x, ctypes.c_void_p).value)
        else:
            out.append(int(x))
    return np.array(out, np.int64)


def _unreachable() -> None:
    sys.stderr.write("suspension: the compiled step raised an exception or freed memory inside its machine code, "
                     "which it never does; run with SUSPENSION_MACHINE_CODE=0 (numba's JIT, which reports the "
                     "exception) and report it\n")
    sys.stderr.flush()
    os.abort()


class _Linker:
    """One ORC JIT for the process; each object file linked into a library of its own."""

    def __init__(self) -> None:
        llvm = _llvm()
        self._jit = llvm.create_lljit_compiler()
        self._trackers: list = []  # the linked code lives as long as these
        self._libm, self._api = ctypes.CDLL(ctypes.util.find_library("m")), ctypes.pythonapi
        self._unreachable = ctypes.CFUNCTYPE(None)(_unreachable)  # held: its address is in the code

    def address(self, symbol: str, data: bool) -> int:
        """Where an external ``symbol`` of the compiled code is in this process: the C math library's
        function, Python's C API (a function, or ``data``: an object such as ``PyExc_SystemError``),
        or, for numba's runtime helpers, ``_unreachable``."""
        if symbol in UNREACHABLE:
            return ctypes.cast(self._unreachable, ctypes.c_void_p).value
        if symbol.startswith(("Py", "_Py")):
            try:
                if data:
                    return ctypes.addressof(ctypes.c_void_p.in_dll(self._api, symbol))
                return ctypes.cast(getattr(self._api, symbol), ctypes.c_void_p).value
            except (AttributeError, ValueError):
                pass
        elif not data and hasattr(self._libm, symbol):
            return ctypes.cast(getattr(self._libm, symbol), ctypes.c_void_p).value
        raise NotLinkable(f"the compiled code needs {symbol}, which this process does not resolve")

    def link(self, image: bytes, entry: str, name: str, functions: list[str], data: list[str]):
        """The C function ``entry`` of the object file ``image``, as ``int64 entry(int64 *slots)``;
        ``functions``, ``data``: the external symbols the object names (the math library's besides)."""
        builder = _llvm().JITLibraryBuilder().add_object_img(image)
        # LLVM lowers its math intrinsics to the math library's functions, which the IR's list lacks
        lowered = {symbol for symbol in LIBM if hasattr(self._libm, symbol)}
        for symbol, is_data in [(symbol, False) for symbol in lowered.union(functions)] + [(s, True) for s in data]:
            builder.import_symbol(symbol, self.address(symbol, is_data))
        builder.export_symbol(entry)
        try:
            tracker = builder.link(self._jit, name)
        except RuntimeError as exc:
            raise NotLinkable(str(exc).splitlines()[0] if str(exc) else "link failed") from None
        self._trackers.append(tracker)
        return ctypes.CFUNCTYPE(ctypes.c_int64, ctypes.c_void_p)(tracker[entry])


def build(jit_function, args, path: Path) -> None:
    """Compile the C-ABI wrapper of ``jit_function`` for ``args``' types with numba and write its
    machine code to ``path`` (atomically), after a line of JSON: the wrapper's symbol and the external
    symbols it names."""
    import numba

    llvm = _llvm()
    argtypes = tuple(numba.typeof(x) for x in args)
    jit_function.compile(argtypes)
    returns = jit_function.overloads[argtypes].signature.return_type
    wrapper = numba.cfunc(numba.types.int64(numba.types.CPointer(numba.types.int64)),
                          error_model="numpy")(_wrapper_source(jit_function, argtypes, returns))
    module = llvm.parse_assembly(wrapper.inspect_llvm())
    machine = llvm.Target.from_triple(llvm.get_process_triple()).create_target_machine(
        cpu=llvm.get_host_cpu_name(), features=llvm.get_host_cpu_features().flatten(), opt=3, reloc="pic",
        codemodel="small")
    # the external symbols the linker must resolve (LLVM's own intrinsics are not symbols)
    header = {"entry": wrapper.native_name,
              "functions": sorted(f.name for f in module.functions if f.is_declaration and not f.name.startswith("llvm.")),
              "data": sorted(g.name for g in module.global_variables if g.is_declaration)}
    path.parent.mkdir(parents=True, exist_ok=True)
    image = machine.emit_object(module)
    part = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.part")
    part.write_bytes(json.dumps(header).encode() + b"\n" + image)
    os.replace(part, path)


def _wrapper_source(jit_function, argtypes, returns):
    """``entry(slots)``: ``jit_function`` called on the arguments that ``slots`` describes."""
    from numba import carray, types

    from . import _machine_intrinsics as make

    namespace = {"target": jit_function, "carray": carray}
    params, at = [], 0
    for k, t in enumerate(argtypes):
        if isinstance(t, types.Array):
            namespace[f"make{k}"] = make.array(t)
            shape = "".join(f"s[{at + 1 + d}], " for d in range(t.ndim))
            strides = "".join(f"s[{at + 1 + t.ndim + d}], " for d in range(t.ndim))
            params.append(f"make{k}(s[{at}], ({shape}), ({strides}))")
            at += 1 + 2 * t.ndim
        elif isinstance(t, (types.Record, types.ExternalFunctionPointer)):
            namespace[f"make{k}"] = make.pointer(t)
            params.append(f"make{k}(s[{at}])")
            at += 1
        elif isinstance(t, types.Boolean):
            params.append(f"s[{at}] != 0")
            at += 1
        elif isinstance(t, types.Integer):
            namespace[f"int{k}"] = t
            params.append(f"int{k}(s[{at}])")
            at += 1
        else:
            raise NotLinkable(f"an argument typed {t}")
    call = f"target({', '.join(params)})"
    body = f"    return {call}\n" if isinstance(returns, types.Integer) else f"    {call}\n    return 0\n"
    source = f"def entry(slots):\n    s = carray(slots, ({at},))\n{body}"
    exec(compile(source, f"<machine_code wrapper of {jit_function.__name__}>", "exec"), namespace)
    return namespace["entry"]


_UNRESOLVED = object()


class MachineCode:
    """``step`` compiled: ``ENTRIES`` through linked machine code, anything else (and any entry's
    types that cannot take that route) through numba's JIT, imported only then."""

    def __init__(self, jit_step) -> None:
        """``jit_step``: a callable returning the numba-compiled ``step`` module (imported lazily)."""
        self._jit_step = jit_step
        self._functions: dict[tuple[str, tuple[str, ...]], object] = {}
        self._lock = threading.Lock()
        self._linker: _Linker | None = None
        for name in ENTRIES:
            setattr(self, name, self._entry(name))

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self._jit_step(), name)

    def linked(self) -> list[tuple[str, tuple[str, ...]]]:
        """The (entry, argument types) whose machine code this process has linked."""
        return [key for key, function in self._functions.items() if function is not None]

    def _entry(self, name: str):
        def call(*args):
            try:
                key = (name, tuple(arg_key(x) for x in args))
            except NotLinkable:
                return getattr(self._jit_step(), name)(*args)
            function = self._functions.get(key, _UNRESOLVED)
            if function is _UNRESOLVED:
                function = self._resolve(key, args)
            if function is None:
                return getattr(self._jit_step(), name)(*args)
            vector = slots(args)  # held until the call returns
            return function(vector.ctypes.data)

        call.__name__ = call.__qualname__ = name
        call.__doc__ = f"``step.{name}``, as machine code linked without numba (``machine_code``)."
        return call

    def _resolve(self, key, args):
        """Link the entry's object file for these types, built first if this machine has none; None
        (numba's JIT from now on) if it cannot be built or linked."""
        name, types_ = key
        with self._lock:
            if key in self._functions:
                return self._functions[key]
            function = None
            try:
                digest = hashlib.sha256("\n".join((FORMAT, fingerprint()) + types_).encode()).hexdigest()[:24]
                path = cache_dir() / f"{name}-{digest}.o"
                if not path.is_file():
                    build(getattr(self._jit_step(), name), args, path)
                header, _, image = path.read_bytes().partition(b"\n")
                header = json.loads(header)
                if self._linker is None:
                    self._linker = _Linker()
                function = self._linker.link(image, header["entry"], f"{name}-{digest}", header["functions"],
                                             header["data"])
            except Exception as exc:  # noqa: BLE001 — whatever stops the build or the link, the JIT runs it, and says so
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                print(f"suspension: step.{name} runs through numba's JIT here ({reason})", file=sys.stderr)
            self._functions[key] = function
            return function
