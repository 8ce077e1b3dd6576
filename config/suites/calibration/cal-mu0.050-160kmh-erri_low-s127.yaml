# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.050-160kmh-erri_low-s127
description: calibration run at constant mu
duration: 40.0
speed: 44.444
seed: 127
adhesion: {base: 0.05}
track: {irregularity: erri_low}
