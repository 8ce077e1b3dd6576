# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-patches-140kmh-erri_low-C-s3011
description: leaf patches on a dry line (dev)
duration: 70.0
speed: 38.889
seed: 3011
adhesion:
  base: 0.56
  patches:
  - {start: 600.0, length: 300.0, mu: 0.03}
  - {start: 1300.0, length: 250.0, mu: 0.05}
  - {start: 1900.0, length: 400.0, mu: 0.04}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
