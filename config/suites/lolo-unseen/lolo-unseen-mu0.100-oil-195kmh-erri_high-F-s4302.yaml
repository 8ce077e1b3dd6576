# Leave-one-law-out suite (held-out, contamination models not calibrated on): run on every contact law by `adhesion-edge verify --lolo`, which
# sets contact.law per run (docs/accuracy.md). Short runs, sized for a shared machine.
name: lolo-unseen-mu0.100-oil-195kmh-erri_high-F-s4302
description: constant adhesion, oil
duration: 30.0
speed: 54.167
seed: 4302
adhesion: {base: 0.1}
track: {irregularity: erri_high}
vehicle_overrides:
  wheelset: {conicity: 0.141, yaw_inertia: 1052.8}
  contact: {c11: 4.6725, c22: 4.305}
  car_body: {mass: 29760.0}
contact: {condition: oil}
