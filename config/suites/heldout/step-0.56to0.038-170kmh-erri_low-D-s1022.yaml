# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: step-0.56to0.038-170kmh-erri_low-D-s1022
description: adhesion step dry -> low
duration: 35.0
speed: 47.222
seed: 1022
adhesion:
  base: 0.56
  steps:
  - {at: 708.0, mu: 0.038}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {rolling_radius: 0.437, contact_semi_spacing: 0.765}
  contact: {c11: 4.094, c22: 3.772}
