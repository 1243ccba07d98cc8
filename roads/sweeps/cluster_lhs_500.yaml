# For a cluster: 500 Latin-hypercube points over inertia, torque, road class, speed and controller.
base: ../iso8608_c_72kmh.yaml
variants: [baseline]
set: {duration_s: 60}
axes:
  eha.inertia_scale: {range: [0.3, 1.0]}
  eha.peak_torque_nm: {range: [5, 30]}
  road.class: [B, C, D]
  road.speed_kmh: {range: [30, 100]}
  road.seed: [1, 2, 3, 4, 5]
  controller.type: [skyhook, hybrid, lqr]
sample: {lhs: 500, seed: 0}
