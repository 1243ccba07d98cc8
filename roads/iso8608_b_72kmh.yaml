# ISO 8608 class B road at 72 km/h, heavy-vehicle corner.
name: iso8608-b-72kmh
model: quarter_car
duration_s: 60
road: {type: iso8608, class: B, speed_kmh: 72, seed: 1}
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
