# ISO 8608 class A road at 90 km/h, heavy-vehicle corner.
name: iso8608-a-90kmh
model: quarter_car
duration_s: 60
road: {type: iso8608, class: A, speed_kmh: 90, seed: 1}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
