# The paper's grid on the class B road at 72 km/h, three seeds, 20 s each.
base: ../iso8608_b_72kmh.yaml
variants: [baseline]
set: {duration_s: 20}
axes:
  eha.inertia_scale: [1.0, 0.7, 0.46]
  eha.peak_torque_nm: {linspace: [10, 20, 3]}
  road.seed: [1, 2, 3]
sample: grid
