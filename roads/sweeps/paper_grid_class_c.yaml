# The paper's grid (inertia 1.0 / 0.7 / 0.46 × peak torque 10 / 15 / 20 N·m) on the class C road,
# three road seeds, 20 s each: 27 cases of the EHA (the `baseline` preset with the axes applied).
base: ../iso8608_c_72kmh.yaml
variants: [baseline]
set: {duration_s: 20}
axes:
  eha.inertia_scale: [1.0, 0.7, 0.46]
  eha.peak_torque_nm: {linspace: [10, 20, 3]}
  road.seed: [1, 2, 3]
sample: grid
