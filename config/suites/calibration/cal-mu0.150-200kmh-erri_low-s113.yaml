# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.150-200kmh-erri_low-s113
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 113
adhesion: {base: 0.15}
track: {irregularity: erri_low}
