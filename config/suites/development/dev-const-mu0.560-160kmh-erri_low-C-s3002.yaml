# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.560-160kmh-erri_low-C-s3002
description: constant adhesion (dev)
duration: 45.0
speed: 44.444
seed: 3002
adhesion: {base: 0.56}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
