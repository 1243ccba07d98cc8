# The default scenario: a heavy-vehicle corner on an ISO 8608 class C road at 72 km/h.
name: iso8608-c-72kmh
model: quarter_car
duration_s: 60
vehicle:
  sprung_mass_kg: 2000
  unsprung_mass_kg: 300
  spring_stiffness_n_per_m: 1.55e5
  damping_n_s_per_m: 8.8e3
  tyre_stiffness_n_per_m: 1.0e6
  tyre_damping_n_s_per_m: 0
road:
  type: iso8608
  class: C
  speed_kmh: 72
  seed: 1
controller:
  type: skyhook
  sky_damping_n_s_per_m: 2.0e4
eha: {}
variants: [passive, ideal, baseline, improved]
expect:
  - {variant: improved, metric: body_accel_rms, max: 1.2}
  - {variant: improved, metric: body_accel_rms, below_variant: baseline, by_pct: 5}
  - {variant: ideal, metric: body_accel_rms, below_variant: passive, by_pct: 15}
