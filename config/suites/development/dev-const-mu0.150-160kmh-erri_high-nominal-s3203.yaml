# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.150-160kmh-erri_high-nominal-s3203
description: constant adhesion (dev)
duration: 45.0
speed: 44.444
seed: 3203
adhesion: {base: 0.15}
track: {irregularity: erri_high}
