# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.100-175kmh-erri_high-B-s1011
description: constant adhesion
duration: 45.0
speed: 48.611
seed: 1011
adhesion: {base: 0.1}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
