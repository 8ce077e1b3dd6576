# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: const-mu0.150-190kmh-erri_high-nominal-s1010
description: constant adhesion
duration: 45.0
speed: 52.778
seed: 1010
adhesion: {base: 0.15}
track: {irregularity: erri_high}
