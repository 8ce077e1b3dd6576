# CI suite: short held-out-like runs (own seeds, perturbed vehicle) for tests/verify.
name: ci-const-mu0.560-180kmh-erri_high-A-s2001
description: constant adhesion (CI)
duration: 25.0
speed: 50.0
seed: 2001
adhesion: {base: 0.56}
track: {irregularity: erri_high}
vehicle_overrides:
  primary: {ky: 4194720.0, kx: 29193630.0}
  wheelset: {conicity: 0.165}
