# Development suite: for design choices about detection speed and events (own seeds, never the
# held-out set's). Not used by calibrate; the held-out verdict is measured after choices are fixed.
name: dev-step-0.56to0.038-200kmh-erri_low-nominal-s3306
description: adhesion step dry -> low and back (dev)
duration: 45.0
speed: 55.556
seed: 3306
adhesion:
  base: 0.56
  steps:
  - {at: 833.0, mu: 0.038}
  - {at: 1778.0, mu: 0.56}
track: {irregularity: erri_low}
