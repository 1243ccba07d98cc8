# Full car through a 50 mm pothole under its left wheels only, on a class B road at 40 km/h: the
# one-sided hit rolls the body. A front anti-roll bar couples the front wheels.
name: full-car-pothole-left-40kmh
model: full_car
duration_s: 8
vehicle: {front_anti_roll_n_m_per_rad: 1.0e+5}
road:
  type: iso8608
  class: B
  speed_kmh: 40
  seed: 2
  envelope_m: 0.2
  events: [{type: pothole, x_m: 30, depth_mm: 50, length_m: 0.6, side: left}]
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
expect:
  - {variant: improved, metric: roll_accel_rms, below_variant: passive, by_pct: 0}
