# Leaf-fall run: a dry ERRI-low line at 200 km/h with three contaminated sites of 400, 600 and 800 m
# (mu 0.04-0.07; real leaf-contaminated sites are often several hundred metres to kilometres long:
# RAIB's Salisbury report describes a 3.2 km approach), with 900 m of dry rail between them.
# Detectability (measured, tests/wayside/test_patch_detection.py and the sweep in its --sweep mode): at
# 200 km/h with the default 4 s assessment window, the shortest patch at mu 0.05 that is found on
# every simulated seed is 400 m (7.2 s); 300 m patches are found on about half of the seeds, 200 m and
# shorter rarely. Seed 31 was not used to tune the event detector (tuned on seed 1 of the sweep).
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
