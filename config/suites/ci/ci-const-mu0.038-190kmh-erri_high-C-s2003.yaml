# CI suite: short held-out-like runs (own seeds, perturbed vehicle) for tests/verify.
name: ci-const-mu0.038-190kmh-erri_high-C-s2003
description: constant adhesion (CI)
duration: 25.0
speed: 52.778
seed: 2003
adhesion: {base: 0.038}
track: {irregularity: erri_high}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
