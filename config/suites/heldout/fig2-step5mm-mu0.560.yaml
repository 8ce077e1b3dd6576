# Held-out suite: never seen by calibrate. Other seeds and speeds; the simulated vehicle is perturbed
# (vehicle_overrides, up to +-10 %) against the estimator's nominal config in most runs.
name: fig2-step5mm-mu0.560
description: smooth track with a single 5 mm lateral step (paper Figure 2)
duration: 10.0
speed: 55.556
seed: 1025
adhesion: {base: 0.56}
track:
  irregularity: none
  lateral_step: {at: 222.0, size: 0.005}
