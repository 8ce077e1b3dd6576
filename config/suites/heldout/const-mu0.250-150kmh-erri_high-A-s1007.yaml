# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.250-150kmh-erri_high-A-s1007
description: constant adhesion
duration: 45.0
speed: 41.667
seed: 1007
adhesion: {base: 0.25}
track: {irregularity: erri_high}
vehicle_overrides:
  primary: {ky: 4194720.0, kx: 29193630.0}
  wheelset: {conicity: 0.165}
