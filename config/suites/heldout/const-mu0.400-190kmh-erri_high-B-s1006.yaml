# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.400-190kmh-erri_high-B-s1006
description: constant adhesion
duration: 45.0
speed: 52.778
seed: 1006
adhesion: {base: 0.4}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
