# Full car (heave + pitch + roll, four heavy corners, 3.8 m wheelbase, 2.0 m track) on a class C
# road at 72 km/h; the left and right tracks are coherent (road.left_right, coherence_length_m).
name: full-car-iso8608-c-72kmh
model: full_car
duration_s: 60
road: {type: iso8608, class: C, speed_kmh: 72, seed: 1, left_right: coherent, coherence_length_m: 5.0}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
expect:
  - {variant: improved, metric: body_accel_rms, below_variant: baseline, by_pct: 3}
  - {variant: improved, metric: seat_accel_wk_rms, below_variant: passive, by_pct: 3}
