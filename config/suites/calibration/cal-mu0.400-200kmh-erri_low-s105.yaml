# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.400-200kmh-erri_low-s105
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 105
adhesion: {base: 0.4}
track: {irregularity: erri_low}
