# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.100-145kmh-erri_low-A-s1012
description: constant adhesion
duration: 45.0
speed: 40.278
seed: 1012
adhesion: {base: 0.1}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 4194720.0, kx: 29193630.0}
  wheelset: {conicity: 0.165}
