# Leave-one-law-out suite (held-out, contamination models not calibrated on): run on every contact law by `adhesion-edge verify --lolo`, which
# sets contact.law per run (docs/accuracy.md). Short runs, sized for a shared machine.
name: lolo-unseen-mu0.072-leaves-195kmh-erri_low-F-s4306
description: constant adhesion, leaves
duration: 30.0
speed: 54.167
seed: 4306
adhesion: {base: 0.072}
track: {irregularity: erri_low}
vehicle_overrides:
  wheelset: {conicity: 0.141, yaw_inertia: 1052.8}
  contact: {c11: 4.6725, c22: 4.305}
  car_body: {mass: 29760.0}
contact: {condition: leaves}
