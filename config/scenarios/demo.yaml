# Demo run (adhesion-edge demo): 45 s on a dry line with two leaf patches, then back to dry.
name: demo
description: 45 s at 200 km/h on ERRI-low track, two contaminated patches
duration: 45.0
speed: 55.556
seed: 41
adhesion:
  base: 0.56
  patches:
    - {start: 700.0, length: 180.0, mu: 0.05}
    - {start: 1650.0, length: 150.0, mu: 0.04}
track: {irregularity: erri_low}
route: {start: [52.0, -1.5], heading: 60.0}
