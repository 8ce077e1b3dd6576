# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.038-185kmh-erri_low-B-s1018
description: constant adhesion
duration: 45.0
speed: 51.389
seed: 1018
adhesion: {base: 0.038}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
