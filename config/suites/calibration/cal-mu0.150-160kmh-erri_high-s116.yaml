# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.150-160kmh-erri_high-s116
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 116
adhesion: {base: 0.15}
track: {irregularity: erri_high}
