# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.560-190kmh-erri_high-B-s3001
description: constant adhesion (dev)
duration: 45.0
speed: 52.778
seed: 3001
adhesion: {base: 0.56}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
