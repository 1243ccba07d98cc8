# Class C at 72 km/h with an LQR designed on the linear quarter car (accel, travel, tyre load).
name: iso8608-c-72kmh-lqr
model: quarter_car
duration_s: 60
road: {type: iso8608, class: C, speed_kmh: 72, seed: 1}
controller: {type: lqr, accel_weight: 1.0, travel_weight: 1.0e3, tyre_weight: 1.0e-8, force_weight: 1.0e-10}
variants: [passive, ideal, baseline, improved]
