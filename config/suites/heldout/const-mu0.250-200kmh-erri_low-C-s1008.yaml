# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.250-200kmh-erri_low-C-s1008
description: constant adhesion
duration: 45.0
speed: 55.556
seed: 1008
adhesion: {base: 0.25}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
