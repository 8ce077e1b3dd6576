# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.038-130kmh-erri_low-A-s3004
description: constant adhesion (dev)
duration: 45.0
speed: 36.111
seed: 3004
adhesion: {base: 0.038}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 4194720.0, kx: 29193630.0}
  wheelset: {conicity: 0.165}
