# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.072-160kmh-erri_low-s123
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 123
adhesion: {base: 0.072}
track: {irregularity: erri_low}
