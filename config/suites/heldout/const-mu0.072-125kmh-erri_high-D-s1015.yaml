# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.072-125kmh-erri_high-D-s1015
description: constant adhesion
duration: 45.0
speed: 34.722
seed: 1015
adhesion: {base: 0.072}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {rolling_radius: 0.437, contact_semi_spacing: 0.765}
  contact: {c11: 4.094, c22: 3.772}
