# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.100-130kmh-erri_high-nominal-s3205
description: constant adhesion (dev)
duration: 45.0
speed: 36.111
seed: 3205
adhesion: {base: 0.1}
track: {irregularity: erri_high}
