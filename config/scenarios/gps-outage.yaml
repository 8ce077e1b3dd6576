# GNSS fault case: a 6 s outage (fix mode 1, no position frames) in the middle of a dry run.
name: gps-outage
description: 30 s dry ERRI-low run with a GNSS outage from 12 s to 18 s
duration: 30.0
speed: 55.556
seed: 51
adhesion: {base: 0.56}
track: {irregularity: erri_low}
gnss:
  outages: [{start: 12.0, end: 18.0}]
output: {drop_fraction: 0.001}
