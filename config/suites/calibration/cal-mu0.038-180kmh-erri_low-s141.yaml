# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.038-180kmh-erri_low-s141
description: calibration run at constant mu
duration: 40.0
speed: 50.0
seed: 141
adhesion: {base: 0.038}
track: {irregularity: erri_low}
