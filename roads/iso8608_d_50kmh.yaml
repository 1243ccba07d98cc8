# ISO 8608 class D road at 50 km/h, heavy-vehicle corner.
name: iso8608-d-50kmh
model: quarter_car
duration_s: 60
road: {type: iso8608, class: D, speed_kmh: 50, seed: 1}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
