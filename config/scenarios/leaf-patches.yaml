# Leaf-fall run: a dry line with three short contaminated patches (80-200 m, mu 0.04-0.07).
# At 200 km/h a 120 m patch is passed in ~2.2 s, shorter than the paper's 5 s RMS window.
name: leaf-patches
description: dry ERRI-low line at 200 km/h with three short low-adhesion patches
duration: 60.0
speed: 55.556
seed: 31
adhesion:
  base: 0.56
  patches:
    - {start: 700.0, length: 120.0, mu: 0.05}
    - {start: 1600.0, length: 200.0, mu: 0.04}
    - {start: 2600.0, length: 80.0, mu: 0.07}
track: {irregularity: erri_low}
