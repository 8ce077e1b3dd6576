# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-step-0.56to0.072-130kmh-erri_low-D-s3007
description: adhesion step dry -> low and back (dev)
duration: 45.0
speed: 36.111
seed: 3007
adhesion:
  base: 0.56
  steps:
  - {at: 542.0, mu: 0.072}
  - {at: 1156.0, mu: 0.56}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {rolling_radius: 0.437, contact_semi_spacing: 0.765}
  contact: {c11: 4.094, c22: 3.772}
