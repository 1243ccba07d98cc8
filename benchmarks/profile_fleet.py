"""Where a fleet's step goes: ``python -m benchmarks.profile_fleet [--cars N] [--physics-dt S]``.

A sampling profiler cannot see inside one compiled function, so this removes one part of the
per-step work at a time from a copy of ``suspension/step.py`` (compiled the same way, not cached)
and times ``run_fleet`` on the same fleet of EHA quarter cars (a 1 kHz log, as the runs use): the
difference is that part's cost. MuJoCo's share is the time its two calls take alone. Prints µs per
car-step, and the number of numba's reference-count increments left in the compiled loop (0
expected), and writes nothing else. The parts interact (a removed tyre lets the car fall onto its
stops), so the shares are estimates; the rows are each measured on the whole remaining loop.
"""

from __future__ import annotations

import argparse
import time
import types
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).resolve().parent.parent / "suspension" / "step.py"
MUJOCO = [("            mj_check_pos(m_ptr, d_ptr)\n            mj_check_vel(m_ptr, d_ptr)\n", "            pass\n"),
          ("            mj_fwd_velocity(m_ptr, d_ptr)\n", "            pass\n"),
          ("            mj_step1(m_ptr, d_ptr)\n", "            pass\n"), ("        mj_step2(m_ptr, d_ptr)\n", "")]
EHA = [("        step_ehas(ehas)\n", "")]
# the struts' inputs written into the EHAs' lanes and their forces read back (the lanes' phases)
LANE_IO = [("            strut_inputs(qpos, qvel, qacc, car, cs, ehas)\n", ""),
           ("            strut_forces(car, cs, ehas)\n", "")]
TOTALS = [("                count_step(qpos, qvel, car, cs)\n", "                pass\n")]  # both places
LOG = [("                    log_sample(qpos, qvel, car, cs, ehas, road_z, j, log[n], (j + 1) // n_log - 1, full_log)\n",
        "                    pass\n")]
CONTROLLER = [("                        cs[\"demand\"][k] = shipped_force(car, k, travel, travel_v, body_v, wheel_v, "
               "deflection)\n", "                        cs[\"demand\"][k] = 0.0\n")]
# What remains with MuJoCo's calls taken out, then each further part.
STAGES = [("the whole step", []), ("without MuJoCo's two calls", MUJOCO),
          ("  … and without the EHA, drive and bus", MUJOCO + EHA),
          ("  … and without the struts' lane inputs and forces", MUJOCO + EHA + LANE_IO),
          ("  … and without the controller", MUJOCO + EHA + LANE_IO + CONTROLLER),
          ("  … and without the per-step totals (metrics)", MUJOCO + EHA + LANE_IO + CONTROLLER + TOTALS),
          ("  … and without the log", MUJOCO + EHA + LANE_IO + CONTROLLER + TOTALS + LOG)]


def variant(name: str, replacements: list[tuple[str, str]]) -> types.ModuleType:
    text = SOURCE.read_text()
    for old, new in replacements:
        if old not in text:
            raise SystemExit(f"profile_fleet: step.py no longer has {old.strip()!r}; update the profile")
        text = text.replace(old, new)
    text = text.replace("numba.njit(cache=True,", "numba.njit(cache=False,")
    module = types.ModuleType(f"suspension._profile_{name}")
    module.__dict__.update(__name__=module.__name__, __package__="suspension")
    exec(compile(text, str(SOURCE), "exec"), module.__dict__)  # noqa: S102  (our own source)
    return module


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.profile_fleet")
    ap.add_argument("--cars", type=int, default=256)
    ap.add_argument("--physics-dt", type=float, default=2e-4)
    ap.add_argument("--seconds", type=float, default=1.0, help="simulated seconds timed per stage")
    args = ap.parse_args(argv)
    import mujoco

    from suspension import engine
    from suspension import scenario as sc
    from suspension.eha import preset
    from suspension.metrics import END_STOP_FRACTION
    from suspension.sim import DIVERGED_TRAVEL_FACTOR, Variant, car_setup
    from suspension.vehicle import Fleet

    spec, _ = sc.load("iso8608_c_72kmh", [f"physics_dt_s={args.physics_dt}"])
    cfg = sc.build_config(spec)
    n, dt = args.cars, args.physics_dt
    variants = [Variant(f"v{k}", "eha", preset("baseline", inertia_scale=1.0 - 0.5 * k / max(n - 1, 1)))
                for k in range(n)]
    fleet = Fleet("quarter_car", [cfg.vehicle] * n, timestep=dt, strut_damping=[False] * n, impact_substeps=8)
    steps = int(round(args.seconds / dt))
    n_log = int(round(1e-3 / dt))
    z, v = cfg.road.sample(np.arange(steps + 10) * dt, cfg.speed_m_s)
    road_z, road_v = z[None, :], v[None, :]  # one road row, under every car
    print(f"{n} EHA quarter cars, physics step {dt:g} s, {args.seconds:g} s timed per stage")
    for k, (label, replacements) in enumerate(STAGES):
        functions = variant(str(k), replacements)
        mujoco.mj_resetData(fleet.model, fleet.data)
        run = engine.FleetRun(functions, fleet, [car_setup(cfg, x) for x in variants], road_rows=[[0]] * n, n_log=n_log,
                              chunk_samples=steps // n_log + 10, full_log=False,
                              travel_bound_factor=DIVERGED_TRAVEL_FACTOR * 1e3, travel_bound_margin_m=0.0,
                              end_stop_fraction=END_STOP_FRACTION)
        run.run(road_z[:, :10].copy(), road_v[:, :10].copy(), 0, 10)  # compiles; not timed
        t0 = time.perf_counter()
        run.run(road_z[:, 10:].copy(), road_v[:, 10:].copy(), 10, steps)
        wall = time.perf_counter() - t0
        print(f"  {label:50s} {wall / (steps * n) * 1e6:6.3f} µs per car-step")
        if not replacements:
            # numba's reference counting of arrays, an atomic operation each, once cost 13 % of the
            # step; the loop borrows its arrays (step.borrowed), so the compiled loop should have none.
            ir = functions.run_fleet.inspect_llvm(functions.run_fleet.signatures[0])
            print(f"  {'  (reference-count increments in the compiled loop)':50s} {ir.count('@NRT_incref('):6d}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
