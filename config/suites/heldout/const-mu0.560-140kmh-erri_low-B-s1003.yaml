# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.560-140kmh-erri_low-B-s1003
description: constant adhesion
duration: 60.0
speed: 38.889
seed: 1003
adhesion: {base: 0.56}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
