# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.072-180kmh-erri_low-B-s3005
description: constant adhesion (dev)
duration: 45.0
speed: 50.0
seed: 3005
adhesion: {base: 0.072}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
