# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.560-120kmh-erri_high-C-s1004
description: constant adhesion
duration: 60.0
speed: 33.333
seed: 1004
adhesion: {base: 0.56}
track: {irregularity: erri_high}
vehicle_overrides:
  primary: {ky: 3534440.0, kx: 34216190.0}
  car_body: {mass: 35200.0}
  secondary: {ky: 144000.0}
