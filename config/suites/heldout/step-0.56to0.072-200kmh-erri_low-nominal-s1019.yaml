# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: step-0.56to0.072-200kmh-erri_low-nominal-s1019
description: adhesion step dry -> low and back
duration: 50.0
speed: 55.556
seed: 1019
adhesion:
  base: 0.56
  steps:
  - {at: 833.0, mu: 0.072}
  - {at: 1944.0, mu: 0.56}
track: {irregularity: erri_low}
