# Leave-one-law-out suite (held-out, contamination models not calibrated on): run on every contact law by `adhesion-edge verify --lolo`, which
# sets contact.law per run (docs/accuracy.md). Short runs, sized for a shared machine.
name: lolo-unseen-mu0.100-leaves-155kmh-erri_low-E-s4305
description: constant adhesion, leaves
duration: 30.0
speed: 43.056
seed: 4305
adhesion: {base: 0.1}
track: {irregularity: erri_low}
vehicle_overrides:
  primary: {ky: 4078200.0}
  wheelset: {mass: 1885.52, conicity: 0.159}
  bogie: {mass: 2484.25}
contact: {condition: leaves}
