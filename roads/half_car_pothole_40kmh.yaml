# Half car through a 50 mm pothole on a class B road at 40 km/h.
name: half-car-pothole-40kmh
model: half_car
duration_s: 8
road:
  type: iso8608
  class: B
  speed_kmh: 40
  seed: 2
  envelope_m: 0.2
  events: [{type: pothole, x_m: 30, depth_mm: 50, length_m: 0.6}]
controller: {type: skyhook, sky_damping_n_s_per_m: 2.0e4}
variants: [passive, ideal, baseline, improved]
