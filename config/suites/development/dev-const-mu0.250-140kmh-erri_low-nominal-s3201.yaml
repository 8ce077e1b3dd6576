# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.250-140kmh-erri_low-nominal-s3201
description: constant adhesion (dev)
duration: 45.0
speed: 38.889
seed: 3201
adhesion: {base: 0.25}
track: {irregularity: erri_low}
