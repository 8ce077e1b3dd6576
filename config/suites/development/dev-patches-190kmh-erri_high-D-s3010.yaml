# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-patches-190kmh-erri_high-D-s3010
description: leaf patches on a dry line (dev)
duration: 60.0
speed: 52.778
seed: 3010
adhesion:
  base: 0.56
  patches:
  - {start: 800.0, length: 350.0, mu: 0.04}
  - {start: 1700.0, length: 300.0, mu: 0.06}
  - {start: 2500.0, length: 450.0, mu: 0.03}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {rolling_radius: 0.437, contact_semi_spacing: 0.765}
  contact: {c11: 4.094, c22: 3.772}
