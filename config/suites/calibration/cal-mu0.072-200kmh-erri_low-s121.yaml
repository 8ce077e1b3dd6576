# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.072-200kmh-erri_low-s121
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 121
adhesion: {base: 0.072}
track: {irregularity: erri_low}
