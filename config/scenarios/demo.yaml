# Demo run (adhesion-edge demo): 64 s at 200 km/h on ERRI-low track: dry, a 500 m leaf-contaminated
# site, dry, a 700 m site, dry. Site lengths a track-cleaning planner would recognise (real sites are
# often several hundred metres to kilometres long); at 200 km/h the shortest patch the default
# assessment finds on every simulated seed is about 300 m (see config/scenarios/leaf-patches.yaml).
name: demo
description: 64 s at 200 km/h on ERRI-low track, two leaf-contaminated sites of 500 and 700 m
duration: 64.0
speed: 55.556
seed: 41
adhesion:
  base: 0.56
  patches:
    - {start: 700.0, length: 500.0, mu: 0.04}
    - {start: 2100.0, length: 700.0, mu: 0.05}
track: {irregularity: erri_low}
route: {start: [52.0, -1.5], heading: 60.0}
