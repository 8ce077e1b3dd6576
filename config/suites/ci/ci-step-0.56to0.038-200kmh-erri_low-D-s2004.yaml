# CI suite: short held-out-like runs (own seeds, perturbed vehicle) for tests/verify.
name: ci-step-0.56to0.038-200kmh-erri_low-D-s2004
description: adhesion step dry -> very low (CI)
duration: 25.0
speed: 55.556
seed: 2004
adhesion:
  base: 0.56
  steps:
  - {at: 556.0, mu: 0.038}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {rolling_radius: 0.437, contact_semi_spacing: 0.765}
  contact: {c11: 4.094, c22: 3.772}
