# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.100-160kmh-erri_high-s120
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 120
adhesion: {base: 0.1}
track: {irregularity: erri_high}
