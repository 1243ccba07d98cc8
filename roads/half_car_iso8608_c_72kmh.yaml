# Half car (heave + pitch, two heavy corners, 3.8 m wheelbase) on a class C road at 72 km/h.
name: half-car-iso8608-c-72kmh
model: half_car
duration_s: 60
road: {type: iso8608, class: C, speed_kmh: 72, seed: 1}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
expect:
  - {variant: improved, metric: body_accel_rms, below_variant: baseline, by_pct: 3}
