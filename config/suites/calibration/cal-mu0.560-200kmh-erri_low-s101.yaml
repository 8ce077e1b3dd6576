# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.560-200kmh-erri_low-s101
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 101
adhesion: {base: 0.56}
track: {irregularity: erri_low}
