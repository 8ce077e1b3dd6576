# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.038-160kmh-erri_high-s132
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 132
adhesion: {base: 0.038}
track: {irregularity: erri_high}
