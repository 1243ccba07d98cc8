# Throughput: 256 EHA quarter cars × 20 s on class C at the 1 ms multirate step (MuJoCo at 1 ms,
# the EHA at 0.2 ms inside it): an 8 × 8 grid of rotor inertia and peak torque on four road seeds.
# The cases share model, step and duration, so they run as fleets in lockstep (benchmarks/).
base: ../iso8608_c_72kmh.yaml
variants: [baseline]
set: {duration_s: 20, physics_dt_s: 1.0e-3}
axes:
  eha.inertia_scale: {linspace: [0.46, 1.0, 8]}
  eha.peak_torque_nm: {linspace: [10, 20, 8]}
  road.seed: [1, 2, 3, 4]
sample: grid
