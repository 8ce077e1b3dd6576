# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-step-0.56to0.072-180kmh-erri_high-A-s3006
description: adhesion step dry -> low and back (dev)
duration: 45.0
speed: 50.0
seed: 3006
adhesion:
  base: 0.56
  steps:
  - {at: 750.0, mu: 0.072}
  - {at: 1600.0, mu: 0.56}
track: {irregularity: erri_high}
vehicle_overrides:
  primary: {ky: 4194720.0, kx: 29193630.0}
  wheelset: {conicity: 0.165}
