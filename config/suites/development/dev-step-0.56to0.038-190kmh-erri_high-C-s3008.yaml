# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-step-0.56to0.038-190kmh-erri_high-C-s3008
description: adhesion step dry -> low and back (dev)
duration: 45.0
speed: 52.778
seed: 3008
adhesion:
  base: 0.56
  steps:
  - {at: 792.0, mu: 0.038}
  - {at: 1689.0, mu: 0.56}
track: {irregularity: erri_high}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
