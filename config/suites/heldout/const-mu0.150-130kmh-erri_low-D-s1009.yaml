# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.150-130kmh-erri_low-D-s1009
description: constant adhesion
duration: 45.0
speed: 36.111
seed: 1009
adhesion: {base: 0.15}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {rolling_radius: 0.437, contact_semi_spacing: 0.765}
  contact: {c11: 4.094, c22: 3.772}
