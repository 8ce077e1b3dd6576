# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-step-0.56to0.038-140kmh-erri_low-B-s3009
description: adhesion step dry -> low and back (dev)
duration: 45.0
speed: 38.889
seed: 3009
adhesion:
  base: 0.56
  steps:
  - {at: 583.0, mu: 0.038}
  - {at: 1244.0, mu: 0.56}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
