# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: step-0.56to0.038-200kmh-erri_high-nominal-s1021
description: adhesion step dry -> low and back
duration: 50.0
speed: 55.556
seed: 1021
adhesion:
  base: 0.56
  steps:
  - {at: 833.0, mu: 0.038}
  - {at: 1944.0, mu: 0.56}
track: {irregularity: erri_high}
