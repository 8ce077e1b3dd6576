# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.072-160kmh-erri_low-C-s1014
description: constant adhesion
duration: 45.0
speed: 44.444
seed: 1014
adhesion: {base: 0.072}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
