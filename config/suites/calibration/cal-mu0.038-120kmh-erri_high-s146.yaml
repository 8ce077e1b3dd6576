# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.038-120kmh-erri_high-s146
description: calibration run at constant mu
duration: 40.0
speed: 33.333
seed: 146
adhesion: {base: 0.038}
track: {irregularity: erri_high}
