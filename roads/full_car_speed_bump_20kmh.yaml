# Full car over an 80 mm speed bump across the whole road at 20 km/h: front then rear axle.
name: full-car-speed-bump-20kmh
model: full_car
duration_s: 8
# The struts hit their end stops (as on the half car's bump): a 25 µs step.
physics_dt_s: 2.5e-5
road: {type: bump, x_m: 15, height_mm: 80, length_m: 0.5, speed_kmh: 20, envelope_m: 0.2}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
expect:
  - {variant: improved, metric: body_accel_wk_rms, below_variant: passive, by_pct: 0}
