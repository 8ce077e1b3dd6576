# Leave-one-law-out suite (held-out, contamination models not calibrated on): run on every contact law by `adhesion-edge verify --lolo`, which
# sets contact.law per run (docs/accuracy.md). Short runs, sized for a shared machine.
name: lolo-unseen-mu0.560-dry-165kmh-erri_low-E-s4301
description: constant adhesion, dry
duration: 30.0
speed: 45.833
seed: 4301
adhesion: {base: 0.56}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 4078200.0}
  wheelset: {mass: 1885.52, conicity: 0.159}
  bogie: {mass: 2484.25}
