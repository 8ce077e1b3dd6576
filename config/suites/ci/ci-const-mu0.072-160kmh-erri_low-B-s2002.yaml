# CI suite: short held-out-like runs (own seeds, perturbed vehicle) for tests/verify.
name: ci-const-mu0.072-160kmh-erri_low-B-s2002
description: constant adhesion (CI)
duration: 25.0
speed: 44.444
seed: 2002
adhesion: {base: 0.072}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
