"""Where a local sweep's wall goes, thread by thread: ``python -m benchmarks.sweep_timeline
[--physics-dt S] [--duration S] [--batch-size N] [--runs K]``.

Runs ``throughput_256`` in this process (``sweep.run_sweep`` on local threads, a warm-up first)
and times each compiled chunk of each fleet (``engine.FleetRun.run``) with the thread that ran it.
Prints per run: the sweep's wall, when each thread stepped first and last (s after the sweep's
start), its chunks and the time it spent in them, and how far apart the threads' last chunks
ended: the time a core idled at the end. Writes nothing else.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time
from pathlib import Path

SWEEP = Path(__file__).resolve().parent.parent / "roads" / "sweeps" / "throughput_256.yaml"


def timeline(physics_dt: float, duration: float, batch_size: int | None, out: Path, workers: int | None = None) -> dict:
    """One sweep's wall and each thread's (first, last, chunks, busy) in s from its start; ``workers``
    threads (default: every core)."""
    from suspension import engine, sweep

    chunks: list[tuple[str, float, float]] = []
    run = engine.FleetRun.run

    def timed(self, *args):
        t = time.perf_counter()
        try:
            return run(self, *args)
        finally:
            chunks.append((threading.current_thread().name, t, time.perf_counter()))

    engine.FleetRun.run = timed
    try:
        t0 = time.perf_counter()
        sweep.run_sweep(SWEEP, out, sets=[f"physics_dt_s={physics_dt}", f"duration_s={duration}"], fresh=True,
                        progress=False, log=lambda *_: None, batch_size=batch_size, workers=workers)
        wall = time.perf_counter() - t0
    finally:
        engine.FleetRun.run = run
    threads: dict[str, list[tuple[float, float]]] = {}
    for name, a, b in chunks:
        threads.setdefault(name, []).append((a - t0, b - t0))
    return {"wall_s": wall, "threads": {name: {"first_s": v[0][0], "last_s": v[-1][1], "chunks": len(v),
                                               "busy_s": sum(b - a for a, b in v)} for name, v in threads.items()}}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sweep_timeline", description=__doc__.splitlines()[0])
    ap.add_argument("--physics-dt", type=float, default=2e-4, help="the cases' physics step, s (default 2e-4)")
    ap.add_argument("--duration", type=float, default=20.0, help="the cases' duration, s (default 20)")
    ap.add_argument("--batch-size", type=int, default=None, help="cars per fleet (default: the sweep's)")
    ap.add_argument("--runs", type=int, default=3, help="sweeps to time (default 3)")
    args = ap.parse_args(argv)
    from suspension import sweep

    idle = []
    with tempfile.TemporaryDirectory() as d:
        sweep.run_sweep(SWEEP, Path(d) / "warm.parquet", sets=["duration_s=0.05"], fresh=True, progress=False,
                        log=lambda *_: None)
        for k in range(args.runs):
            t = timeline(args.physics_dt, args.duration, args.batch_size, Path(d) / f"run{k}.parquet")
            lasts = [th["last_s"] for th in t["threads"].values()]
            idle.append(max(lasts) - min(lasts))
            print(f"run {k + 1}: sweep {t['wall_s']:.2f} s; the threads' last chunks {idle[-1]:.2f} s apart")
            for name, th in sorted(t["threads"].items()):
                print(f"  {name}: first {th['first_s']:.2f} s, last {th['last_s']:.2f} s, {th['chunks']} chunks, "
                      f"busy {th['busy_s']:.2f} s")
    print(f"the threads' last chunks apart, median of {args.runs}: {statistics.median(idle):.2f} s")


if __name__ == "__main__":
    main()
