# A 5 mm swept sine from 0.5 to 20 Hz over 30 s at 36 km/h: the ride-frequency map of each variant.
name: sweep-0p5-20hz
model: quarter_car
duration_s: 31
road: {type: sweep, x_m: 10, f_start_hz: 0.5, f_end_hz: 20, amplitude_mm: 5, speed_kmh: 36}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
