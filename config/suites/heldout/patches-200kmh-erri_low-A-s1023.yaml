# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: patches-200kmh-erri_low-A-s1023
description: leaf patches on a dry line
duration: 65.0
speed: 55.556
seed: 1023
adhesion:
  base: 0.56
  patches:
  - {start: 900.0, length: 300.0, mu: 0.05}
  - {start: 2000.0, length: 500.0, mu: 0.03}
  - {start: 2900.0, length: 250.0, mu: 0.06}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 4194720.0, kx: 29193630.0}
  wheelset: {conicity: 0.165}
