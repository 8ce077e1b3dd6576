# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: step-0.56to0.072-150kmh-erri_high-C-s1020
description: adhesion step dry -> low
duration: 35.0
speed: 41.667
seed: 1020
adhesion:
  base: 0.56
  steps:
  - {at: 625.0, mu: 0.072}
track: {irregularity: erri_high}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
