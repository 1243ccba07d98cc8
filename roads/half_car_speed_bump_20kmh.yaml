# Half car over an 80 mm speed bump at 20 km/h: front then rear wheel, with pitch.
name: half-car-speed-bump-20kmh
model: half_car
duration_s: 8
# The struts hit their end stops (README, "Choosing the physics step"): a 25 µs step (impacts
# sub-stepped to 3 µs) and a 20 kHz log, so that the body's impact spikes are resolved rather than
# point-sampled at 1 kHz. Body-acceleration RMS then moves < 0.3 % from 50 to 12.5 µs.
physics_dt_s: 2.5e-5
log_hz: 20000
road: {type: bump, x_m: 15, height_mm: 80, length_m: 0.5, speed_kmh: 20, envelope_m: 0.2}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
