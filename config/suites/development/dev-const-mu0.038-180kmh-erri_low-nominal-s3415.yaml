# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-const-mu0.038-180kmh-erri_low-nominal-s3415
description: constant adhesion (dev)
duration: 45.0
speed: 50.0
seed: 3415
adhesion: {base: 0.038}
track: {irregularity: erri_low}
