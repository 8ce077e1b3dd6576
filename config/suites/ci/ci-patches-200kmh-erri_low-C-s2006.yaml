# CI suite: short held-out-like runs (own seeds, perturbed vehicle) for tests/verify.
name: ci-patches-200kmh-erri_low-C-s2006
description: leaf patches on a dry line (CI)
duration: 30.0
speed: 55.556
seed: 2006
adhesion:
  base: 0.56
  patches:
  - {start: 700.0, length: 300.0, mu: 0.04}
  - {start: 1300.0, length: 250.0, mu: 0.05}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
