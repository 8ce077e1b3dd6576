# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.038-190kmh-erri_low-nominal-s3105
description: constant adhesion (dev)
duration: 45.0
speed: 52.778
seed: 3105
adhesion: {base: 0.038}
track: {irregularity: erri_low}
