# Calibration suite: used ONLY by `adhesion-edge calibrate` (never by verify's held-out set).
name: cal-mu0.038-200kmh-erri_high-s148
description: calibration run at constant mu
duration: 40.0
speed: 55.556
seed: 148
adhesion: {base: 0.038}
track: {irregularity: erri_high}
