"""Warm Dask workers for sweeps: ``dask worker SCHEDULER --preload suspension.worker``.

A worker's first batch would otherwise pay for importing MuJoCo and the rest and linking the
compiled step's machine code (``machine_code``; on a machine that has not built it yet, numba's
import and compile too), once per worker process. With this preload the worker does all of it as
it starts, before it takes a task: a 10 ms run of the default scenario's baseline EHA car (another
model's step links in milliseconds at its first batch). ``LocalCluster(preload=["suspension.worker"])``
does the same.
"""

from __future__ import annotations

import time


def warm() -> float:
    """Import the simulation and load its compiled step; returns the wall time it took (s)."""
    t0 = time.perf_counter()
    from . import scenario as sc
    from .sim import simulate

    spec = sc.load_spec("iso8608_c_72kmh", ["duration_s=0.01"])
    simulate(sc.build_config(spec), sc.build_variant(spec, "baseline"))
    return time.perf_counter() - t0


def dask_setup(worker) -> None:  # noqa: ARG001  (Dask's preload hook; the worker needs nothing of it)
    """Called by Dask as the worker starts (``--preload suspension.worker``)."""
    warm()
