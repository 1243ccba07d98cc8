# Half car on a 5 mm swept sine, 0.5-20 Hz over 30 s at 36 km/h (rear wheel delayed by the wheelbase).
name: half-car-sweep-0p5-20hz
model: half_car
duration_s: 31
road: {type: sweep, x_m: 10, f_start_hz: 0.5, f_end_hz: 20, amplitude_mm: 5, speed_kmh: 36}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
