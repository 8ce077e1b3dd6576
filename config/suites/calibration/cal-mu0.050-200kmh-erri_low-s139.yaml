# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.050-200kmh-erri_low-s139
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 139
adhesion: {base: 0.05}
track: {irregularity: erri_low}
