# CI suite: short held-out-like runs (own seeds, perturbed vehicle) for tests/verify.
name: ci-step-0.56to0.072-170kmh-erri_high-B-s2005
description: adhesion step dry -> low (CI)
duration: 25.0
speed: 47.222
seed: 2005
adhesion:
  base: 0.56
  steps:
  - {at: 472.0, mu: 0.072}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
