# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.050-120kmh-erri_high-s138
description: calibration run at constant mu
duration: 40.0
speed: 33.333
seed: 138
adhesion: {base: 0.05}
track: {irregularity: erri_high}
