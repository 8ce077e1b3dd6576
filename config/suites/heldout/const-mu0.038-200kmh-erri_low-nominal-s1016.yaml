# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.038-200kmh-erri_low-nominal-s1016
description: constant adhesion
duration: 60.0
speed: 55.556
seed: 1016
adhesion: {base: 0.038}
track: {irregularity: erri_low}
