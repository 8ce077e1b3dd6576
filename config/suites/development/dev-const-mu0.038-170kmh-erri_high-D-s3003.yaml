# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.038-170kmh-erri_high-D-s3003
description: constant adhesion (dev)
duration: 45.0
speed: 47.222
seed: 3003
adhesion: {base: 0.038}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {rolling_radius: 0.437, contact_semi_spacing: 0.765}
  contact: {c11: 4.094, c22: 3.772}
