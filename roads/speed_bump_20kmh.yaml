# A 80 mm, 0.5 m half-sine speed bump at 20 km/h on a smooth road.
name: speed-bump-20kmh
model: quarter_car
duration_s: 8
# The struts hit their end stops (README, "Choosing the physics step"): at a 25 µs step the
# unweighted acceleration RMS and peaks of the impacts are converged to 0.1 %; the 1 kHz log
# holds interval means, so the comfort figures need no faster log.
physics_dt_s: 2.5e-5
road: {type: bump, x_m: 15, height_mm: 80, length_m: 0.5, shape: half_sine, speed_kmh: 20, envelope_m: 0.2}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
