# Leaf-fall run: a dry ERRI-low line at 200 km/h with three contaminated sites of 400, 600 and 800 m
# (mu 0.04-0.07; real leaf-contaminated sites are often several hundred metres to kilometres long:
# RAIB's Salisbury report describes a 3.2 km approach), with 900 m of dry rail between them.
# Detectability (measured, tests/wayside/test_patch_detection.py and the sweep in its --sweep mode): at
# 200 km/h with the default assessment (4 s window, 1 s fast window), the shortest patch found on
# every simulated seed and mu (0.05, 0.1) is 300 m (5.4 s); 250 m on 13 of 14, 200 m on 10, 150 m on 8.
# Seed 31 was not used to tune the event detector (tuned on seeds 1-6 of the sweep).
name: leaf-patches
description: dry ERRI-low line at 200 km/h with three leaf-contaminated sites of 400-800 m
duration: 86.0
speed: 55.556
seed: 31
adhesion:
  base: 0.56
  patches:
    - {start: 700.0, length: 400.0, mu: 0.05}
    - {start: 2000.0, length: 600.0, mu: 0.04}
    - {start: 3500.0, length: 800.0, mu: 0.07}
track: {irregularity: erri_low}
