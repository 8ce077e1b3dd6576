# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: patches-160kmh-erri_high-B-s1024
description: leaf patches on a dry line
duration: 70.0
speed: 44.444
seed: 1024
adhesion:
  base: 0.56
  patches:
  - {start: 700.0, length: 400.0, mu: 0.04}
  - {start: 1700.0, length: 300.0, mu: 0.05}
  - {start: 2300.0, length: 250.0, mu: 0.03}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {mass: 1667.96, yaw_inertia: 1198.4, conicity: 0.135}
  bogie: {mass: 2771.9}
