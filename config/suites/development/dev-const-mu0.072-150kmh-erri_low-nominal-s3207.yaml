# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.072-150kmh-erri_low-nominal-s3207
description: constant adhesion (dev)
duration: 45.0
speed: 41.667
seed: 3207
adhesion: {base: 0.072}
track: {irregularity: erri_low}
