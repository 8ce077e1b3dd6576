# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.050-180kmh-erri_low-s133
description: calibration run at constant mu
duration: 40.0
speed: 50.0
seed: 133
adhesion: {base: 0.05}
track: {irregularity: erri_low}
