# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.400-160kmh-erri_high-s108
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 108
adhesion: {base: 0.4}
track: {irregularity: erri_high}
